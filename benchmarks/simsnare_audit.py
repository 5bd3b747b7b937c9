"""SimSNARE audit: are the expressions' claims true of what the rendered views show?

    .venv/bin/python benchmarks/simsnare_audit.py --dataset DIR [--records 200] [--seed 0]

Draws random records of a SimSNARE dataset (all folds) and re-checks every claim of each record's
expression ({fold}_claims.json) against the pixels of both objects' 8 views, rendered again with
per-link segmentation by the dataset's own ViewRenderer (the crops are checked against the stored
PNGs). The judgement is the audit's own, from the rendered colours and masks; it uses neither the
generator's claim verdicts nor its visibility measurements:

- colours: the body colour is the palette colour nearest (CIE76, each palette colour under the
  renderer's range of light, SHADING) to most object pixels over the 8 views; a part's colour is
  the nearest palette colour to its median pixel; a colour is present where parts of that colour
  cover at least PRESENT_SHARE of the pixels;
- a part role is made out in a view where it covers MIN_PART_AREA of the crop and either sticks
  out (the notches and holes it adds to the silhouette's convex hull) or at least MIN_EDGE_SHARE of
  its border with the rest of the object is an edge one sees (rendered colours two pixels apart
  across it differ by MIN_CONTRAST); has = made out in MIN_VIEWS views, lacks = in none;
- count: the most parts of the role one view shows apart (parts that touch with no visible edge
  between them are one);
- proportions (bigger, and the shape words tall/short/flat/...): the silhouette's height/width
  ratio; part sizes (part_bigger, big head, ...) relative to the object: the part's share of the
  object's pixels, its thickness (2 area / outline) over the silhouette's width, or its height over
  the silhouette's height; a difference counts where it is at least MARGIN;
- nouns and shape words the silhouettes do not measure (round, tapered, ...) are "not checked".

Each claim is judged true, false or neither clearly (a colour on 40% of the pixels, a part seen in
one or two views, a difference under the margin) of each object: it holds of the referent only if
true, and tells the distractor apart only if false. An expression passes when every checked claim
holds of the referent and at least one is false of the distractor. The size rule: the crops are
scaled to fill the square, so the rendered size does not follow the real size (the silhouette's
longer side in the crop, its spread and correlation with the real size), while proportions do
(silhouette ratio against the real height/width). The table goes to stdout, with failing examples
(the claim and what was measured of both objects); the last line is one JSON object.
"""

from __future__ import annotations

import argparse
import json
import random
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property, partial
from pathlib import Path

import cv2
import numpy as np
from scipy.stats import binomtest
from tqdm import tqdm

from snare_ros.crops import BACKGROUND_RGB, square_crop
from snare_ros.dataset.simsnare.render import ViewCamera, ViewRenderer
from snare_ros.dataset.snare_format import load_records, view_key
from snare_ros.sim.objects import PALETTE, ObjectModel
from snare_ros.sim.objects.catalogue import load_object

FOLDS = ("train", "val", "test")
# A part is seen where it covers this share of the crop: 5x5 pixels of a 224-pixel crop.
MIN_PART_AREA = 0.0005
# Share of a part's outline that must be an edge one sees.
MIN_EDGE_SHARE = 0.5
# Label of background pixels inside the object's convex hull (its holes and notches).
NOTCH = -2
# A part sticks out where the notches and holes it adds to the silhouette's convex hull cover this
# share of its own pixels.
STICKS_OUT_GAP = 0.2
# Two touching parts are seen as two where the notches between them cover this share of the
# smaller (two touching discs: 0.27).
APART_NOTCH = 0.1
MIN_CONTRAST = 20.0
MIN_VIEWS = 3
PRESENT_SHARE = 0.02
# A colour with at least this share of the pixels is too much of the object to say it is not that colour.
MIXED_SHARE = 0.3
MARGIN = 1.1
GROUPS = {"color": "colour", "mono": "colour", "also_color": "colour", "has": "part", "part_color": "part colour",
          "count": "count", "shape": "shape", "bigger": "size", "part_bigger": "size", "not_color": "negation",
          "lacks": "negation"}
# Shape words the silhouettes measure: word -> (measure, sign); sign -1 means less of it.
PROPORTION_WORDS = {"tall": 1, "narrow": 1, "deep": 1, "short": -1, "squat": -1, "low": -1, "flat": -1,
                    "shallow": -1, "wide": -1}
PART_WORDS = {"thick legs": ("leg", "thickness", 1), "thin legs": ("leg", "thickness", -1),
              "thick handle": ("handle", "thickness", 1), "wide blade": ("blade", "thickness", 1),
              "narrow blade": ("blade", "thickness", -1), "big head": ("head", "share", 1),
              "small head": ("head", "share", -1), "tall back": ("back", "height", 1),
              "low back": ("back", "height", -1), "tall stand": ("stand", "height", 1),
              "short stand": ("stand", "height", -1)}
FAILURES_PER_KIND = 3


@dataclass
class View:
    """One rendered crop: RGB, the part index per pixel (-1 off the object) and where a single part
    covers the whole pixel (no blend with the background or another part)."""

    rgb: np.ndarray
    labels: np.ndarray
    pure: np.ndarray

    @cached_property
    def lab(self) -> np.ndarray:
        return lab(self.rgb)


def render_views(renderer: ViewRenderer, model: ObjectModel, camera: ViewCamera) -> list[View]:
    """The dataset's own render of the object's views, with each view's part labels carried through the
    very crop that made the view."""
    rendered = renderer.render(model, camera)
    views = []
    for crop, labels in zip(rendered.crops, rendered.labels, strict=True):
        crop_of = partial(square_crop, mask=labels >= 0, size=renderer.image_size)
        coverage = part_coverage(labels, len(model.parts), crop_of)
        views.append(View(crop, np.where(coverage.sum(axis=0) >= 0.5, coverage.argmax(axis=0), -1),
                          coverage.max(axis=0) >= 0.95))
    return views


def part_coverage(labels: np.ndarray, n_parts: int, crop: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """(parts, size, size): how much of each crop pixel each part covers. Each part's mask goes
    through the crop (so it follows the crop's geometry exactly) in channel 0, with channel 1 zero,
    which tells the crop's grey background apart from the part."""
    planes = []
    for k in range(n_parts):
        image = np.zeros((*labels.shape, 3), np.uint8)
        image[..., 0] = (labels == k) * 255
        cropped = crop(image).astype(np.float32)
        background = cropped[..., 1] / BACKGROUND_RGB[1]
        planes.append((cropped[..., 0] - BACKGROUND_RGB[0] * background) / 255)
    return np.stack(planes)


def lab(rgb: np.ndarray) -> np.ndarray:
    """CIE Lab (L 0-100) of uint8 RGB pixels (..., 3)."""
    flat = cv2.cvtColor(rgb.reshape(1, -1, 3).astype(np.float32) / 255, cv2.COLOR_RGB2LAB)[0]
    return flat.reshape(rgb.shape)


PALETTE_NAMES = list(PALETTE)
# The renderer's diffuse light scales a surface's RGB (by 0.6 to 1.0 on these objects: a white face
# turned from the light renders 160, not 235), so each palette colour is matched under that range of
# light, as a person sees a white box's shaded side as white, not grey.
SHADING = np.linspace(0.6, 1.0, 9)
SHADED_LAB = lab(np.clip(np.array(list(PALETTE.values()), np.float32)[:, None] * SHADING[None, :, None], 0, 255)
                 .astype(np.uint8)).reshape(-1, 3)


def nearest_color(pixels_lab: np.ndarray) -> np.ndarray:
    """Index into PALETTE_NAMES of the palette colour nearest (CIE76, under some shading) to each Lab pixel (n, 3)."""
    distances = (SHADED_LAB ** 2).sum(axis=1)[None] - 2 * pixels_lab @ SHADED_LAB.T
    return distances.argmin(axis=1) // len(SHADING)


@dataclass
class Seen:
    """What the 8 views show of one object, measured from the pixels: pixel_share, each colour's
    share of the pixels (nearest colour per pixel); color_share, by the parts' median colours."""

    pixel_share: dict[str, float]
    color_share: dict[str, float]
    made_out: dict[str, list[int]]
    role_color: dict[str, str]
    seen_apart: dict[str, int]
    part_measures: dict[str, dict[str, float]]
    proportion: float
    elongation: float
    crop_height: float
    crop_long_side: float
    crop_area: float

    @property
    def body_color(self) -> str:
        return max(self.pixel_share, key=self.pixel_share.get)


def measure(model: ObjectModel, views: list[View]) -> Seen:
    roles = sorted({part.role for part in model.parts})
    part_lab = part_colors(views, len(model.parts))
    pixel_colors = np.concatenate([nearest_color(v.lab[v.pure]) for v in views])
    counts = np.bincount(pixel_colors, minlength=len(PALETTE)) / max(len(pixel_colors), 1)
    pixel_share = {PALETTE_NAMES[i]: round(float(c), 4) for i, c in enumerate(counts) if c > 0}
    part_names = [PALETTE_NAMES[int(i)] for i in nearest_color(part_lab)]
    pixels = np.array([[int((v.labels == k).sum()) for k in range(len(model.parts))] for v in views])
    color_share: dict[str, float] = {}
    for k, name in enumerate(part_names):
        color_share[name] = color_share.get(name, 0.0) + pixels[:, k].sum() / max(pixels.sum(), 1)
    min_pixels = MIN_PART_AREA * views[0].labels.size
    made_out, role_color, seen_apart, part_measures = {}, {}, {}, {}
    for role in roles:
        columns = [k for k, part in enumerate(model.parts) if part.role == role]
        shown = [i for i, v in enumerate(views) if made_out_in(v, columns, min_pixels)]
        made_out[role] = shown
        role_pixels = np.concatenate([v.lab[np.isin(v.labels, columns)] for v in views])
        role_color[role] = PALETTE_NAMES[int(nearest_color(np.median(role_pixels, axis=0)[None])[0])] \
            if len(role_pixels) else ""
        seen_apart[role] = max((apart(views[i], columns, min_pixels) for i in shown), default=0)
        part_measures[role] = sizes_of(views, columns, shown)
    boxes = np.array([silhouette_box(v) for v in views], float)
    return Seen(pixel_share, {c: round(float(s), 4) for c, s in color_share.items()}, made_out, role_color, seen_apart,
                part_measures, float(np.mean(boxes[:, 0] / boxes[:, 1])),
                float(np.max(boxes.max(axis=1) / boxes.min(axis=1))), float(boxes[:, 0].mean()),
                float(boxes.max(axis=1).mean()), float(np.mean([(v.labels >= 0).sum() for v in views])))


def part_colors(views: list[View], n_parts: int) -> np.ndarray:
    """(parts, 3): each part's median Lab colour over the 8 views (over its pure pixels where it has any)."""
    out = np.zeros((n_parts, 3), np.float32)
    for k in range(n_parts):
        pure = np.concatenate([v.lab[(v.labels == k) & v.pure] for v in views])
        anywhere = np.concatenate([v.lab[v.labels == k] for v in views])
        chosen = pure if len(pure) else anywhere
        out[k] = np.median(chosen, axis=0) if len(chosen) else 0.0
    return out


def border(labels: np.ndarray, inside: np.ndarray, colors: np.ndarray | None = None,
           step: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Pixel pairs step apart (down and across) with one pixel in the region and one outside: the
    outside pixel's label, and the colour difference (CIE76) of the two where colors (Lab) is given."""
    labels_out, contrast = [], []
    for axis in (0, 1):
        near = [slice(None), slice(None)]
        far = [slice(None), slice(None)]
        near[axis], far[axis] = slice(None, -step), slice(step, None)
        near, far = tuple(near), tuple(far)
        for a, b in ((near, far), (far, near)):
            cross = inside[a] & ~inside[b]
            labels_out.append(labels[b][cross])
            if colors is not None:
                contrast.append(np.linalg.norm(colors[a][cross] - colors[b][cross], axis=1))
    return np.concatenate(labels_out), np.concatenate(contrast) if contrast else np.zeros(0)


def hull_of(mask: np.ndarray) -> np.ndarray:
    """The mask's convex hull, filled."""
    hull = np.zeros(mask.shape, np.uint8)
    points = cv2.findNonZero(mask.astype(np.uint8))
    if points is not None:
        cv2.fillConvexPoly(hull, cv2.convexHull(points), 1)
    return hull.astype(bool)


def hull_gap(mask: np.ndarray) -> int:
    """Pixels of the mask's convex hull that the mask leaves out (a handle's hole, the notch of a chair's back)."""
    return int(hull_of(mask).sum() - mask.sum())


def made_out_in(view: View, columns: list[int], min_pixels: float) -> bool:
    """Does the view show the role as a part: enough pixels, and either it sticks out (the silhouette
    has a notch or a hole that it makes: a handle, a chair's back seen from the side, legs) or most of
    its outline is an edge one sees: against the background seen through the object's holes and
    notches (slats), or against the rest of the object in another colour or shade? A lid flush
    with a pot of its colour is neither: its rim against the background outside is the top of a pot."""
    inside = np.isin(view.labels, columns)
    if inside.sum() < min_pixels:
        return False
    whole = view.labels >= 0
    if hull_gap(whole) - hull_gap(whole & ~inside) >= STICKS_OUT_GAP * inside.sum():
        return True
    labels = np.where(~whole & hull_of(whole), NOTCH, view.labels)
    return edge_share(labels, view.lab, inside) >= MIN_EDGE_SHARE


def edge_share(labels: np.ndarray, colors: np.ndarray, inside: np.ndarray,
               counted: Callable[[np.ndarray], np.ndarray] | None = None) -> float:
    """Share of the region's border pairs (all, or those counted selects by the outside pixel's label) that
    are an edge one sees: background labelled NOTCH, or object pixels whose rendered colours differ
    by MIN_CONTRAST next to each other (another colour, even a thin stripe) or two pixels apart (a
    fold in the surface that shading shows, past the pixel the crop blends)."""
    shares = []
    for step in (1, 2):
        outside, contrast = border(labels, inside, colors, step)
        chosen = counted(outside) if counted else np.ones(len(outside), bool)
        edge = (outside == NOTCH) | ((outside >= 0) & (contrast >= MIN_CONTRAST))
        shares.append(float(edge[chosen].mean()) if chosen.any() else 1.0)
    return max(shares)


def apart(view: View, columns: list[int], min_pixels: float) -> int:
    """How many of the role's parts the view shows apart: parts with enough pixels, two that touch
    merged into one where there is neither an edge one sees between them nor a notch in their outline
    (as two drawers flush in one panel; three speaker cones in a row keep their round outlines)."""
    shown = [k for k in columns if (view.labels == k).sum() >= min_pixels]
    group = {k: k for k in shown}

    def root(k: int) -> int:
        while group[k] != k:
            k = group[k]
        return k

    for k in shown:
        mine = view.labels == k
        touching = set(border(view.labels, mine)[0].tolist())
        for j in shown:
            if j == k or j not in touching:
                continue
            theirs = view.labels == j
            notch = hull_gap(mine | theirs) - hull_gap(mine) - hull_gap(theirs)
            if notch < APART_NOTCH * min(mine.sum(), theirs.sum()) and \
                    edge_share(view.labels, view.lab, mine, lambda outside, j=j: outside == j) < MIN_EDGE_SHARE:
                group[root(j)] = root(k)
    return len({root(k) for k in shown})


def silhouette_box(view: View) -> tuple[int, int]:
    rows, cols = np.nonzero(view.labels >= 0)
    return (int(np.ptp(rows)) + 1, int(np.ptp(cols)) + 1) if len(rows) else (1, 1)


def sizes_of(views: list[View], columns: list[int], shown: list[int]) -> dict[str, float]:
    """The role's size relative to its object, mean over the views that make it out: share of the
    object's pixels, thickness (2 area / outline) over the silhouette's width, height over the
    silhouette's height."""
    if not shown:
        return {}
    share, thickness, height = [], [], []
    for i in shown:
        labels = views[i].labels
        inside = np.isin(labels, columns)
        box = silhouette_box(views[i])
        share.append(inside.sum() / max((labels >= 0).sum(), 1))
        outline = len(border(labels, inside)[0])
        thickness.append(2 * inside.sum() / max(outline, 1) / box[1])
        rows = np.nonzero(inside.any(axis=1))[0]
        height.append((rows.max() - rows.min() + 1) / box[0])
    return {"share": float(np.mean(share)), "thickness": float(np.mean(thickness)), "height": float(np.mean(height))}


def more(mine: float | None, theirs: float | None, sign: int) -> bool | None:
    """Is mine more than theirs (less, for sign -1)? True by the visible margin, False where it is
    not more at all, None in between or where either is missing."""
    if not mine or not theirs:
        return None
    if sign < 0:
        mine, theirs = theirs, mine
    return True if mine > theirs * MARGIN else False if mine <= theirs else None


def either(true: bool, false: bool) -> bool | None:
    return True if true else False if false else None


def negated(verdict: bool | None) -> bool | None:
    return None if verdict is None else not verdict


def checked(claim: dict, obj: Seen, other: Seen) -> bool:
    """Can the views decide the claim? Not nouns, nor shape words the silhouettes do not measure."""
    if claim["kind"] == "noun":
        return False
    if claim["kind"] == "shape":
        word = claim["value"]
        if word in PART_WORDS:
            role, quantity, _ = PART_WORDS[word]
            return all(quantity in s.part_measures.get(role, {}) for s in (obj, other))
        return word in PROPORTION_WORDS or word == "long"
    return True


def judge(claim: dict, obj: Seen, other: Seen) -> bool | None:
    """Do obj's views show the claim true (told apart from other), false, or neither clearly (None)?
    A claim passes for the referent only if True, and tells the distractor apart only if False."""
    kind, value, role = claim["kind"], claim["value"], claim["role"]
    present = {c for c, s in obj.color_share.items() if s >= PRESENT_SHARE}
    shown = len(obj.made_out.get(role, ()))
    if kind == "color":
        return either(obj.body_color == value, obj.pixel_share.get(value, 0.0) < MIXED_SHARE)
    if kind == "not_color":
        return negated(judge({**claim, "kind": "color"}, obj, other))
    if kind == "mono":
        others = [s for c, s in obj.color_share.items() if c != value]
        return either(present == {value}, obj.body_color != value or max(others, default=0.0) >= 2 * PRESENT_SHARE)
    if kind == "also_color":
        return either(value in present and obj.body_color != value,
                      obj.body_color == value or obj.color_share.get(value, 0.0) < PRESENT_SHARE / 2)
    if kind == "has":
        return either(shown >= MIN_VIEWS, shown == 0)
    if kind == "lacks":
        return negated(judge({**claim, "kind": "has"}, obj, other))
    if kind == "part_color":
        has = judge({**claim, "kind": "has"}, obj, other)
        return has and obj.role_color[role] == value if has is not None else None
    if kind == "count":
        return obj.seen_apart.get(role, 0) == claim["number"]
    if kind == "bigger":
        return more(obj.proportion, other.proportion, claim["direction"] * (1 if value == "height" else -1))
    if kind == "part_bigger":
        mine, theirs = (s.part_measures.get(role, {}).get("share") for s in (obj, other))
        return more(mine, theirs, claim["direction"])
    if kind == "shape":
        return judge_shape(value, obj, other)
    raise ValueError(f"unknown claim kind {kind!r}")


def judge_shape(word: str, obj: Seen, other: Seen) -> bool | None:
    """Proportion words against the other object's silhouette; part words against its same part."""
    if word in PROPORTION_WORDS:
        return more(obj.proportion, other.proportion, PROPORTION_WORDS[word])
    if word == "long":
        return more(obj.elongation, other.elongation, 1)
    role, quantity, sign = PART_WORDS[word]
    mine, theirs = (s.part_measures.get(role, {}).get(quantity) for s in (obj, other))
    return more(mine, theirs, sign)


def what_was_measured(claim: dict, obj: Seen) -> str:
    """A short account of the measurement behind a verdict, for the failing examples."""
    role = claim["role"]
    if claim["kind"] in ("color", "not_color", "mono", "also_color"):
        return f"body {obj.body_color} (pixels {obj.pixel_share}), by parts {obj.color_share}"
    if claim["kind"] in ("has", "lacks", "part_color", "count"):
        return (f"{role}: made out in views {obj.made_out.get(role)}, colour {obj.role_color.get(role)}, "
                f"at most {obj.seen_apart.get(role)} apart in one view")
    sizes = {r: {k: round(v, 3) for k, v in m.items()} for r, m in obj.part_measures.items() if m}
    return f"height/width {obj.proportion:.2f}, elongation {obj.elongation:.2f}, parts {sizes}"


def interval(successes: int, n: int) -> dict:
    if n == 0:
        return {"share": None, "ci95": None, "n": 0}
    ci = binomtest(successes, n).proportion_ci(method="wilson")
    return {"share": round(successes / n, 4), "ci95": [round(ci.low, 4), round(ci.high, 4)], "n": n}


def load_dataset(dataset: Path) -> list[tuple[dict, list[dict]]]:
    """(record, claims) of every fold that has a claims file."""
    out = []
    for fold in FOLDS:
        claims_path = dataset / f"{fold}_claims.json"
        if not (dataset / f"{fold}.json").exists():
            continue
        if not claims_path.exists():
            raise SystemExit(f"{claims_path} is missing: the audit needs a v2 dataset (claims per record)")
        records, claims = load_records(dataset / f"{fold}.json"), json.loads(claims_path.read_text())
        if len(records) != len(claims):
            raise SystemExit(f"{claims_path}: {len(claims)} entries for {len(records)} records")
        out += [({"text": r.annotation, "objects": list(r.objects), "ans": r.ans, "visual": r.visual, "fold": fold},
                 c) for r, c in zip(records, claims, strict=True)]
    return out


def render_objects(dataset: Path, ids: set[str], objects: dict) -> tuple[dict[str, Seen], float]:
    """Seen per object, and the largest mean absolute difference of a re-rendered crop from its PNG."""
    image_size = json.loads((dataset / "manifest.json").read_text())["image_size"]
    seen, worst = {}, 0.0
    with ViewRenderer(image_size) as renderer:
        for object_id in tqdm(sorted(ids), desc="rendering", unit="object"):
            model = load_object(dataset, object_id)
            views = render_views(renderer, model, ViewCamera(**objects[object_id]["camera"]))
            for i, view in enumerate(views):
                stored = cv2.imread(str(dataset / "views" / f"{view_key(object_id, i)}.png"))[..., ::-1]
                worst = max(worst, float(np.abs(stored.astype(int) - view.rgb.astype(int)).mean()))
            seen[object_id] = measure(model, views)
    return seen, worst


@dataclass(frozen=True)
class Verdict:
    """One claim: can the views decide it, and is it true of the referent / of the distractor."""

    claim: dict
    checked: bool
    referent: bool | None
    distractor: bool | None

    @property
    def failed(self) -> bool:
        return self.checked and (self.referent is not True or (self.claim["telling"] and self.distractor is not False))


def verdict(claim: dict, referent: Seen, distractor: Seen) -> Verdict:
    if not checked(claim, referent, distractor):
        return Verdict(claim, False, None, None)
    return Verdict(claim, True, judge(claim, referent, distractor), judge(claim, distractor, referent))


def expression_passes(verdicts: list[Verdict]) -> bool | None:
    """Every checked claim true of the referent and one false of the distractor; None where no checked
    claim tells them apart and an unchecked one was meant to."""
    tells = any(v.checked and v.distractor is False for v in verdicts)
    if not tells and any(not v.checked and v.claim["telling"] for v in verdicts):
        return None
    return tells and all(v.referent is True for v in verdicts if v.checked)


def audit_records(chosen: list[tuple[dict, list[dict]]], seen: dict[str, Seen]) -> dict:
    """Claim and expression verdicts, overall and by claim group, with failing examples."""
    tallies: dict[str, list[int]] = {}  # key -> [true of referent, n, telling false of distractor, n, pass, n]
    not_checked: dict[str, int] = {}
    failures: dict[str, list[dict]] = {}

    def tally(key: str, index: int, ok: bool) -> None:
        row = tallies.setdefault(key, [0] * 6)
        row[2 * index] += ok
        row[2 * index + 1] += 1

    for record, claims in chosen:
        referent, distractor = (seen[record["objects"][k]] for k in (record["ans"], 1 - record["ans"]))
        verdicts = [verdict(c, referent, distractor) for c in claims]
        for v in verdicts:
            kind = v.claim["kind"]
            if not v.checked:
                name = kind + (f" {v.claim['value']}" if kind == "shape" else "")
                not_checked[name] = not_checked.get(name, 0) + 1
                continue
            for key in ("all", GROUPS[kind]):
                tally(key, 0, v.referent is True)
                if v.claim["telling"]:
                    tally(key, 1, v.distractor is False)
            if v.failed:
                failures.setdefault(kind, []).append(
                    {"text": record["text"], "objects": record["objects"], "ans": record["ans"], "claim": v.claim,
                     "of_referent": v.referent, "of_distractor": v.distractor,
                     "referent": what_was_measured(v.claim, referent),
                     "distractor": what_was_measured(v.claim, distractor)})
        passed = expression_passes(verdicts)
        if passed is not None:
            for key in {"all"} | {GROUPS[v.claim["kind"]] for v in verdicts if v.checked}:
                tally(key, 2, passed)
    names = ("claims_true_of_referent", "telling_false_of_distractor", "expressions_pass")
    table = {key: {name: interval(row[2 * i], row[2 * i + 1]) for i, name in enumerate(names)}
             for key, row in tallies.items()}
    return {"overall": table.pop("all", {}), "by_kind": dict(sorted(table.items())),
            "not_checked": dict(sorted(not_checked.items())),
            "failed_claims_by_kind": {kind: len(found) for kind, found in sorted(failures.items())},
            "failing_examples": [example for _, found in sorted(failures.items())
                                 for example in random.Random(0).sample(found, min(FAILURES_PER_KIND, len(found)))]}


def size_rule(seen: dict[str, Seen], objects: dict) -> dict:
    """Rendered size in the crop against the real size. The crop is scaled to the silhouette's longer
    side, so that side is the same for every object whatever its real size (and the crop height
    follows the proportion, not the size), while the silhouette's proportion follows the real one."""
    ids = sorted(seen)
    real_h = np.array([objects[i]["attributes"]["height"] for i in ids])
    real_w = np.array([objects[i]["attributes"]["width"] for i in ids])
    long_side = np.array([seen[i].crop_long_side for i in ids])
    crop_h = np.array([seen[i].crop_height for i in ids])
    crop_area = np.array([seen[i].crop_area for i in ids])
    ratio = np.array([seen[i].proportion for i in ids])

    def r(a: np.ndarray, b: np.ndarray) -> float | None:
        return round(float(np.corrcoef(a, b)[0, 1]), 3) if a.std() > 0 and b.std() > 0 else None

    def span(a: np.ndarray, digits: int) -> list[float]:
        return [round(float(a.min()), digits), round(float(a.max()), digits)]

    return {"objects": len(ids), "real_height_m": span(real_h, 3), "real_width_m": span(real_w, 3),
            "crop_long_side_px": span(long_side, 1), "crop_height_px": span(crop_h, 1),
            "crop_long_side_cv": round(float(long_side.std() / long_side.mean()), 4),
            "real_long_side_cv": round(float(np.maximum(real_h, real_w).std() / np.maximum(real_h, real_w).mean()), 4),
            "corr_crop_long_side_vs_real_long_side": r(long_side, np.maximum(real_h, real_w)),
            "corr_crop_area_vs_real_height_x_width": r(crop_area, real_h * real_w),
            "corr_crop_height_vs_real_height": r(crop_h, real_h),
            "corr_silhouette_ratio_vs_real_height_over_width": r(ratio, real_h / real_w)}


def print_table(result: dict) -> None:
    rows = [("all", result["overall"])] + list(result["by_kind"].items())
    print(f"{'kind':<12} {'true of referent':>26} {'telling false of distr.':>26} {'expressions pass':>26}")
    for name, row in rows:
        cells = []
        for key in ("claims_true_of_referent", "telling_false_of_distractor", "expressions_pass"):
            c = row.get(key, {"n": 0})
            cells.append(f"{100 * c['share']:5.1f}% [{100 * c['ci95'][0]:.1f},{100 * c['ci95'][1]:.1f}] n={c['n']}"
                         if c["n"] else "-")
        print(f"{name:<12} " + " ".join(f"{cell:>26}" for cell in cells))
    print("not checked:", result["not_checked"])
    print("failed claims by kind:", result["failed_claims_by_kind"])
    print("size rule:", result["size_rule"])
    for f in result["failing_examples"]:
        print(f"- {f['text']!r} {f['claim']['kind']} {f['claim']['value'] or f['claim']['role']} "
              f"(referent {f['of_referent']}, distractor {f['of_distractor']}): {f['referent']} | "
              f"distractor: {f['distractor']}")


def audit(dataset: Path, records: int, seed: int) -> dict:
    everything = load_dataset(dataset)
    chosen = random.Random(seed).sample(everything, min(records, len(everything)))
    objects = json.loads((dataset / "objects.json").read_text())
    seen, worst = render_objects(dataset, {i for r, _ in chosen for i in r["objects"]}, objects)
    manifest = json.loads((dataset / "manifest.json").read_text())
    return {"dataset": str(dataset), "version": manifest.get("version", 1), "records": len(chosen), "seed": seed,
            **audit_records(chosen, seen), "size_rule": size_rule(seen, objects),
            "rerender_max_mean_abs_diff": round(worst, 3)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--dataset", type=Path, required=True)
    parser.add_argument("--records", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    result = audit(args.dataset, args.records, args.seed)
    print_table(result)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
