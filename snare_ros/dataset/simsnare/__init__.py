"""SimSNARE: a SNARE-style benchmark rendered from the project's procedural objects.

Build it with `python -m snare_ros.dataset.simsnare [--preset tiny|medium|default] [--out DIR]`
(resumable: rerunning continues a partial render). Layout of DIR (default data/simsnare/):

- train.json, val.json, test.json: SNARE records {"visual", "annotation", "objects", "ans"} (read
  them with snare_format.load_records); folds split by category family, so no category is in two folds.
  Unlike the real test fold, SimSNARE's test records keep "ans" and "visual".
- views/<object id>-<k>.png: RGB crops (square_crop style, image_size square, 224 by default) for
  k = 6..13 = view 0..7 (snare_format.view_key); view i has the camera at azimuth i*45 degrees around
  the object, view 0 at its canonical front (+x), elevation 30-55 degrees, 0.4-0.55 m away.
- objects.json: id -> {category, fold, seed, attributes, visible, countable, camera}; visible and
  countable map each part role to the views showing some / all of its parts. load_object rebuilds
  the ObjectModel for spawning it in the robot's scene.
- manifest.json (preset, seed, image size), rendered.jsonl (resume log), summary.json (fold table,
  word shares, seconds, bytes), gallery.png (objects by views with their expressions).
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

from snare_ros.sim.objects import ObjectModel, build_object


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
