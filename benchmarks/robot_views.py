"""Two checkpoints on the robot's own crops, paired: what a model buys on the robot, in seconds instead of the
half hour of benchmarks/episodes.py, and whether its second look pays.

    .venv/bin/python benchmarks/robot_views.py --baseline OLD.pt [--candidate NEW.pt] [--views data/robot_views_test]
        [--candidate-views FOLDER] [--dataset data/simsnare] [--fold test] [--heads match,lagor] [--draws 8] [--seed 0]

--views is a folder of `python -m snare_ros.models.training.robot_views render --fold test` (the fold's objects
set out on the robot's table in seeded placements, the segmenter's crop of each from every vantage). Each record
is answered from the grounder's views: one (the initial view) and two (it and one second vantage of the same
placement), over --draws seeded draws of placement and vantage, the same for every checkpoint and head; a
record's score is its share right over the draws, so records are the paired units. Pairs per head: two views
against one for each checkpoint (does the second look pay?), and the candidate against the baseline on one
and on two views; each on all, visual and blind records, as benchmarks/checkpoints.py reports them (mean
per-record difference in points, 95% interval, paired t-test, flips). The last line of stdout is the JSON of
figures. --candidate-views answers the candidate from other crops of the same placements (another segmenter
setting rendered with the same --seed), so the same checkpoint twice compares two ways of cropping; records are
kept when both folders cover them. The intervals and p-values treat records as independent, but the records share
the few placements a folder holds (two per object by default): they say what holds for those placements. A second
`render --seed` of both folders shows how far another set of placements moves a difference (on the medium test
fold by up to 4.6 points, README).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from checkpoints import paired

from snare_ros.models.grounding import DEFAULT_CHECKPOINT, load_head
from snare_ros.models.training.robot_views import (
    RobotViews,
    fold_records,
    read_with_encoder,
    record_accuracy,
    robot_fold,
)


def scores(checkpoint: Path, views: RobotViews, records: list, heads: list[str], draws: int, seed: int
           ) -> tuple[np.ndarray, dict[str, dict[int, np.ndarray]]]:
    """The records' visual flags, and per head and view count each record's share right."""
    meta, tensors, encoder = read_with_encoder(checkpoint)
    data = robot_fold(views, records, encoder)
    return data.fold.visual.numpy(), {
        kind: {n: record_accuracy(load_head(checkpoint, kind, meta, tensors), data, n, draws, seed) for n in (1, 2)}
        for kind in heads}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--baseline", type=Path, required=True)
    parser.add_argument("--candidate", type=Path, default=DEFAULT_CHECKPOINT)
    parser.add_argument("--views", type=Path, default=Path("data/robot_views_test"))
    parser.add_argument("--candidate-views", type=Path, help="crops the candidate answers from (default: --views)")
    parser.add_argument("--dataset", type=Path, default=Path("data/simsnare"))
    parser.add_argument("--fold", choices=("train", "val", "test"), default="test")
    parser.add_argument("--heads", default="match,lagor")
    parser.add_argument("--draws", type=int, default=8, help="seeded draws of placement and vantage per record")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    start = time.monotonic()
    views = RobotViews.load(args.views)
    candidate_views = RobotViews.load(args.candidate_views) if args.candidate_views else views
    records = [r for r in fold_records(args.dataset, args.fold) if views.covers(r) and candidate_views.covers(r)]
    heads = args.heads.split(",")
    visual, base = scores(args.baseline, views, records, heads, args.draws, args.seed)
    _, cand = scores(args.candidate, candidate_views, records, heads, args.draws, args.seed)
    splits = {"all": np.ones_like(visual), "visual": visual, "blind": ~visual}
    comparisons = {}
    for kind in heads:
        pairs = {"baseline, two views vs one": (base[kind][1], base[kind][2]),
                 "candidate, two views vs one": (cand[kind][1], cand[kind][2]),
                 "one view, candidate vs baseline": (base[kind][1], cand[kind][1]),
                 "two views, candidate vs baseline": (base[kind][2], cand[kind][2])}
        for name, (first, second) in pairs.items():
            comparisons[f"{kind}: {name}"] = result = {split: paired(first[mask], second[mask])
                                                       for split, mask in splits.items()}
            print(f"{kind:6} {name:34} " + "  ".join(
                f"{split} {r['baseline']:.1f} -> {r['candidate']:.1f} ({r['difference']:+.2f} {r['interval']}, "
                f"p {r['p']:.2g})" for split, r in result.items()), flush=True)
    print(json.dumps({"baseline": str(args.baseline), "candidate": str(args.candidate), "views": str(args.views),
                      "candidate_views": str(args.candidate_views or args.views),
                      "fold": args.fold, "records": len(visual), "visual_records": int(visual.sum()),
                      "draws": args.draws, "seed": args.seed, "wall_s": round(time.monotonic() - start),
                      "seen_share": float(views.seen.mean()), "comparisons": comparisons}))


if __name__ == "__main__":
    main()
