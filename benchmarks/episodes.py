"""The paper's robot experiment at scale: seeded episodes with SimSNARE test-fold objects on the table.

    .venv/bin/python benchmarks/episodes.py [--episodes 100] [--dataset data/simsnare] [--checkpoint PATH]

Each episode puts a test record's two objects at random orientations in front of the simulated Panda;
every method answers the record's expression through the segmenter (never ground truth) and the arm.
Methods: zero-shot on one view, MATCH on one view, LaGOR on two views (random second vantage), and
LaGOR with next-best-view (stops early when confident). Every view also counts as wrong when its number
of candidates is not the number of objects on the table. The last line of stdout is the JSON of figures.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from snare_ros.dataset.snare_format import load_records
from snare_ros.episodes import SimRobot
from snare_ros.models import load_grounding_model
from snare_ros.referent import ReferentSelector, SelectorConfig
from snare_ros.sim.scene import Scene, SceneObject
from snare_ros.sim.world import DEFAULT_VANTAGES, SimWorld

SECOND = ("left_high", "right_high", "left", "right", "far_left", "far_right")
AZIMUTHS = {n: v.azimuth_deg for n, v in DEFAULT_VANTAGES.items()}


@dataclass(frozen=True)
class Method:
    name: str
    head: str
    views: int
    policy: str


METHODS = (Method("zero-shot, one view", "zero-shot", 1, "fixed"),
           Method("MATCH, one view", "match", 1, "fixed"),
           Method("LaGOR, two views (random second)", "lagor", 2, "random"),
           Method("LaGOR, next-best-view", "lagor", 2, "next-best-view"))


class CountingRobot(SimRobot):
    """SimRobot that counts the views whose number of candidates differs from the number of objects on the table."""

    def __init__(self, world: SimWorld) -> None:
        super().__init__(world)
        self.objects = self.views = self.wrong_count = 0

    def look(self):
        seen = super().look()
        self.views += 1
        self.wrong_count += len(seen) != self.objects
        return seen


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95% Wilson score interval of a proportion."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (centre - half, centre + half)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100, help="number of seeded episodes")
    parser.add_argument("--dataset", type=Path, default=Path("data/simsnare"), help="SimSNARE dataset")
    parser.add_argument("--checkpoint", default=None, help="grounding checkpoint (default: the shipped one)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    records = [r for r in load_records(args.dataset / "test.json") if len(r.objects) == 2]
    rng = random.Random(args.seed)
    episodes = [rng.choice(records) for _ in range(args.episodes)]
    models = {h: load_grounding_model(args.checkpoint, head=h) for h in {m.head for m in METHODS}}
    selectors = {m.name: ReferentSelector(models[m.head], SelectorConfig(
        num_views=m.views, policy=m.policy, second_vantages=SECOND, azimuths=AZIMUTHS), seed=args.seed)
        for m in METHODS}
    world = SimWorld()
    robot = CountingRobot(world)
    stats = {m.name: {"right": 0, "views": [], "moves": [], "travel_m": [], "rendering": [], "segmentation": [],
                      "model": [], "motion": [], "motion_sim_s": [], "wall": [], "errors": 0, "looks": 0,
                      "wrong_count": 0} for m in METHODS}
    for record in tqdm(episodes, desc="episodes", unit="episode"):
        yaws = [rng.uniform(-math.pi, math.pi) for _ in record.objects]
        scene = Scene(tuple(SceneObject(o, 0.5, y, yaw, dataset_id=o)
                            for o, y, yaw in zip(record.objects, (-0.085, 0.085), yaws, strict=True)),
                      str(args.dataset.resolve()))
        world.load_scene(scene)
        truth = {t["name"]: np.array(t["position"][:2]) for t in world.ground_truth()}
        referent = record.objects[record.ans]
        robot.objects = len(record.objects)
        for method in METHODS:
            world.move_camera(world.vantage_pose("initial"))
            robot.new_scene()
            looks, wrong = robot.views, robot.wrong_count
            start = time.monotonic()
            answer = selectors[method.name].answer(record.annotation, robot)
            s = stats[method.name]
            s["looks"] += robot.views - looks
            s["wrong_count"] += robot.wrong_count - wrong
            s["wall"].append(time.monotonic() - start)
            chosen = min(truth, key=lambda n: np.linalg.norm(truth[n] - np.array(answer.chosen_position[:2])))
            s["right"] += answer.chosen_id != 0 and chosen == referent
            s["errors"] += answer.status.value >= 2
            s["views"].append(len(answer.vantages))
            s["moves"].append(robot.times.moves)
            s["travel_m"].append(robot.times.travel_m)
            s["rendering"].append(robot.times.rendering)
            s["segmentation"].append(robot.times.segmentation)
            s["model"].append(answer.model_time)
            s["motion"].append(robot.times.motion)
            s["motion_sim_s"].append(robot.times.motion_sim_s)
    world.close()
    n = len(episodes)
    low, high = wilson(robot.wrong_count, robot.views)
    figures = {"episodes": n, "dataset": str(args.dataset), "views": robot.views,
               "wrong_candidate_count_share": robot.wrong_count / max(1, robot.views),
               "wrong_candidate_count_ci95": [low, high], "methods": {}}
    for name, s in stats.items():
        low, high = wilson(s["right"], n)
        figures["methods"][name] = {
            "accuracy": s["right"] / n, "ci95": [low, high], "mean_views": float(np.mean(s["views"])),
            "mean_moves": float(np.mean(s["moves"])), "mean_travel_m": float(np.mean(s["travel_m"])),
            "failed_requests": s["errors"], "wrong_candidate_count_share": s["wrong_count"] / max(1, s["looks"]),
            "mean_motion_sim_s": float(np.mean(s["motion_sim_s"])),
            "wall_s_per_episode": {k: float(np.mean(s[k])) for k in ("wall", "rendering", "segmentation", "model",
                                                                    "motion")}}
        print(f"{name:36} accuracy {s['right'] / n:.3f} [{low:.3f}, {high:.3f}]  views {np.mean(s['views']):.2f}"
              f"  moves {np.mean(s['moves']):.2f}  wall {np.mean(s['wall']):.2f} s", flush=True)
    low, high = figures["wrong_candidate_count_ci95"]
    print(f"views with a wrong number of candidates: {robot.wrong_count} of {robot.views} "
          f"({figures['wrong_candidate_count_share']:.3f} [{low:.3f}, {high:.3f}])", flush=True)
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
