"""Two grounding checkpoints on the same SimSNARE records, paired: what a retrained model buys, and where.

    .venv/bin/python benchmarks/checkpoints.py --baseline OLD.pt [--candidate NEW.pt] [--dataset data/simsnare_full]
        [--folds val,test] [--heads zero-shot,match,lagor] [--records N] [--seed 0] [--candidate-fusion scores]
        [--views one|two|all]

Each checkpoint's own encoder makes the features of the dataset's folds (kept under data/features/, keyed by
checkpoint and dataset); each head named is run the paper's way (all 8 start views, the head's own view count, the same
random second views for both checkpoints). A model's score on a record is its accuracy over the 8 start views,
so records, not start views, are the paired units: the difference per fold, split and phenomenon is the mean
of the per-record differences, with a 95% interval and a paired t-test; "flips" count the records one
checkpoint gets right more often than the other. --candidate-fusion scores has the candidate's heads score each
view alone and average the scores (with the baseline the same checkpoint: what score fusion buys); --views
runs every head on one view set instead of its own. Splits: all, visual, blind; phenomena are
models/training/phenomena.py's (from the words alone). --candidate defaults to the shipped checkpoint. A fold
may be a records file instead: `--dataset data/simsnare --folds benchmarks/written_expressions.json` runs the
61 expressions written by hand, from the views alone and without the generator, for 30 test-fold pairs
(38 visual, 23 blind; README, Benchmarks). The last line of stdout is the JSON of figures.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time
from pathlib import Path

import numpy as np
import torch
from scipy import stats

from snare_ros.constants import NUM_VIEWS
from snare_ros.dataset.simsnare.generate import dataset_version
from snare_ros.dataset.snare_format import load_records, view_key
from snare_ros.models.checkpoint import load_module_weights, read_checkpoint
from snare_ros.models.encoders import MiniLMCNNEncoder
from snare_ros.models.grounding import DEFAULT_CHECKPOINT, build_encoder, load_head
from snare_ros.models.heads import FUSIONS, fused
from snare_ros.models.training.extract import extract_features
from snare_ros.models.training.features import FeatureFold
from snare_ros.models.training.loop import VIEW_SETS, evaluate
from snare_ros.models.training.phenomena import PHENOMENA, phenomena

FEATURES_ROOT = Path("data/features")


def checkpoint_scores(checkpoint: Path, dataset: Path, folds: list[str], heads: list[str], seed: int,
                      records: int | None, fusion: str = "features", view_set: str | None = None,
                      ) -> tuple[dict[str, FeatureFold], dict[str, dict[str, np.ndarray]]]:
    """The folds' features under the checkpoint's own encoder (extracted once, then read back), and for each
    head and fold each sampled record's accuracy over the 8 start views (the same seeded sample for any
    checkpoint of the dataset), the views combined by fusion (heads.FUSIONS), view_set or each head's own."""
    meta, tensors = read_checkpoint(checkpoint)
    encoder = build_encoder(meta.get("encoder", {}), checkpoint)
    if not isinstance(encoder, MiniLMCNNEncoder):
        raise SystemExit(f"{checkpoint}: holds a {encoder.kind!r} encoder; this compares the offline MiniLM + CNN")
    load_module_weights(checkpoint, encoder, "encoder", tensors)
    paths = {name: fold_path(dataset, name) for name in folds}
    written = [str(path.resolve()) for name, path in paths.items() if is_records_file(name)]
    digest = hashlib.sha256(checkpoint.read_bytes() + str([str(dataset.resolve()), *written]).encode()
                            ).hexdigest()[:12]
    data = extract_features(encoder, paths, dataset / "views", FEATURES_ROOT / f"checkpoint-{digest}",
                            Path("data/cache"), progress=False, dataset_version=dataset_version(list(paths.values())))
    features = data.load()
    rng = np.random.default_rng(seed)
    rows = {name: np.sort(rng.choice(len(fold), min(records or len(fold), len(fold)), replace=False))
            for name, fold in features.items()}
    scores: dict[str, dict[str, np.ndarray]] = {}
    for kind in heads:
        head = fused(load_head(checkpoint, kind, meta, tensors), fusion)
        for name, fold in features.items():
            probabilities = evaluate(head, fold, view_set or meta["heads"][kind]["views"], seed).probabilities
            correct = probabilities.argmax(-1) == fold.labels.numpy()
            scores.setdefault(kind, {})[name] = correct[:, rows[name]].mean(axis=0)
    return {name: subset(fold, rows[name]) for name, fold in features.items()}, scores


def is_records_file(fold: str) -> bool:
    """--folds names a records file (benchmarks/written_expressions.json) rather than a dataset fold ("val")."""
    return fold.endswith(".json")


def fold_path(dataset: Path, fold: str) -> Path:
    """A dataset fold or a records file of the dataset's objects (is_records_file); SystemExit naming the
    objects the dataset has no views of."""
    if not is_records_file(fold):
        return dataset / f"{fold}.json"
    path = Path(fold)
    missing = sorted({o for r in load_records(path) for o in r.objects
                      if not all((dataset / "views" / f"{view_key(o, v)}.png").is_file() for v in range(NUM_VIEWS))})
    if missing:
        raise SystemExit(f"{path}: {dataset} has no views of {', '.join(missing[:5])}"
                         f"{' and more' if len(missing) > 5 else ''}")
    return path


def paired(baseline: np.ndarray, candidate: np.ndarray) -> dict:
    """Mean per-record difference (points), its 95% interval, a paired t-test and the flips each way."""
    diff = 100.0 * (candidate - baseline)
    n = len(diff)
    mean = float(diff.mean()) if n else float("nan")
    half = float(stats.t.ppf(0.975, n - 1) * diff.std(ddof=1) / np.sqrt(n)) if n > 1 else float("nan")
    p = float(stats.ttest_rel(candidate, baseline).pvalue) if n > 1 and diff.any() else 1.0
    return {"n": n, "baseline": round(100.0 * float(baseline.mean()), 2),
            "candidate": round(100.0 * float(candidate.mean()), 2), "difference": round(mean, 2),
            "interval": [round(mean - half, 2), round(mean + half, 2)], "p": p,
            "flips": [int((diff < 0).sum()), int((diff > 0).sum())]}


def subset(fold: FeatureFold, rows: np.ndarray) -> dict:
    """What groups() reads of the sampled records: their visual flags and phenomena."""
    return {"visual": fold.visual.numpy()[rows], "shown": [phenomena(fold.records[i].annotation) for i in rows]}


def groups(records: dict) -> dict[str, np.ndarray]:
    """Record masks of each split and phenomenon, and of blind records within negation and plain."""
    visual, shown = records["visual"], records["shown"]
    masks = {"all": np.ones(len(visual), bool), "visual": visual, "blind": ~visual}
    for name in PHENOMENA:
        masks[name] = np.array([name in s for s in shown])
    masks["negation, blind"] = masks["negation"] & ~visual
    masks["plain, blind"] = masks["plain"] & ~visual
    return {name: mask for name, mask in masks.items() if mask.any()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--baseline", type=Path, required=True)
    parser.add_argument("--candidate", type=Path, default=DEFAULT_CHECKPOINT)
    parser.add_argument("--dataset", type=Path, default=Path("data/simsnare_full"))
    parser.add_argument("--folds", default="val,test",
                        help="dataset folds, or records files of the dataset's objects (names ending in .json)")
    parser.add_argument("--heads", default="zero-shot,match,lagor")
    parser.add_argument("--records", type=int, help="at most this many records per fold (a seeded sample)")
    parser.add_argument("--seed", type=int, default=0, help="seeds the random second views and the sample")
    parser.add_argument("--candidate-fusion", choices=FUSIONS, default="features",
                        help="how the candidate's heads combine views (the baseline's: features, the paper's)")
    parser.add_argument("--views", choices=VIEW_SETS, help="the view set for every head (default: each head's own)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    start = time.perf_counter()
    folds, heads = args.folds.split(","), args.heads.split(",")
    (records, baseline), (_, candidate) = (
        checkpoint_scores(path, args.dataset, folds, heads, args.seed, args.records, fusion, args.views)
        for path, fusion in ((args.baseline, "features"), (args.candidate, args.candidate_fusion)))
    figures: dict = {}
    print("| head | fold | records | baseline | candidate | difference [95%] | p | flips (worse / better) |")
    print("|---|---|---|---|---|---|---|---|")
    for kind in heads:
        for name in folds:
            for group, mask in groups(records[name]).items():
                result = paired(baseline[kind][name][mask], candidate[kind][name][mask])
                figures.setdefault(kind, {}).setdefault(name, {})[group] = result
                low, high = result["interval"]
                print(f"| {kind} | {name} {group} | {result['n']} | {result['baseline']:.1f} | "
                      f"{result['candidate']:.1f} | {result['difference']:+.1f} [{low:+.1f}, {high:+.1f}] | "
                      f"{result['p']:.2g} | {result['flips'][0]} / {result['flips'][1]} |")
    print(json.dumps({"baseline": str(args.baseline), "candidate": str(args.candidate), "dataset": str(args.dataset),
                      "candidate_fusion": args.candidate_fusion, "views": args.views,
                      "seed": args.seed, "figures": figures, "seconds": round(time.perf_counter() - start, 1)}))


if __name__ == "__main__":
    main()
