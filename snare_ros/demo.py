"""The simulated demo (`./run.sh demo`): SimSNARE test-fold objects on the table, expressions in, answers out.

Starts the sim, segmenter and grounder processes, sets up scenes of 2-3 test-fold objects at random
orientations, publishes the dataset's expressions about them and prints, per expression, the choice,
whether it is right, the confidence, the views used and the time. Debug images go to outputs/demo/.
Without a dataset it first builds SimSNARE's tiny preset (seconds).
"""

from __future__ import annotations

import argparse
import math
import os
import random
import time
from collections import defaultdict
from pathlib import Path

import cv2
import rclpy

from snare_ros.dataset.snare_format import Record, load_records
from snare_ros.launcher import ProcessGroup, config_dir
from snare_ros.probe import PipelineClient, nearest_object
from snare_ros.referent import Status
from snare_ros.ros_io import image_to_numpy, timings_of
from snare_ros.sim.scene import Scene, SceneObject

LAYOUTS = {2: ((0.5, -0.085), (0.5, 0.085)), 3: ((0.44, -0.09), (0.44, 0.09), (0.58, 0.0))}


def ensure_dataset(dataset: Path) -> None:
    if (dataset / "test.json").exists():
        return
    from snare_ros.dataset.simsnare.generate import PRESETS, generate

    print(f"no SimSNARE dataset in {dataset}: building the tiny preset there", flush=True)
    generate(dataset, PRESETS["tiny"], gallery=False)


def plan_scenes(records: list[Record], count: int, rng: random.Random) -> list[tuple[list[str], list[Record]]]:
    """Scenes of a record's object pair, plus a third object of another pair now and then, with the
    expressions that are about two objects both on the table."""
    by_pair: dict[tuple[str, ...], list[Record]] = defaultdict(list)
    for r in records:
        by_pair[tuple(sorted(r.objects))].append(r)
    pairs = sorted(by_pair)
    rng.shuffle(pairs)
    scenes = []
    for i, pair in enumerate(pairs[:count]):
        objects = list(pair)
        extra = [o for p in pairs if p != pair for o in p if o not in objects]
        if i % 2 == 1 and extra:
            objects.append(rng.choice(extra))
        asked = [r for p, rs in by_pair.items() if set(p) <= set(objects) for r in rs]
        scenes.append((objects, rng.sample(asked, min(3, len(asked)))))
    return scenes


def write_scene(path: Path, dataset: Path, objects: list[str], rng: random.Random) -> None:
    """Two objects side by side, three in a triangle (no line of objects hides one from every view)."""
    places = list(LAYOUTS[len(objects)])
    rng.shuffle(places)
    scene = Scene(tuple(SceneObject(o, x, y, rng.uniform(-math.pi, math.pi), dataset_id=o)
                        for o, (x, y) in zip(objects, places, strict=True)), str(dataset.resolve()))
    path.write_text(scene.to_json())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", type=Path, default=Path("outputs/demo/simsnare"),
                        help="SimSNARE dataset whose test fold to use (built with the tiny preset if missing)")
    parser.add_argument("--scenes", type=int, default=3, help="number of scenes")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--policy", default="fixed", choices=["fixed", "random", "next-best-view"])
    parser.add_argument("--out", type=Path, default=Path("outputs/demo"), help="debug images and logs")
    args = parser.parse_args(argv)
    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(101, 200)))
    ensure_dataset(args.dataset)
    rng = random.Random(args.seed)
    scenes = plan_scenes(load_records(args.dataset / "test.json"), args.scenes, rng)
    args.out.mkdir(parents=True, exist_ok=True)
    rclpy.init()
    right = asked = 0
    with ProcessGroup(args.out / "logs") as group:
        scene_dirs = [str(config_dir() / "scenes"), str(args.out.resolve())]  # the demo writes its scenes to out
        group.start("sim", {"real_time_factor": 2.0, "scene_dirs": scene_dirs})
        group.start("segmenter")
        group.start("grounder", {"view_policy": args.policy})
        client = PipelineClient("demo")
        client.wait_ready()
        for k, (objects, records) in enumerate(scenes):
            scene_file = args.out / f"scene_{k}.json"
            write_scene(scene_file, args.dataset, objects, rng)
            truth = client.load_scene(str(scene_file))
            print(f"\nscene {k}: {', '.join(objects)}", flush=True)
            for j, record in enumerate(records):
                start, shown = time.monotonic(), len(client.debug)
                (result,) = client.ask(record.annotation, timeout=180)
                chosen = nearest_object(truth, result.chosen_position) if result.chosen_id else "-"
                referent = record.objects[record.ans]
                correct = chosen == referent
                right, asked = right + correct, asked + 1
                confidence = max(result.probabilities, default=0.0)
                print(f"  {'blind ' if not record.visual else 'visual'} {record.annotation!r:45} -> {chosen:16} "
                      f"{'right' if correct else 'WRONG (' + referent + ')':24} p={confidence:.2f} "
                      f"views={result.num_views} {time.monotonic() - start:5.1f} s  [{Status(result.status).name}]",
                      flush=True)
                print(f"         {timings_of(result).describe()}", flush=True)
                client.spin_until(lambda shown=shown: len(client.debug) > shown, 10, "the debug image")
                image = cv2.cvtColor(image_to_numpy(client.debug[-1]), cv2.COLOR_RGB2BGR)
                cv2.imwrite(str(args.out / f"debug_{k}_{j}.png"), image)
        client.close()
    rclpy.shutdown()
    print(f"\n{right}/{asked} right; debug images in {args.out}/", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
