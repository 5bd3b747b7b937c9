"""Synthetic features in the real SNARE files' format, for tests and the benchmark (real ones can't be had).

Each object belongs to one of a few categories (its identity is the category's prototype plus its own
part), each of the 8 views adds a shared view direction (so views are estimable), and each expression is
a noisy copy of its referent's category prototype; a record pairs two objects of different categories.
Folds follow the real release: test records carry no labels, val lists a few one-object records.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from snare_ros.constants import NUM_VIEWS
from snare_ros.dataset.snare_format import Record, save_records, view_key

from .features import FeatureData, write_feature_file


def synthetic_features(objects: int = 60, records: dict[str, int] | None = None, dim: int = 512, seed: int = 0,
                       single_object_val_records: int = 2, categories: int = 6
                       ) -> tuple[dict[str, list[Record]], dict[str, np.ndarray], dict[str, np.ndarray]]:
    """(fold -> records, image features, text features), in memory."""
    records = records or {"train": 400, "val": 120, "test": 120}
    rng = np.random.default_rng(seed)
    ids = [f"{rng.integers(2**63):016x}{i:016x}" for i in range(objects)]
    category = np.arange(objects) % categories
    prototype = rng.normal(size=(categories, dim))
    identity = prototype[category] + 0.5 * rng.normal(size=(objects, dim))
    view_direction = rng.normal(size=(NUM_VIEWS, dim))
    noise = rng.normal(size=(objects, NUM_VIEWS, dim))
    image = {view_key(o, v): 0.5 * identity[i] + noise[i, v] + 0.7 * view_direction[v]
             for i, o in enumerate(ids) for v in range(NUM_VIEWS)}
    text: dict[str, np.ndarray] = {}
    split = {"train": np.arange(objects // 2), "val": np.arange(objects // 2, 3 * objects // 4),
             "test": np.arange(3 * objects // 4, objects)}
    folds: dict[str, list[Record]] = {}
    for fold, count in records.items():
        folds[fold] = []
        for k in range(count):
            a, b = rng.choice(split[fold], 2, replace=False)
            while category[a] == category[b]:
                b = rng.choice(split[fold])
            ans = int(rng.integers(2))
            referent = (a, b)[ans]
            annotation = f"object {referent} phrasing {k}"
            text[annotation] = prototype[category[referent]] + rng.normal(size=dim)
            pair = (ids[a], ids[b])
            if fold == "test":
                folds[fold].append(Record(annotation, pair))
            elif fold == "val" and k < single_object_val_records:
                folds[fold].append(Record(annotation, (pair[ans],), 0, bool(k % 2)))
            else:
                folds[fold].append(Record(annotation, pair, ans, bool(k % 2)))
    return folds, image, text


def synthetic_snare(root: str | Path, **kwargs) -> FeatureData:
    """Write amt/folds_adversarial/{train,val,test}.json and the two feature files under root."""
    folds, image, text = synthetic_features(**kwargs)
    root = Path(root)
    paths = {fold: root / "amt" / "folds_adversarial" / f"{fold}.json" for fold in folds}
    for fold, path in paths.items():
        path.parent.mkdir(parents=True, exist_ok=True)
        save_records(path, folds[fold])
    data = FeatureData(paths, root / "shapenet-clipViT32-frames.json.gz", root / "langfeat-512-clipViT32.json.gz")
    write_feature_file(data.image_features, image)
    write_feature_file(data.text_features, text)
    return data


COLOURS = {"red": (200, 40, 40), "green": (40, 170, 60), "blue": (40, 70, 200), "yellow": (220, 200, 40)}
SHAPES = ("box", "bowl", "vase")  # SimSNARE categories, drawn as a square, a disc and a triangle


def draw_view(colour: tuple[int, int, int], shape: str, view: int, size: int) -> np.ndarray:
    """A crop-style image (grey background): the shape in its colour, with a dark mark that moves with the view."""
    import cv2

    from snare_ros.crops import BACKGROUND_RGB

    image = np.empty((size, size, 3), np.uint8)
    image[:] = BACKGROUND_RGB
    c, r = size // 2, size // 3
    if shape == "box":
        cv2.rectangle(image, (c - r, c - r), (c + r, c + r), colour, -1)
    elif shape == "bowl":
        cv2.circle(image, (c, c), r, colour, -1)
    else:
        cv2.fillPoly(image, [np.array([[c, c - r], [c - r, c + r], [c + r, c + r]])], colour)
    angle = 2 * np.pi * view / NUM_VIEWS
    mark = (int(c + 0.6 * r * np.cos(angle)), int(c + 0.6 * r * np.sin(angle)))
    cv2.circle(image, mark, max(1, size // 12), (20, 20, 20), -1)
    return image


def object_entry(colour: str, shape: str) -> dict:
    """An objects.json entry in SimSNARE's schema for a drawn shape."""
    every_view = list(range(NUM_VIEWS))
    return {"category": shape, "fold": "train", "seed": 0, "visible": {"label": every_view},
            "countable": {"label": every_view},
            "attributes": {"color": colour, "colors": sorted({colour, "black"}), "part_colors": {"label": "black"},
                           "parts": {"label": 1}, "shape": [], "height": 0.1, "width": 0.1,
                           "part_sizes": {"label": 0.02}}}


def synthetic_simsnare(root: str | Path, objects_per_kind: int = 2, records: dict[str, int] | None = None,
                       size: int = 64, seed: int = 0) -> dict[str, Path]:
    """A tiny SimSNARE-layout set: views/<id>-<6..13>.png, {train,val,test}.json (all labelled) and
    objects.json (every object in the train fold, for encoder pre-training).

    Objects are coloured shapes with a black label; visual expressions name the colour, blind ones the shape.
    """
    import cv2

    records = records or {"train": 120, "val": 40, "test": 40}
    rng = np.random.default_rng(seed)
    root = Path(root)
    (root / "views").mkdir(parents=True, exist_ok=True)
    kinds = [(colour, shape) for colour in COLOURS for shape in SHAPES]
    objects = {f"{k:08x}{i:024x}": kinds[k] for k in range(len(kinds)) for i in range(objects_per_kind)}
    for obj, (colour, shape) in objects.items():
        for v in range(NUM_VIEWS):
            rgb = draw_view(COLOURS[colour], shape, v, size)
            cv2.imwrite(str(root / "views" / f"{view_key(obj, v)}.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    ids = sorted(objects)
    (root / "objects.json").write_text(json.dumps({obj: object_entry(*objects[obj]) for obj in ids}))
    paths = {}
    for fold, count in records.items():
        fold_records = []
        for _ in range(count):
            a, b = (ids[i] for i in rng.choice(len(ids), 2, replace=False))
            while objects[a] == objects[b]:
                b = ids[rng.integers(len(ids))]
            ans, visual = int(rng.integers(2)), bool(rng.integers(2))
            colour, shape = objects[(a, b)[ans]]
            fold_records.append(Record(f"a {colour} thing" if visual else f"the {shape}", (a, b), ans, visual))
        paths[fold] = root / f"{fold}.json"
        save_records(paths[fold], fold_records)
    return paths
