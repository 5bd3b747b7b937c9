"""Where a request's time goes through the running ROS pipeline, against the same requests in-process.

    .venv/bin/python benchmarks/pipeline.py [--requests 6] [--dataset /tmp/tiny] [--rtf 1 8] [--camera-rate 5]

Seeded scenes of 2-3 SimSNARE test-fold objects (as the demo sets them up) and their expressions are
answered twice: in this process (SimRobot, the segmenter and the selector, no ROS; the arm moves as fast
as pybullet steps) and through the sim, segmenter and grounder processes, one request after the other's
result, at each real-time factor. Both paths show each answer with a pre-grasp, as the arm node does.
Per request: ratio = ROS wall / (the ROS request's arm motion in simulated seconds / real-time factor
+ the same request's in-process compute: rendering, segmentation, encoding, head). The floor is the
motion term (ratio_to_motion: ROS wall / floor). The in-process path does one thing at a time; through ROS
the arm sets off for the second vantage as the first frame is captured, so the ratio can fall below 1.
Stages split each request's wall time: motion is the wait for the arm's moves (a move that ran while a
look was rendered and segmented counts from the look's end), so effective_rtf (simulated seconds of
motion per second waited) exceeds the asked factor where moves overlap looks. The last line of stdout is
one JSON object of the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import tempfile
import time
from pathlib import Path

import numpy as np
import rclpy
import torch
from geometry_msgs.msg import Point

from snare_ros.crops import DEFAULT_CROP_SIZE
from snare_ros.dataset.snare_format import load_records
from snare_ros.demo import ensure_dataset, plan_scenes, write_scene
from snare_ros.launcher import ProcessGroup, config_dir
from snare_ros.models import load_grounding_model
from snare_ros.probe import PipelineClient, nearest_object
from snare_ros.referent import ReferentSelector, SelectorConfig
from snare_ros.robots.sim_robot import RobotTimes, SimRobot
from snare_ros.ros_io import stamp_seconds, timings_of
from snare_ros.sim.panda import UnreachableError
from snare_ros.sim.scene import Scene
from snare_ros.sim.world import SimWorld
from snare_ros.timing import STAGES, Timings

PREGRASP_HEIGHT = 0.12  # config/sim.yaml's arm pregrasp_height


def plan_requests(dataset: Path, count: int, seed: int, folder: Path) -> list[tuple[Path, str]]:
    """(scene file, expression) pairs, two expressions per scene (the last scene may have one)."""
    rng = random.Random(seed)
    scenes = plan_scenes(load_records(dataset / "test.json"), (count + 1) // 2, rng)
    requests = []
    for k, (objects, records) in enumerate(scenes):
        scene_file = folder / f"scene_{k}.json"
        write_scene(scene_file, dataset, objects, rng)
        requests += [(scene_file, r.annotation) for r in records[:2]]
    return requests[:count]


def in_process(requests: list[tuple[Path, str]]) -> list[dict]:
    """Each request answered by the selector over SimRobot, then the pre-grasp; seconds per stage."""
    torch.set_num_threads(1)  # with two, on this loaded 2-core machine, the encoder ran 10-20x slower
    model = load_grounding_model(None, head="lagor")
    selector = ReferentSelector(model, SelectorConfig())
    world = SimWorld()
    robot = SimRobot(world)
    model.encode_text(["warm up"])  # encoders load lazily: warm up as the grounder does before its first request
    model.encode_images([np.full((DEFAULT_CROP_SIZE, DEFAULT_CROP_SIZE, 3), 128, np.uint8)])
    rows, scene = [], None
    for scene_file, expression in requests:
        if scene_file != scene:
            world.load_scene(Scene.load(scene_file))
            robot.new_scene()
            scene = scene_file
        robot.times = RobotTimes()
        start = time.monotonic()
        answer = selector.answer(expression, robot)
        wall = time.monotonic() - start
        timings = robot.times.plus(answer.timings)
        tick = time.monotonic()
        pregrasp_sim = pregrasp(world, answer.chosen_position) if answer.chosen_id else 0.0
        truth = {o["name"]: o for o in world.ground_truth()}
        chosen = nearest_object(truth, Point(x=answer.chosen_position[0], y=answer.chosen_position[1])) \
            if answer.chosen_id else ""
        rows.append({"wall": wall, **stage_row(timings), "compute": timings.compute, "chosen": chosen,
                     "pregrasp_sim_s": pregrasp_sim, "pregrasp_wall": time.monotonic() - tick})
    world.close()
    return rows


def pregrasp(world: SimWorld, position: tuple[float, float, float]) -> float:
    """The arm node's pre-grasp above the chosen object, in-process; its simulated seconds (0: unreachable)."""
    try:
        return world.run_motion(world.plan_hand_move(world.pregrasp_pose(position, PREGRASP_HEIGHT)))
    except UnreachableError:
        return 0.0


def through_ros(client: PipelineClient, requests: list[tuple[Path, str]]) -> list[dict]:
    """Each request published after the previous result came back; its wall time and the result's breakdown."""
    rows, scene, truth = [], None, {}
    for scene_file, expression in requests:
        if scene_file != scene:
            truth = client.load_scene(str(scene_file))
            scene = scene_file
        start = time.time()
        (result,) = client.ask(expression, timeout=180)
        returned = time.time()
        timings = timings_of(result)
        timings.publication += returned - stamp_seconds(result.header.stamp)  # and its way to this process
        wall = returned - start
        chosen = nearest_object(truth, result.chosen_position) if result.chosen_id else ""
        rows.append({"wall": wall, **stage_row(timings), "chosen": chosen, "status": result.status,
                     "unaccounted": wall - sum(getattr(timings, s) for s in STAGES)})
    return rows


def stage_row(timings: Timings) -> dict[str, float]:
    return {"motion_sim_s": timings.motion_sim_s, **{s: getattr(timings, s) for s in STAGES}}


def summary(ros: list[dict], local: list[dict], rtf: float) -> dict:
    """Means per stage of both paths and the ratio ROS wall / (motion at rtf + in-process compute)."""
    floors = [r["motion_sim_s"] / rtf for r in ros]
    ideal = [f + lo["compute"] for f, lo in zip(floors, local, strict=True)]
    ratios = [r["wall"] / i for r, i in zip(ros, ideal, strict=True)]
    mean = lambda rows, key: float(np.mean([r[key] for r in rows]))  # noqa: E731
    return {"real_time_factor": rtf, "ratio_mean": float(np.mean(ratios)), "ratio_max": float(np.max(ratios)),
            "ratio_to_motion": float(np.mean([r["wall"] / f for r, f in zip(ros, floors, strict=True)])),
            "ratio_of_means": float(np.mean([r["wall"] for r in ros]) / np.mean(ideal)),
            "ros_wall_s": mean(ros, "wall"), "floor_motion_s": float(np.mean(floors)),
            "motion_at_rtf_plus_compute_s": float(np.mean(ideal)),
            "effective_rtf": float(np.sum([r["motion_sim_s"] for r in ros]) / np.sum([r["motion"] for r in ros])),
            "ros": {k: mean(ros, k) for k in ("motion_sim_s", *STAGES, "unaccounted")},
            # the same object by name (the one nearest the chosen position): the two paths number objects apart
            "answers_agree": float(np.mean([r["chosen"] == lo["chosen"] for r, lo in zip(ros, local, strict=True)]))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--requests", type=int, default=6, help="number of seeded requests")
    parser.add_argument("--dataset", type=Path, default=Path("/tmp/tiny"),
                        help="SimSNARE dataset (built with the tiny preset if missing)")
    parser.add_argument("--rtf", type=float, nargs="+", default=[1.0, 8.0], help="real-time factors to run at")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--camera-rate", type=float, default=0.0,
                        help="the camera's rate_hz while the arm rests (0: config/sim.yaml's)")
    args = parser.parse_args()
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(101, 200)))
    os.environ.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(config_dir() / "fastdds.xml"))
    ensure_dataset(args.dataset)
    folder = Path(tempfile.mkdtemp(prefix="pipeline_bench_"))
    requests = plan_requests(args.dataset, args.requests, args.seed, folder)
    load = {"before": os.getloadavg()[0]}
    local = in_process(requests)
    local_means = {k: float(np.mean([r[k] for r in local]))
                   for k in ("wall", "compute", "motion_sim_s", *STAGES, "pregrasp_sim_s", "pregrasp_wall")}
    print("in-process", json.dumps(local_means), flush=True)
    figures: dict = {"requests": len(requests), "in_process": local_means, "runs": []}
    rclpy.init()
    with ProcessGroup(folder / "logs") as group:
        group.start("sim", {"real_time_factor": args.rtf[0], "scene_dirs": [str(folder)]})
        group.start("segmenter")
        group.start("grounder")
        client = PipelineClient("pipeline_bench")
        client.wait_ready()
        if args.camera_rate:
            client.set_parameters("camera", rate_hz=args.camera_rate)
        client.ask("warm up", timeout=180)  # the first request builds the selector (asks the arm its vantages)
        for rtf in args.rtf:
            client.set_parameters("sim", real_time_factor=rtf)
            load[f"rtf {rtf:g}"] = os.getloadavg()[0]
            run = summary(through_ros(client, requests), local, rtf)
            print(f"rtf {rtf:g}", json.dumps(run), flush=True)
            figures["runs"].append(run)
        client.close()
    rclpy.shutdown()
    figures["load_average_1min"] = load
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
