"""Segmentation quality and speed on seeded random scenes, seen from two vantage points each.

    .venv/bin/python benchmarks/segmentation.py [--scenes 100] [--procedural-scenes 50]

Primitive scenes hold 2-5 boxes, cylinders and spheres of random size and colour (every other one
with a touching pair); procedural scenes hold 2-3 SimSNARE objects (multi-coloured parts), their
categories dealt from shuffled decks of all 39 so that 40 scenes show every category. Each scene is
seen from "initial" and then from another named vantage, with one id memory per scene. Per kind
(shape or category): how often an object in view came back as exactly one candidate.
Latency is the library's segmentation and id assignment of one 640x480 frame (message conversion
not included), wall and process CPU time, also as a ratio to the camera's frame period
(config/sim.yaml); on a shared machine the wall figures carry the load (load_average_1min).
The last line of stdout is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os

import numpy as np
import yaml
from tqdm import tqdm

from snare_ros.launcher import config_dir
from snare_ros.perception import Segmenter
from snare_ros.perception.evaluation import SceneResult, evaluate_scene, evaluate_views, place_procedural, random_scene
from snare_ros.sim.objects.categories import CATEGORIES, build_object
from snare_ros.sim.world import SimWorld

SECOND_VANTAGES = ("left", "right", "left_high", "right_high", "top")
GOALS = {"mean_mask_iou": 0.85, "instance_count_accuracy": 0.95, "median_centroid_error_m": 0.01,
         "id_consistency": 0.98}


def by_kind(views: list) -> dict[str, dict]:
    """Per shape or category: object views, the share that came back as one candidate, and the views showing it
    whose candidate count was right."""
    table: dict[str, dict] = {}
    for view in views:
        for kind, pieces in view.pieces:
            row = table.setdefault(kind, {"objects": 0, "one_candidate": 0, "views": 0, "right_count": 0})
            row["objects"] += 1
            row["one_candidate"] += pieces == 1
        for kind in {kind for kind, _ in view.pieces}:
            table[kind]["views"] += 1
            table[kind]["right_count"] += view.predicted == view.visible
    return {kind: {"objects": row["objects"], "one_candidate": round(row["one_candidate"] / row["objects"], 3),
                   "views": row["views"], "count_accuracy": round(row["right_count"] / row["views"], 3)}
            for kind, row in sorted(table.items())}


def summary(results: list[SceneResult], frame_period_s: float) -> dict:
    views = [v for r in results for v in r.views]
    if not views:
        return {"scenes": 0}
    seconds = np.array([v.seconds for v in views])
    cpu = np.array([v.cpu_seconds for v in views])
    same, changed = sum(r.same_id for r in results), sum(r.changed_id for r in results)
    return {
        "scenes": len(results), "views": len(views),
        "mean_mask_iou": round(float(np.mean([i for v in views for i in v.ious])), 4),
        "instance_count_accuracy": round(float(np.mean([v.predicted == v.visible for v in views])), 4),
        "over_segmented_views": sum(v.predicted > v.visible for v in views),
        "under_segmented_views": sum(v.predicted < v.visible for v in views),
        "median_centroid_error_m": round(float(np.median([e for v in views for e in v.centroid_errors])), 5),
        "id_consistency": round(same / max(1, same + changed), 4), "id_pairs": same + changed,
        "latency_p50_s": round(float(np.percentile(seconds, 50)), 4),
        "latency_p95_s": round(float(np.percentile(seconds, 95)), 4),
        "latency_p50_frame_periods": round(float(np.percentile(seconds, 50)) / frame_period_s, 3),
        "latency_p95_frame_periods": round(float(np.percentile(seconds, 95)) / frame_period_s, 3),
        "cpu_p50_s": round(float(np.percentile(cpu, 50)), 4),
        "cpu_p95_s": round(float(np.percentile(cpu, 95)), 4),
        "cpu_p50_frame_periods": round(float(np.percentile(cpu, 50)) / frame_period_s, 3),
        "cpu_p95_frame_periods": round(float(np.percentile(cpu, 95)) / frame_period_s, 3),
        "by_kind": by_kind(views),
    }


def category_deck(rng: np.random.Generator):
    """Categories without end: every category once in a shuffled order, then again in another."""
    while True:
        yield from rng.permutation(sorted(CATEGORIES)).tolist()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=100, help="primitive scenes")
    parser.add_argument("--procedural-scenes", type=int, default=50, help="SimSNARE object scenes (0: none)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--tolerance", type=float, default=0.04, help="id association tolerance, metres")
    args = parser.parse_args()
    camera = yaml.safe_load((config_dir() / "sim.yaml").read_text())["/**/camera"]["ros__parameters"]
    frame_period = 1.0 / float(camera["rate_hz"])
    world, segmenter = SimWorld(), Segmenter(seed=args.seed)
    rng = np.random.default_rng(args.seed)

    def vantages(index: int) -> list[str]:
        return ["initial", SECOND_VANTAGES[index % len(SECOND_VANTAGES)]]

    primitives = [evaluate_scene(world, segmenter, random_scene(rng, int(rng.integers(2, 6)), touching=i % 2 == 0),
                                 vantages(i), args.tolerance)
                  for i in tqdm(range(args.scenes), desc="primitive scenes")]
    deck = category_deck(rng)
    procedural = [evaluate_views(world, segmenter, place_procedural(
        world, rng, [build_object(next(deck), int(rng.integers(100_000))) for _ in range(int(rng.integers(2, 4)))]),
        vantages(i), args.tolerance)
                  for i in tqdm(range(args.procedural_scenes), desc="procedural scenes")]
    figures = {"primitives": summary(primitives, frame_period), "goals": GOALS,
               "camera_rate_hz": float(camera["rate_hz"]), "load_average_1min": round(os.getloadavg()[0], 2),
               "cpu_count": os.cpu_count(), "seed": args.seed}
    if procedural:
        figures["procedural"] = summary(procedural, frame_period)
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
