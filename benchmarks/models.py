"""Grounding-model benchmark: head training time on SNARE-sized features, and decision latency per encoder.

    .venv/bin/python benchmarks/models.py [--size small|snare] [--epochs 2] [--clip]

Training: MATCH (two views) and LaGOR on synthetic features of SNARE's size (39,104 train / 2,310 val
expressions, 8 views, 512-d); seconds per epoch are measured over --epochs epochs and projected to the
protocol's 50. Latency: one decision, 2 candidates x 2 views, text included, batch 1, split into text
encoder, image encoder and head; the default checkpoint, and with --clip a random-weight ViT-B/32
(same compute as the real one). Ratios compare against MATCH (training) and the whole decision (latency).
Prints one JSON object on the last line.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from snare_ros.crops import square_crop
from snare_ros.models import load_grounding_model
from snare_ros.models.checkpoint import save_checkpoint
from snare_ros.models.grounding import DEFAULT_CHECKPOINT
from snare_ros.models.heads import LagorHead
from snare_ros.models.training.features import build_fold
from snare_ros.models.training.loop import RunSpec, TrainConfig, train_head

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "test"))  # the test fixtures, not installed
from fixtures.clip_local import write_random_clip  # noqa: E402
from fixtures.synthetic import synthetic_features  # noqa: E402

SIZES = {"small": (800, {"train": 4000, "val": 300}), "snare": (7881, {"train": 39104, "val": 2310})}
PROTOCOL_EPOCHS = 50


def training_times(size: str, epochs: int) -> dict:
    objects, records = SIZES[size]
    fold_records, image, text = synthetic_features(objects=objects, records=records, seed=0)
    folds = {name: build_fold(recs, image, text, name) for name, recs in fold_records.items()}
    config = TrainConfig(epochs=epochs)
    out, match = {}, None
    for spec in (RunSpec("MATCH two", "match", "two", "max"), RunSpec("LaGOR two", "lagor", "two", "max")):
        start = time.perf_counter()
        trained = train_head(spec, folds, config, seed=0, init=match, progress=True)
        per_epoch = (time.perf_counter() - start) / epochs
        match = match or trained.head
        out[spec.head] = {"seconds_per_epoch": round(per_epoch, 3),
                          "projected_50_epochs_s": round(per_epoch * PROTOCOL_EPOCHS, 1),
                          "measured_epochs": epochs, "val_accuracy": round(trained.val.metrics["all"], 2)}
    out["lagor_over_match"] = round(out["lagor"]["seconds_per_epoch"] / out["match"]["seconds_per_epoch"], 3)
    out["train_records"], out["val_records"] = records["train"], records["val"]
    return out


def robot_crops(count: int) -> list[np.ndarray]:
    rng = np.random.default_rng(0)
    crops = []
    for _ in range(count):
        frame = rng.integers(0, 255, (480, 640, 3), dtype=np.uint8)
        mask = np.zeros((480, 640), bool)
        mask[200:300, 250:380] = True
        crops.append(square_crop(frame, mask))
    return crops


def median_ms(fn, repeats: int) -> float:
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return round(1000 * float(np.median(times)), 2)


def decision_latency(checkpoint: Path, head: str, repeats: int) -> dict:
    model = load_grounding_model(checkpoint, head=head)
    crops = robot_crops(4)
    expression = ["the tall white mug with a handle"]
    text = model.encode_text(expression)[0]
    views = model.encode_images(crops).reshape(2, 2, -1)
    parts = {"text_encoder_ms": median_ms(lambda: model.encode_text(expression), repeats),
             "image_encoder_ms": median_ms(lambda: model.encode_images(crops), repeats),
             "head_ms": median_ms(lambda: model.decide(text, views), repeats),
             "total_ms": median_ms(lambda: model.decide(model.encode_text(expression)[0],
                                                        model.encode_images(crops).reshape(2, 2, -1)), repeats)}
    parts["head_share_of_total"] = round(parts["head_ms"] / parts["total_ms"], 4)
    return parts


def clip_checkpoint(folder: Path) -> Path:
    clip = write_random_clip(folder / "clip", size="vit-b32")
    path = folder / "clip-lagor.pt"
    save_checkpoint(path, {"encoder": {"kind": "clip", "path": str(clip)},
                           "heads": {"lagor": {"kind": "lagor", "pool": "max", "views": "two", "dim": 512}}},
                    {"heads.lagor": LagorHead()})
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--size", choices=sorted(SIZES), default="snare")
    parser.add_argument("--epochs", type=int, default=2, help="epochs measured (projected to 50)")
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--clip", action="store_true", help="also time a random-weight CLIP ViT-B/32")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    result = {"threads": args.threads, "size": args.size,
              "latency": {"minilm-cnn (default checkpoint), LaGOR": decision_latency(DEFAULT_CHECKPOINT, "lagor",
                                                                                     args.repeats)}}
    if args.clip:
        with tempfile.TemporaryDirectory() as folder:
            result["latency"]["clip ViT-B/32 (random weights), LaGOR"] = decision_latency(
                clip_checkpoint(Path(folder)), "lagor", args.repeats)
    result["training"] = training_times(args.size, args.epochs)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
