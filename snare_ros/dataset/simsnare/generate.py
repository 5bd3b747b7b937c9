"""The SimSNARE pipeline: plan objects by fold, render their views (resumable), write expressions."""

from __future__ import annotations

import json
import time
import zlib
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from snare_ros.constants import NUM_VIEWS
from snare_ros.crops import DEFAULT_CROP_SIZE
from snare_ros.dataset.snare_format import Record, save_records, view_key
from snare_ros.sim.objects import FAMILIES, ObjectModel, build_object, object_id

from .expressions import TRACE_SHARE, Expression, describe
from .render import ViewCamera, ViewRenderer
from .report import summarise, write_gallery
from .visibility import Look, ViewMeasure, look

FOLDS = ("train", "val", "test")
FOLD_OF_FAMILY = {"drinkware": "val", "storage": "test", "tools": "test"}
FOLD_SHARES = {"train": 0.7, "val": 0.1, "test": 0.2}
CROSS_CATEGORY_RATE = 0.04
EXPRESSIONS_PER_TYPE = 3
DISTRACTOR_TRIES = 8
PROGRESS_FILE = "rendered.jsonl"
# Version 2: claims checked against what the rendered views show; version 3: proportion claims of the
# objects' own height/width as well as shown by their silhouettes (version 2 judged them on one camera's
# silhouettes alone); features, checkpoints and renders of another version are refused.
DATASET_VERSION = 3


@dataclass(frozen=True)
class Preset:
    objects: int
    categories_per_family: int | None = None
    # SNARE has about six expressions per object. The default preset has 2.5x fewer train objects than
    # SNARE's 6,153, so its train objects get more, for a train fold of SNARE's size (39,104 expressions):
    # how well MATCH transfers to unseen categories grows with the train fold's size.
    train_expressions_per_type: int = EXPRESSIONS_PER_TYPE


PRESETS = {"tiny": Preset(24, categories_per_family=2), "medium": Preset(850),
           "default": Preset(3500, train_expressions_per_type=8)}


@dataclass(frozen=True)
class PlannedObject:
    object_id: str
    category: str
    seed: int
    fold: str


def dataset_version(paths: list[Path]) -> int | None:
    """The SimSNARE version of the datasets holding these files (their folder's manifest.json), None
    for files of no SimSNARE dataset (the real SNARE release); ValueError for another version than
    this code writes, or a mix, so that old renders, features and checkpoints are refused, not mixed."""
    manifests = {Path(p).parent / "manifest.json" for p in paths}
    versions = {json.loads(m.read_text()).get("version", 1) for m in manifests if m.is_file()}
    if len(versions) > 1 or versions - {DATASET_VERSION}:
        raise ValueError(f"{', '.join(map(str, sorted(manifests)))}: SimSNARE version {sorted(versions)}; this "
                         f"code reads version {DATASET_VERSION}: regenerate it (python -m snare_ros.dataset.simsnare)")
    return versions.pop() if versions else None


def fold_of(category: str) -> str:
    family = next(f for f, members in FAMILIES.items() if category in members)
    return FOLD_OF_FAMILY.get(family, "train")


def plan_objects(preset: Preset, seed: int) -> list[PlannedObject]:
    """Objects per fold in FOLD_SHARES, spread evenly over the fold's categories (at least 2 each)."""
    categories = [c for members in FAMILIES.values() for c in members[:preset.categories_per_family]]
    planned = []
    for fold in FOLDS:
        members = [c for c in categories if fold_of(c) == fold]
        total = max(round(preset.objects * FOLD_SHARES[fold]), 2 * len(members))
        for k, category in enumerate(members):
            count = total // len(members) + (k < total % len(members))
            planned += [PlannedObject(object_id(category, seed * 100000 + i), category, seed * 100000 + i, fold)
                        for i in range(count)]
    return planned


def object_rng(seed: int, object_id: str, purpose: str) -> np.random.Generator:
    """A generator of its own for each object and purpose; object seeds repeat across categories."""
    return np.random.default_rng([seed, zlib.crc32(f"{object_id}/{purpose}".encode())])


def read_progress(out_dir: Path) -> dict[str, dict]:
    progress = out_dir / PROGRESS_FILE
    if not progress.exists():
        return {}
    return {e["object_id"]: e for e in map(json.loads, progress.read_text().splitlines())}


def adopt_renders(out_dir: Path, source: Path, planned: list[PlannedObject], settings: dict) -> None:
    """Hard-link the views of objects another dataset (same seed and image size) already rendered:
    a smaller preset's objects are a subset of a larger one's, with the same cameras."""
    theirs = json.loads((source / "manifest.json").read_text())
    keys = ("version", "seed", "image_size")
    made, wanted = ([str(d.get(k)) for k in keys] for d in (theirs, settings))
    if made != wanted:
        raise ValueError(f"{source} was made with version/seed/image size {'/'.join(made)}, not {'/'.join(wanted)}")
    mine = read_progress(out_dir)
    available = {o: e for o, e in read_progress(source).items() if has_view_files(source, o)}
    for folder in ("views", "parts"):
        (out_dir / folder).mkdir(parents=True, exist_ok=True)
    with (out_dir / PROGRESS_FILE).open("a") as log:
        for obj in planned:
            if obj.object_id in available and obj.object_id not in mine:
                for name in view_files(obj.object_id):
                    (out_dir / name).unlink(missing_ok=True)
                    (out_dir / name).hardlink_to(source / name)
                log.write(json.dumps(available[obj.object_id]) + "\n")


def view_files(object_id: str) -> list[str]:
    """An object's files under its dataset's folder: views/<key>.png, its crops, and parts/<key>.png, the
    part index + 1 at each of their pixels (0 off the object; objects.json's part_roles names the parts)."""
    return [f"{folder}/{view_key(object_id, i)}.png" for folder in ("views", "parts") for i in range(NUM_VIEWS)]


def has_view_files(root: Path, object_id: str) -> bool:
    return all((root / name).is_file() for name in view_files(object_id))


def render_all(out_dir: Path, planned: list[PlannedObject], image_size: int, seed: int) -> dict[str, dict]:
    """Render the views of every planned object not rendered yet (or rendered before part crops were
    kept); returns id -> {camera, measures}."""
    for folder in ("views", "parts"):
        (out_dir / folder).mkdir(parents=True, exist_ok=True)
    progress = out_dir / PROGRESS_FILE
    done = read_progress(out_dir)
    todo = [o for o in planned if o.object_id not in done or not has_view_files(out_dir, o.object_id)]
    with ViewRenderer(image_size) as renderer, progress.open("a") as log:
        for obj in tqdm(todo, desc="rendering views", unit="object"):
            model = build_object(obj.category, obj.seed)
            camera = ViewCamera.draw(object_rng(seed, obj.object_id, "camera"))
            views = renderer.render(model, camera)
            for i, (crop, parts) in enumerate(zip(views.crops, views.part_crops, strict=True)):
                cv2.imwrite(str(out_dir / "views" / f"{view_key(obj.object_id, i)}.png"), crop[..., ::-1])
                cv2.imwrite(str(out_dir / "parts" / f"{view_key(obj.object_id, i)}.png"), parts)
            entry = {"object_id": obj.object_id, "camera": asdict(camera),
                     "measures": [m.to_json() for m in views.measures]}
            log.write(json.dumps(entry) + "\n")
            log.flush()
            done[obj.object_id] = entry
    return done


def object_facts(model: ObjectModel, seen: Look) -> dict:
    """What expressions are checked against: the recipe's attributes with the colours as the views
    show them, plus what the views show of each part (visibility.Look)."""
    shares = seen.color_share
    return {**model.attributes, "category": model.category, "color": max(shares, key=shares.get),
            "colors": sorted(c for c, share in shares.items() if share >= TRACE_SHARE),
            "role_colors": {role: sorted({p.color for p in model.parts if p.role == role})
                            for role in model.attributes["parts"]},
            "visible": seen.shown, **seen.to_json()}


def write_expressions(planned: list[PlannedObject], facts: dict[str, dict], seed: int,
                      train_per_type: int = EXPRESSIONS_PER_TYPE, rejected: Counter | None = None,
                      ) -> dict[str, list[tuple[Record, Expression]]]:
    """Three visual and three blindfolded expressions per object (train_per_type each for train objects)
    against distractors of its fold; rejected counts the claims the views could not back, by rule."""
    by_fold: dict[str, list[tuple[Record, Expression]]] = {f: [] for f in FOLDS}
    category_members: dict[str, list[str]] = {}
    for o in planned:
        category_members.setdefault(o.category, []).append(o.object_id)
    other_categories = {c: [o.object_id for o in planned if o.fold == fold_of(c) and o.category != c]
                        for c in category_members}
    for obj in tqdm(planned, desc="writing expressions", unit="object"):
        rng = object_rng(seed, obj.object_id, "expressions")
        wanted = train_per_type if obj.fold == "train" else EXPRESSIONS_PER_TYPE
        same_category = [i for i in category_members[obj.category] if i != obj.object_id]
        for visual in (True, False):
            found: list[tuple[str, Expression]] = []
            for _ in range(DISTRACTOR_TRIES * wanted // EXPRESSIONS_PER_TYPE):
                cross = rng.random() < CROSS_CATEGORY_RATE or not same_category
                pool = other_categories[obj.category] if cross else same_category
                distractor = pool[int(rng.integers(len(pool)))]
                known = {e.text for _, e in found}
                for expression in describe(facts[obj.object_id], facts[distractor], visual, rng,
                                           wanted - len(found), rejected):
                    if expression.text not in known:
                        found.append((distractor, expression))
                if len(found) >= wanted:
                    break
            for distractor, expression in found:
                ans = int(rng.integers(2))
                pair = (obj.object_id, distractor) if ans == 0 else (distractor, obj.object_id)
                by_fold[obj.fold].append((Record(expression.text, pair, ans, visual), expression))
    return by_fold


def object_entry(obj: PlannedObject, model: ObjectModel, seen: Look, facts: dict, camera: dict) -> dict:
    """objects.json's entry: the attributes with the colours the views show, and what they show."""
    attributes = {**model.attributes, "color": facts["color"], "colors": facts["colors"]}
    return {"category": obj.category, "fold": obj.fold, "seed": obj.seed, "attributes": attributes,
            "camera": camera, **seen.to_json(), "visible": seen.shown, "part_roles": [p.role for p in model.parts]}


def save_claims(path: Path, pairs: list[tuple[Record, Expression]], facts: dict[str, dict]) -> None:
    """The claims of each record's expression, aligned with the fold file; telling marks the claims
    the views show false of the distractor."""
    rows = []
    for record, expression in pairs:
        referent, distractor = facts[record.objects[record.ans]], facts[record.objects[1 - record.ans]]
        rows.append([c.to_json(c.fails(distractor, referent)) for c in expression.claims])
    path.write_text(json.dumps(rows))


def generate(out_dir: str | Path, preset: Preset, seed: int = 0, image_size: int = DEFAULT_CROP_SIZE,
             gallery: bool = True, grow_from: str | Path | None = None) -> dict:
    """Build the dataset under out_dir (resuming a partial one, reusing grow_from's renders) and
    return its summary."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    start = time.time()
    settings = {"version": DATASET_VERSION, "preset": asdict(preset), "seed": seed, "image_size": image_size}
    manifest = out / "manifest.json"
    if manifest.exists() and json.loads(manifest.read_text()) != settings:
        raise ValueError(f"{out} holds a dataset made with {manifest.read_text()}, not {settings}")
    manifest.write_text(json.dumps(settings))
    planned = plan_objects(preset, seed)
    if grow_from is not None:
        adopt_renders(out, Path(grow_from), planned, settings)
    rendered = render_all(out, planned, image_size, seed)
    models = {o.object_id: build_object(o.category, o.seed) for o in planned}
    looks = {i: look(m, [ViewMeasure.from_json(v) for v in rendered[i]["measures"]]) for i, m in models.items()}
    facts = {i: object_facts(m, looks[i]) for i, m in models.items()}
    rejected: Counter[str] = Counter()
    by_fold = write_expressions(planned, facts, seed, preset.train_expressions_per_type, rejected)
    for fold, pairs in by_fold.items():
        save_records(out / f"{fold}.json", [r for r, _ in pairs])
        save_claims(out / f"{fold}_claims.json", pairs, facts)
    objects = {o.object_id: object_entry(o, models[o.object_id], looks[o.object_id], facts[o.object_id],
                                         rendered[o.object_id]["camera"]) for o in planned}
    (out / "objects.json").write_text(json.dumps(objects, indent=1))
    summary = summarise(planned, by_fold, facts)
    summary["claims_rejected"] = dict(sorted(rejected.items()))
    if gallery:
        write_gallery(out, planned, by_fold)
    summary["seconds"] = round(time.time() - start, 1)
    summary["bytes_on_disk"] = sum(f.stat().st_size for f in out.rglob("*") if f.is_file())
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    return summary
