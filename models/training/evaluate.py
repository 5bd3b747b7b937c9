"""Evaluate a checkpoint's heads on a dataset's folds, the paper's way; test-fold leaderboard predictions.

    python -m snare_ros.models.training.evaluate --config config/models/simsnare.yaml [--checkpoint PATH] [--seed 0]

The features are the config's (for our own encoder: extracted by the training CLI). Prints one JSON
object: head -> fold -> metrics; --leaderboard DIR writes <head>_test_results.json for the test fold.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch

from ..checkpoint import read_checkpoint
from ..grounding import DEFAULT_CHECKPOINT, load_head
from .features import FeatureData
from .loop import VIEW_SETS, evaluate
from .report import leaderboard_predictions, write_json
from .train import load_config


def evaluate_checkpoint(checkpoint: Path, data: FeatureData, seed: int, leaderboard: Path | None) -> dict:
    meta, tensors = read_checkpoint(checkpoint)
    folds = data.load()
    out: dict = {}
    for kind, spec in meta.get("heads", {}).items():
        head = load_head(checkpoint, kind, meta, tensors)
        for name, fold in folds.items():
            if name == "train":
                continue
            result = evaluate(head, fold, spec["views"], seed)
            out.setdefault(kind, {})[name] = result.metrics
            if leaderboard is not None and name == "test":
                write_json(leaderboard / f"{kind}_test_results.json",
                           leaderboard_predictions(fold, result, VIEW_SETS[spec["views"]]))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", required=True)
    parser.add_argument("--checkpoint", type=Path, default=DEFAULT_CHECKPOINT)
    parser.add_argument("--seed", type=int, default=0, help="seeds the random second views")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--leaderboard", type=Path, help="folder for test-fold predictions")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    data = FeatureData.from_config(load_config(args.config, args.set)["data"])
    print(json.dumps(evaluate_checkpoint(args.checkpoint, data, args.seed, args.leaderboard)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
