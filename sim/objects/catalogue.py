"""Objects of a SimSNARE dataset folder, rebuilt from the (category, seed) its objects.json records.

The dataset writes objects.json (snare_ros.dataset.simsnare); the simulator reads it here, so that a
scene naming a dataset object needs nothing of the dataset package (which itself builds on the sim).
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

from .categories import build_object
from .model import ObjectModel


@lru_cache(maxsize=8)
def _objects_index(path: str, mtime_ns: int) -> dict:
    del mtime_ns
    return json.loads(Path(path).read_text())


def load_object(dataset_dir: str | Path, object_id: str) -> ObjectModel:
    """The object with this id, rebuilt from its category and seed in dataset_dir/objects.json."""
    index_path = Path(dataset_dir) / "objects.json"
    index = _objects_index(str(index_path), index_path.stat().st_mtime_ns)
    if object_id not in index:
        raise KeyError(f"{object_id!r} is not in {index_path}")
    entry = index[object_id]
    model = build_object(entry["category"], entry["seed"])
    if model.object_id != object_id:
        raise ValueError(f"{index_path}: {object_id!r} rebuilds as {model.object_id!r}")
    return model
