"""Feature files in the real SNARE release's format, and folds turned into tensors for the heads.

Image features: gzipped JSON dict "<object id>-<i>" -> floats (i = 6..13 the horizontal views).
Text features: gzipped JSON dict annotation -> floats. Both real SNARE (CLIP) and SimSNARE (any of our
encoders) are stored this way, so one training and evaluation path serves both datasets.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import random
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from snare_ros.constants import NUM_VIEWS
from snare_ros.dataset.snare_format import Record, load_records, view_key

from ..heads import normalise

UNLABELLED = -1
IMAGE_FILE = "image_features.json.gz"
TEXT_FILE = "text_features.json.gz"


def read_feature_file(path: str | Path) -> dict[str, np.ndarray]:
    """Key -> float32 vector; a file that is not a gzipped JSON dict of equal-length lists is an error."""
    try:
        with gzip.open(path, "rt") as f:
            raw = json.load(f)
    except (OSError, EOFError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: not a gzipped JSON feature file ({err})") from err
    if not isinstance(raw, dict) or not raw:
        raise ValueError(f"{path}: expected a non-empty JSON dict of key -> feature list")
    features = {key: np.asarray(value, np.float32) for key, value in raw.items()}
    dims = {v.shape for v in features.values()}
    if len(dims) != 1 or len(next(iter(dims))) != 1:
        raise ValueError(f"{path}: features have differing shapes {sorted(dims)[:3]}")
    return features


def write_feature_file(path: str | Path, features: dict[str, np.ndarray]) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with gzip.open(path, "wt") as f:
        json.dump({key: np.asarray(value, np.float64).round(6).tolist() for key, value in features.items()}, f)


def file_fingerprint(paths: list[str | Path]) -> str:
    """Short sha256 over the files' bytes: which data a checkpoint was trained on."""
    digest = hashlib.sha256()
    for path in paths:
        digest.update(Path(path).read_bytes())
    return digest.hexdigest()[:16]


def with_distractor(record: Record, pool: list[str]) -> Record:
    """A one-object record (real val has 6) gets a distractor chosen by a seed from the record itself."""
    if len(record.objects) >= 2:
        return record
    rng = random.Random(f"{record.annotation}|{record.objects[0]}")
    distractor = rng.choice(sorted(o for o in pool if o != record.objects[0]))
    referent_at = rng.randrange(2)
    objects = (record.objects[0], distractor) if referent_at == 0 else (distractor, record.objects[0])
    ans = None if record.ans is None else referent_at
    return Record(record.annotation, objects, ans, record.visual)


@dataclass(frozen=True)
class FeatureFold:
    """One fold as index tensors into per-object view features and per-annotation text features."""

    records: list[Record]
    object_views: torch.Tensor  # [O, 8, D], L2-normalised
    texts: torch.Tensor  # [A, D], L2-normalised
    object_index: torch.Tensor  # [R, M] long
    text_index: torch.Tensor  # [R] long
    labels: torch.Tensor  # [R] long, UNLABELLED where the fold hides the answer
    visual: torch.Tensor  # [R] bool

    def __len__(self) -> int:
        return len(self.records)

    @property
    def labelled(self) -> bool:
        return bool((self.labels != UNLABELLED).all())

    def batch(self, rows: torch.Tensor, views: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Text [B, D] and view features [B, M, n, D] of the rows, views [B, M, n] indexing 0..7."""
        objects = self.object_index[rows]
        return self.texts[self.text_index[rows]], self.object_views[objects[..., None], views]


def build_fold(records: list[Record], image_features: dict[str, np.ndarray],
               text_features: dict[str, np.ndarray], source: str = "") -> FeatureFold:
    """Index a fold; a key absent from the feature files is an error naming the key and source."""
    pool = sorted({o for r in records for o in r.objects})
    records = [with_distractor(r, pool) for r in records]
    counts = {len(r.objects) for r in records}
    if len(counts) != 1:
        raise ValueError(f"{source}: records list differing numbers of objects {sorted(counts)}")
    objects = sorted({o for r in records for o in r.objects})
    annotations = sorted({r.annotation for r in records})
    missing = [view_key(o, v) for o in objects for v in range(NUM_VIEWS) if view_key(o, v) not in image_features]
    missing_text = [a for a in annotations if a not in text_features]
    if missing or missing_text:
        raise ValueError(f"{source}: {len(missing)} view keys (e.g. {missing[:2]}) and {len(missing_text)} "
                         f"annotations (e.g. {missing_text[:2]}) are missing from the feature files")
    views = np.stack([[image_features[view_key(o, v)] for v in range(NUM_VIEWS)] for o in objects])
    texts = np.stack([text_features[a] for a in annotations])
    return indexed_fold(records, objects, views, annotations, texts)


def indexed_fold(records: list[Record], objects: list[str], views: np.ndarray, annotations: list[str],
                 texts: np.ndarray) -> FeatureFold:
    """The fold over views [O, V, D] of `objects` and texts [A, D] of `annotations`, in those orders."""
    object_row = {o: i for i, o in enumerate(objects)}
    text_row = {a: i for i, a in enumerate(annotations)}
    return FeatureFold(
        records=records,
        object_views=normalise(torch.from_numpy(np.asarray(views, np.float32))),
        texts=normalise(torch.from_numpy(np.asarray(texts, np.float32))),
        object_index=torch.tensor([[object_row[o] for o in r.objects] for r in records]),
        text_index=torch.tensor([text_row[r.annotation] for r in records]),
        labels=torch.tensor([UNLABELLED if r.ans is None else r.ans for r in records]),
        visual=torch.tensor([bool(r.visual) for r in records]),
    )


@dataclass(frozen=True)
class FeatureData:
    """Where a dataset's folds and feature files are; the same shape for real SNARE and SimSNARE."""

    folds: dict[str, Path]
    image_features: Path
    text_features: Path

    @classmethod
    def from_config(cls, config: dict) -> FeatureData:
        """Explicit feature files (real SNARE), or a features_dir our extraction writes (SimSNARE)."""
        folds = {name: Path(p) for name, p in config["folds"].items()}
        if "features_dir" in config:
            return cls(folds, Path(config["features_dir"]) / IMAGE_FILE, Path(config["features_dir"]) / TEXT_FILE)
        return cls(folds, Path(config["image_features"]), Path(config["text_features"]))

    def fingerprint(self) -> str:
        return file_fingerprint([*self.folds.values(), self.image_features, self.text_features])

    def load(self) -> dict[str, FeatureFold]:
        image_features = read_feature_file(self.image_features)
        text_features = read_feature_file(self.text_features)
        return {name: build_fold(load_records(path), image_features, text_features, str(path))
                for name, path in self.folds.items()}
