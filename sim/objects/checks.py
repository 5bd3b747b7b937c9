"""What every object of a category must show to look like its category, checked as it is built.

A person choosing by eye mistook bowls for plates, frying pans for saucepans, kettles for lidded
buckets and boxes for chests: each category's defining parts and proportions are written down here
(LOOKS) and build_object refuses an object that lacks them, so that a recipe change that makes a
category look like another fails at once instead of in a person's check of the renders.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .model import ObjectModel


@dataclass(frozen=True)
class Look:
    """needs: roles every object has; needs_one_of: it has at least one of these; lacks: roles it
    never has; min_count: counted roles it has at least so many of; shape: words always true of it;
    ranges: MEASURES name -> (low, high) inclusive."""

    needs: tuple[str, ...] = ()
    needs_one_of: tuple[str, ...] = ()
    lacks: tuple[str, ...] = ()
    min_count: dict[str, int] = field(default_factory=dict)
    shape: tuple[str, ...] = ()
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)


def _parts(model: ObjectModel, role: str) -> list:
    return [p for p in model.parts if p.role == role]


def _extents(model: ObjectModel, role: str) -> np.ndarray:
    """(n, 3) extents of the parts of this role."""
    return np.array([p.mesh.extents for p in _parts(model, role)])


def body_aspect(model: ObjectModel) -> float:
    """The body's height over its largest horizontal extent (a bowl's depth over its diameter)."""
    ext = _extents(model, "body").max(axis=0)
    return float(ext[2] / max(ext[0], ext[1]))


def aspect(model: ObjectModel) -> float:
    """The whole object's height over its footprint's larger side."""
    return model.attributes["height"] / model.attributes["width"]


def handle_reach(model: ObjectModel) -> float | None:
    """The longest handle over the body's largest horizontal extent (a frying pan's handle)."""
    if not _parts(model, "handle"):
        return None
    body = _extents(model, "body").max(axis=0)
    return float(_extents(model, "handle").max() / max(body[0], body[1]))


def neck(model: ObjectModel) -> float:
    """The body's narrowest outer radius in its upper half over its largest radius (under 1 for a
    neck or a taper; a vase's mouth may flare out again above its neck)."""
    vertices = np.vstack([p.mesh.vertices for p in _parts(model, "body")])
    radii = np.hypot(vertices[:, 0], vertices[:, 1])
    levels, level = np.unique(np.round(vertices[:, 2], 6), return_inverse=True)
    outer = np.zeros(len(levels))
    np.maximum.at(outer, level.reshape(-1), radii)
    return float(outer[levels > levels.max() / 2].min() / radii.max())


def door_aspect(model: ObjectModel) -> float | None:
    """The squattest door's height over its width."""
    if not _parts(model, "door"):
        return None
    ext = _extents(model, "door")
    return float((ext[:, 2] / ext[:, 1]).min())


def drawer_aspect(model: ObjectModel) -> float | None:
    """The tallest drawer front's height over its width."""
    if not _parts(model, "drawer"):
        return None
    ext = _extents(model, "drawer")
    return float((ext[:, 2] / ext[:, 1]).max())


def flat_lid(model: ObjectModel) -> float | None:
    """Share of the lid's upward-facing area that is level: 1 for a box's flat cap, 0 for a curved top
    (None without a lid)."""
    if not _parts(model, "lid"):
        return None
    lid = _parts(model, "lid")[0].mesh
    up = lid.face_normals[:, 2] > 0.05
    level = lid.face_normals[:, 2] > 0.999
    return float(lid.area_faces[level].sum() / lid.area_faces[up].sum())


def long_top(model: ObjectModel) -> float:
    """Seat or top length over its depth."""
    role = "seat" if _parts(model, "seat") else "top"
    ext = _extents(model, role)[0]
    return float(max(ext[0], ext[1]) / min(ext[0], ext[1]))


# name -> measure; a measure is None where it does not apply (a box without a lid).
MEASURES: dict[str, Callable[[ObjectModel], float | None]] = {
    f.__name__: f for f in (body_aspect, aspect, handle_reach, neck, door_aspect, drawer_aspect, flat_lid,
                            long_top)}

VESSEL = ("body",)
LOOKS: dict[str, Look] = {
    "mug": Look(VESSEL + ("handle",), lacks=("spout", "lid"), ranges={"body_aspect": (0.65, 1.9)}),
    "cup": Look(VESSEL, lacks=("spout", "lid"), ranges={"body_aspect": (0.5, 1.6)}),
    "teapot": Look(VESSEL + ("handle", "spout", "lid"), ranges={"body_aspect": (0.6, 1.4)}),
    "kettle": Look(VESSEL + ("handle", "spout", "lid"), ranges={"body_aspect": (0.75, 1.2)}),
    "pitcher": Look(VESSEL + ("handle", "spout"), lacks=("lid",), ranges={"body_aspect": (1.0, 2.6)}),
    "watering_can": Look(VESSEL + ("handle", "spout"), lacks=("lid",)),
    "jar": Look(VESSEL + ("lid",), lacks=("spout", "handle")),
    "vase": Look(VESSEL, lacks=("lid", "spout"), ranges={"neck": (0.0, 0.7), "body_aspect": (1.1, 3.5)}),
    "bowl": Look(VESSEL, lacks=("lid", "handle", "spout"), ranges={"body_aspect": (0.3, 0.6)}),
    "bucket": Look(VESSEL + ("handle",), lacks=("lid", "spout"), shape=("arched handle",)),
    "pot": Look(VESSEL + ("handle",), lacks=("spout",), min_count={"handle": 2},
                ranges={"body_aspect": (0.4, 0.75), "neck": (0.99, 1.01)}),
    "can": Look(VESSEL + ("lid",), lacks=("handle", "spout"), ranges={"neck": (0.99, 1.01)}),
    "bottle": Look(VESSEL + ("lid",), lacks=("handle", "spout"), ranges={"neck": (0.0, 0.6)}),
    "trash_can": Look(VESSEL, lacks=("handle", "spout"), ranges={"body_aspect": (0.9, 2.3)}),
    "flowerpot": Look(VESSEL + ("rim",), lacks=("lid", "handle", "spout"), shape=("flared",)),
    "chair": Look(("seat", "leg", "back"), min_count={"leg": 3}),
    "armchair": Look(("seat", "leg", "back", "arm"), min_count={"leg": 3, "arm": 2}),
    "stool": Look(("seat", "leg"), lacks=("back", "shelf", "drawer"), min_count={"leg": 3}),
    "bench": Look(("seat", "leg"), needs_one_of=("back", "cushion"), min_count={"leg": 4},
                  ranges={"long_top": (1.75, 2.7)}),
    "table": Look(("top", "leg"), lacks=("back",), min_count={"leg": 3}),
    "desk": Look(("top", "leg"), lacks=("back",), min_count={"leg": 4}, ranges={"long_top": (1.75, 2.7)}),
    "side_table": Look(("top", "leg"), needs_one_of=("shelf", "drawer"), lacks=("back",), min_count={"leg": 3}),
    "cabinet": Look(("body", "door", "knob"), lacks=("drawer", "lid"), ranges={"door_aspect": (1.2, 10.0)}),
    "drawer_unit": Look(("body", "drawer", "knob"), lacks=("door", "lid"), min_count={"drawer": 2},
                        ranges={"drawer_aspect": (0.0, 0.6)}),
    "nightstand": Look(("body",), needs_one_of=("drawer", "side"), lacks=("door", "lid")),
    "bookshelf": Look(("body", "side", "frame"), lacks=("door", "drawer", "lid")),
    "box": Look(("body",), lacks=("latch", "door", "drawer"), ranges={"flat_lid": (0.9, 1.0)}),
    "chest": Look(("body", "lid", "latch"), shape=("curved top",), ranges={"flat_lid": (0.0, 0.05)}),
    "suitcase": Look(("body", "handle"), lacks=("lid",)),
    "speaker": Look(("body", "cone")),
    "monitor": Look(("body", "screen", "stand", "base")),
    "radio": Look(("body", "dial", "grille")),
    "computer_tower": Look(("body", "button"), ranges={"aspect": (1.1, 4.0)}),
    "microwave": Look(("body", "door", "button"), ranges={"aspect": (0.3, 1.0)}),
    "toaster": Look(("body", "slot", "lever")),
    "lamp": Look(("base", "pole", "shade")),
    "hammer": Look(("handle", "head")),
    "spatula": Look(("handle", "blade")),
    "pan": Look(("body", "handle"), ranges={"body_aspect": (0.08, 0.2), "handle_reach": (0.75, 1.25)}),
}


def look_faults(model: ObjectModel) -> list[str]:
    """What this object lacks of its category's look (empty when it looks like one), and parts of
    one role drawn in different colours (the attributes name one colour per role)."""
    look = LOOKS[model.category]
    roles = {p.role for p in model.parts}
    counts = model.attributes["parts"]
    faults = [f"no {r}" for r in look.needs if r not in roles]
    if look.needs_one_of and not roles & set(look.needs_one_of):
        faults.append(f"none of {'/'.join(look.needs_one_of)}")
    faults += [f"has a {r}" for r in look.lacks if r in roles]
    faults += [f"{counts.get(r, 0)} {r} (at least {n})" for r, n in look.min_count.items() if counts.get(r, 0) < n]
    faults += [f"not {w!r}" for w in look.shape if w not in model.attributes["shape"]]
    for name, (low, high) in look.ranges.items():
        value = MEASURES[name](model)
        if value is not None and not low <= value <= high:
            faults.append(f"{name} {value:.3f} outside [{low}, {high}]")
    for role, color in model.attributes["part_colors"].items():
        drawn = sorted({p.color for p in _parts(model, role)})
        if drawn != [color]:
            faults.append(f"{role} drawn {'/'.join(drawn)}, said {color}")
    return faults


def check_look(model: ObjectModel) -> None:
    """Raise if the object does not look like its category (see look_faults)."""
    faults = look_faults(model)
    if faults:
        raise ValueError(f"{model.object_id} does not look like a {model.category}: {'; '.join(faults)}")
