"""One CLI for both datasets: encoder (SimSNARE only), features, then heads over seeds, table and checkpoint.

    python -m snare_ros.models.training.train --config config/models/simsnare.yaml --seeds 0-9
    python -m snare_ros.models.training.train --config config/models/snare.yaml --seeds 0-9 --set train.epochs=20

Writes to the config's output folder: results.json (per seed), summary.json, table.md, plot.png,
leaderboard/<row>_test_results.json and checkpoint.pt (encoder + the ship seed's heads); --ship copies
the checkpoint (e.g. to models/checkpoints/default.pt). All are rewritten after every seed, so an
interrupted run leaves valid outputs for the seeds it finished.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing
import os
import shutil
import sys
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import torch
import yaml
from tqdm import tqdm

from snare_ros.dataset.simsnare.generate import dataset_version

from ..checkpoint import load_module_weights, read_checkpoint, save_checkpoint
from ..encoders import MiniLMCNNEncoder
from .contrastive import ContrastiveConfig, load_view_images, train_encoder
from .extract import extract_features
from .features import FeatureData, FeatureFold
from .loop import VIEW_SETS, RunSpec, TrainConfig, TrainedHead, second_view_gains, train_head
from .report import leaderboard_predictions, markdown_table, plot, summarise, welch_tests, write_json

STAGES = ("encoder", "features", "heads")


def parse_seeds(text: str) -> list[int]:
    """'0-9' or '0,2,5' or '3'."""
    seeds: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        seeds += list(range(int(lo), int(hi or lo) + 1))
    return seeds


def load_config(path: str | Path, overrides: list[str]) -> dict:
    """YAML config with dotted-key overrides (train.epochs=5); values are parsed as YAML."""
    config = yaml.safe_load(Path(path).read_text())
    for item in overrides:
        key, sep, value = item.partition("=")
        if not sep:
            raise ValueError(f"--set needs key=value, got {item!r}")
        node = config
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = yaml.safe_load(value)
    return config


def pretraining_views(data_config: dict, resolution: int, cache_dir: Path | None, with_parts: bool = False,
                      ) -> tuple[list[dict], np.ndarray, np.ndarray | None]:
    """The objects whose view captions pre-train the encoder, their views and, with_parts, their part crops
    (the parts/ folder beside each views/ folder): the dataset's train fold
    (never a val or test object) and every object of each caption pool (`data.caption_pools`: SimSNARE
    datasets of another seed, whose objects are other instances; CLIP's web images hold every category
    of SNARE, a train fold's captions only its own)."""
    sources = [(Path(data_config["objects"]), Path(data_config["views"]), True)]
    sources += [(Path(pool["objects"]), Path(pool["views"]), False) for pool in data_config.get("caption_pools", [])]
    objects: list[dict] = []
    images: list[np.ndarray] = []
    part_maps: list[np.ndarray] = []
    seen: set[str] = set()
    for objects_file, views, train_only in sources:
        entries = {o: e for o, e in json.loads(objects_file.read_text()).items()
                   if e["fold"] == "train" or not train_only}
        if not entries:
            raise ValueError(f"{objects_file}: no objects to pre-train the encoder on")
        clash = seen & set(entries)
        if clash:
            raise ValueError(f"{objects_file}: objects {sorted(clash)[:3]} are in another pre-training source too: "
                             "a caption pool must be made with another seed")
        ids = sorted(entries)
        seen.update(ids)
        objects += [entries[o] for o in ids]
        images.append(load_view_images(views, ids, resolution, cache_dir))
        if with_parts:
            part_maps.append(load_view_images(views.parent / "parts", ids, resolution, cache_dir, labels=True))
    return objects, np.concatenate(images), np.concatenate(part_maps) if with_parts else None


def encoder_and_features(config: dict, stages: set[str], out_dir: Path, progress: bool) -> tuple[dict, FeatureData,
                                                                                               MiniLMCNNEncoder | None]:
    """The encoder description, the feature files, and our own encoder's module when it has weights."""
    spec, data_config = dict(config["encoder"]), config["data"]
    if spec["kind"] != MiniLMCNNEncoder.kind:
        return spec, FeatureData.from_config(data_config), None
    folds = {name: Path(p) for name, p in data_config["folds"].items()}
    version = dataset_version([*folds.values(), Path(data_config["objects"])])
    encoder_file = out_dir / "encoder.pt"
    cache_dir = Path(data_config.get("cache_dir", "data/cache"))
    contrastive = ContrastiveConfig(**{**config.get("contrastive", {}), "resolution": spec["resolution"],
                                       "pooled": spec.get("pooled", False)})
    settings = {"encoder_seed": int(config.get("encoder_seed", 0)), **dataclasses.asdict(contrastive)}
    if "encoder" in stages or not encoder_file.is_file():
        objects, images, part_maps = pretraining_views(data_config, contrastive.resolution, cache_dir,
                                                       bool(contrastive.part_map_weight))
        encoder = train_encoder(objects, images, contrastive, seed=settings["encoder_seed"],
                                progress=progress, part_maps=part_maps)
        save_checkpoint(encoder_file, {"encoder": encoder.spec(), "heads": {}, "dataset_version": version,
                                       "pretraining": settings}, {"encoder": encoder})
    # Always the weights as stored (float16), so features match those of any later run and of the checkpoint.
    meta, tensors = read_checkpoint(encoder_file)
    if meta.get("dataset_version") != version:
        raise ValueError(f"{encoder_file} was pre-trained on SimSNARE version {meta.get('dataset_version')}, the data "
                         f"is version {version}: run the encoder stage again")
    check_pretraining(encoder_file, meta.get("pretraining"), settings)
    encoder = MiniLMCNNEncoder.from_spec(meta["encoder"])
    load_module_weights(encoder_file, encoder, "encoder", tensors)
    data = extract_features(encoder, folds, Path(data_config["views"]), Path(data_config["features_dir"]),
                            cache_dir, progress, version)
    return encoder.spec(), data, encoder


def check_pretraining(encoder_file: Path, stored: dict | None, settings: dict) -> None:
    """A stored encoder is reused only for the settings it was pre-trained with: features of another encoder
    than the config describes would be reported under the config's name."""
    if stored is None:
        print(f"warning: {encoder_file} does not record its pre-training settings (made before they were kept); "
              "reusing it as it is", file=sys.stderr)
        return
    changed = {key: (stored.get(key), value) for key, value in settings.items() if stored.get(key) != value}
    if changed:
        listed = ", ".join(f"{key} {old!r} -> {new!r}" for key, (old, new) in sorted(changed.items()))
        raise ValueError(f"{encoder_file} was pre-trained with other settings than the config's ({listed}): run "
                         "the encoder stage again (--stages encoder,features,heads) or set another output")


def run_seed(rows: list[RunSpec], folds: dict[str, FeatureFold], train: TrainConfig, seed: int,
             progress: bool) -> dict[str, tuple[TrainedHead, float]]:
    """Every row for one seed: (trained head, seconds it took)."""
    trained: dict[str, tuple[TrainedHead, float]] = {}
    for spec in rows:
        start = time.perf_counter()
        init = trained[spec.init][0].head if spec.init else None
        trained[spec.name] = (train_head(spec, folds, train, seed, init, progress), time.perf_counter() - start)
    return trained


def trained_seeds(rows: list[RunSpec], folds: dict[str, FeatureFold], train: TrainConfig, seeds: list[int],
                  jobs: int, progress: bool) -> Iterator[tuple[int, dict[str, tuple[TrainedHead, float]]]]:
    """Each seed's trained rows, in seed order; with jobs > 1 seeds train in parallel processes (one
    thread each), which is how a small-MLP workload uses more than one core."""
    if jobs == 1:
        for seed in seeds:
            yield seed, run_seed(rows, folds, train, seed, progress)
        return
    with ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("fork"), initializer=torch.set_num_threads,
                             initargs=(1,)) as pool:
        futures = [pool.submit(run_seed, rows, folds, train, seed, False) for seed in seeds]
        for seed, future in tqdm(zip(seeds, futures, strict=True), total=len(seeds), desc="seeds",
                                 disable=not progress):
            yield seed, future.result()


def seed_record(trained: TrainedHead, seconds: float) -> dict:
    out = {"val": trained.val.metrics, "best_epoch": trained.best_epoch, "seconds": round(seconds, 2)}
    if trained.spec.prior:
        out["prior_weight"] = trained.head.prior_weight
    if trained.test is not None:
        out["test"] = trained.test.metrics
    return out


def write_report(out_dir: Path, config: dict, results: dict, seeds: list[int], fingerprint: str,
                 command: str) -> tuple[str, dict]:
    """summary.json, table.md and plot.png for the seeds done so far; (table, summary)."""
    summary = summarise(results)
    tests = welch_tests(results, config.get("comparisons", []))
    write_json(out_dir / "summary.json", {"summary": summary, "tests": tests, "seeds": seeds,
                                          "data_fingerprint": fingerprint, "command": command})
    table = markdown_table(config["rows"], summary, tests, config.get("name", "results"))
    (out_dir / "table.md").write_text(table)
    plot(config["rows"], summary, out_dir / "plot.png")
    return table, summary


def rewrite_report(out_dir: Path, config: dict) -> str:
    """summary.json, table.md and plot.png again from results.json, with the config's current rows and
    comparisons (say, after adding a t-test); the data fingerprint and command stay those of the run."""
    results = json.loads((out_dir / "results.json").read_text())
    missing = [row["name"] for row in config["rows"] if row["name"] not in results]
    if missing:
        raise ValueError(f"{out_dir / 'results.json'} has no results for the config's rows {missing}: train them "
                         "(--stages features,heads) or leave them out of the config")
    run = json.loads((out_dir / "summary.json").read_text())
    seeds = sorted({int(seed) for per_seed in results.values() for seed in per_seed})
    table, _ = write_report(out_dir, config, results, seeds, run["data_fingerprint"], run["command"])
    return table


def ship_checkpoint(path: Path, config: dict, encoder_spec: dict, encoder: MiniLMCNNEncoder | None,
                    trained: dict[str, TrainedHead], gains: dict[str, dict], summary: dict, fingerprint: str,
                    command: str) -> None:
    """Encoder + the chosen rows' heads of one seed, with the configuration, data and metrics."""
    heads_meta, modules = {}, {}
    for kind, row in config["ship"]["heads"].items():
        t = trained[row]
        heads_meta[kind] = {"kind": t.spec.head, "pool": t.spec.pool, "views": t.spec.views, "dim": t.head.dim,
                            "prior_weight": getattr(t.head, "prior_weight", 0.0), "members": t.spec.members,
                            "row": row, "seed": t.seed, "best_epoch": t.best_epoch,
                            "val": t.val.metrics, "test": t.test.metrics if t.test else {},
                            "second_view_gain": gains[kind], "over_seeds": summary.get(row, {})}
        if list(t.head.parameters()):
            modules[f"heads.{kind}"] = t.head
    if encoder is not None:
        modules["encoder"] = encoder
    meta = {"encoder": encoder_spec, "heads": heads_meta, "dataset": config.get("name", ""),
            "dataset_version": dataset_version([*config["data"]["folds"].values()]),
            "data_fingerprint": fingerprint, "reproduce": command}
    save_checkpoint(path, meta, modules)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", required=True)
    parser.add_argument("--seeds", default="0")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--stages", default=",".join(STAGES), help=f"comma-separated subset of {STAGES}")
    parser.add_argument("--ship", type=Path, help="copy the resulting checkpoint here")
    parser.add_argument("--jobs", type=int, default=1, help="seeds trained in parallel processes")
    parser.add_argument("--report-only", action="store_true",
                        help="rewrite the table, tests and plot from the output folder's results.json; train nothing")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    torch.set_num_threads(int(os.environ.get("SNARE_THREADS", "1")))
    command = "python -m snare_ros.models.training.train " + " ".join(sys.argv[1:] if argv is None else argv)
    config = load_config(args.config, args.set)
    stages, progress = set(args.stages.split(",")), not args.no_progress
    out_dir = Path(config["output"])
    out_dir.mkdir(parents=True, exist_ok=True)
    if args.report_only:
        print(rewrite_report(out_dir, config))
        return 0
    encoder_spec, data, encoder = encoder_and_features(config, stages, out_dir, progress)
    if "heads" not in stages:
        return 0
    folds = data.load()
    rows = [RunSpec(**r) for r in config["rows"]]
    for r in rows:
        if r.views not in VIEW_SETS:
            raise ValueError(f"row {r.name!r}: views must be one of {sorted(VIEW_SETS)}")
    train = TrainConfig(**config.get("train", {}))
    seeds = parse_seeds(args.seeds)
    ship_seed = int(config["ship"].get("seed", seeds[0]))
    results: dict[str, dict[str, dict]] = {r.name: {} for r in rows}
    fingerprint, shipped, table = data.fingerprint(), None, ""
    for done, (seed, trained) in enumerate(trained_seeds(rows, folds, train, seeds, args.jobs, progress), start=1):
        for name, (t, seconds) in trained.items():
            results[name][str(seed)] = seed_record(t, seconds)
        write_json(out_dir / "results.json", results)
        table, summary = write_report(out_dir, config, results, seeds[:done], fingerprint, command)
        if shipped is None or seed == ship_seed:
            shipped = {name: t for name, (t, _) in trained.items()}
            gains = {kind: second_view_gains(shipped[row].head, folds["val"], seed)
                     for kind, row in config["ship"]["heads"].items()}
            for name, t in shipped.items():
                if t.test is not None and not folds["test"].labelled:
                    write_json(out_dir / "leaderboard" / f"{name.replace(' ', '_')}_test_results.json",
                               leaderboard_predictions(folds["test"], t.test, VIEW_SETS[t.spec.views]))
        ship_checkpoint(out_dir / "checkpoint.pt", config, encoder_spec, encoder, shipped, gains, summary,
                        fingerprint, command)
        if args.ship:
            args.ship.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(out_dir / "checkpoint.pt", args.ship)
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
