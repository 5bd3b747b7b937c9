"""What the 8 views show of an object: which parts can be made out, counted and coloured, its colours
and its proportions, measured on the rendered segmentation so that expressions claim only what a
person looking at the views could check.

A part can be made out in a view when it covers enough pixels there and most of its outline is an
edge one can see: against the background (for parts that stand out of the object, not those lying on
its surface), or against a part of another colour. A lid the colour of its jar, or a drawer the colour
of its cabinet, has no such outline and does not count as shown; parts of one role that run together
without an edge cannot be counted apart.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np

from snare_ros.sim.objects import PALETTE, ObjectModel

MIN_PART_PIXELS = 12
# A part smaller than this share of the object's pixels in a view is a speck, whatever the resolution.
MIN_OBJECT_SHARE = 0.005
MIN_SHARE_OF_BEST_VIEW = 0.3
MIN_EDGE_SHARE = 0.6
# Parts that lie on their object's surface: a person tells them from it only by colour, never by the
# outline they add (a black lid on a black jar looks like the jar's top).
FLUSH_ROLES = frozenset({"lid", "label", "stripe", "door", "drawer", "screen", "grille", "slot", "back_panel",
                         "saucer", "cushion", "shelf", "cone", "button", "dial", "latch"})
# Parts of one role whose borders with each other are longer than this (pixels) in a view run together there.
MAX_TOUCHING_BORDER = 2
# CIE76 distance between two palette colours above which their border is an edge a person sees.
MIN_COLOR_CONTRAST = 20.0
# A part or colour claim needs this many views that show it.
MIN_VIEWS_SHOWN = 3


@dataclass(frozen=True)
class ViewMeasure:
    """One view: pixels per part, pixel borders between parts (the last column is the background),
    and the silhouette's height and width in pixels."""

    part_pixels: np.ndarray
    contact: np.ndarray
    box: tuple[int, int]

    def to_json(self) -> dict:
        borders = [[int(k), int(j), int(self.contact[k, j])] for k, j in zip(*np.nonzero(self.contact), strict=True)]
        return {"pixels": self.part_pixels.tolist(), "borders": borders, "box": list(self.box)}

    @staticmethod
    def from_json(entry: dict) -> ViewMeasure:
        pixels = np.asarray(entry["pixels"], np.int64)
        contact = np.zeros((len(pixels), len(pixels) + 1), np.int64)
        for k, j, n in entry["borders"]:
            contact[k, j] = n
        return ViewMeasure(pixels, contact, tuple(entry["box"]))


def measure_view(labels: np.ndarray, n_parts: int) -> ViewMeasure:
    """labels: part index per pixel, -1 where the object is not."""
    pixels = np.bincount(labels[labels >= 0], minlength=n_parts)[:n_parts]
    contact = np.zeros((n_parts, n_parts + 1), np.int64)
    for a, b in ((labels[:-1], labels[1:]), (labels[:, :-1], labels[:, 1:])):
        a, b = a.ravel(), b.ravel()
        border = a != b
        a, b = a[border], b[border]
        np.add.at(contact, (a[a >= 0], np.where(b[a >= 0] >= 0, b[a >= 0], n_parts)), 1)
        np.add.at(contact, (b[b >= 0], np.where(a[b >= 0] >= 0, a[b >= 0], n_parts)), 1)
    rows, cols = np.nonzero(labels >= 0)
    box = (int(rows.max() - rows.min() + 1), int(cols.max() - cols.min() + 1)) if len(rows) else (0, 0)
    return ViewMeasure(pixels, contact, box)


@functools.cache
def color_distance(first: str, second: str) -> float:
    lab = cv2.cvtColor(np.array([[PALETTE[first], PALETTE[second]]], np.float32) / 255, cv2.COLOR_RGB2LAB)[0]
    return float(np.linalg.norm(lab[0] - lab[1]))


@dataclass(frozen=True)
class Look:
    """What the views show, per part role: the views that show it, the views that show every one of
    its parts apart (so they can be counted), the most of its parts seen apart in one view, and its
    largest share of the object's pixels in one view; and of the whole: each colour's share of the
    object's pixels and the silhouette's mean height/width ratio."""

    shown: dict[str, list[int]]
    countable: dict[str, list[int]]
    seen_count: dict[str, int]
    part_share: dict[str, float]
    color_share: dict[str, float]
    proportion: float

    def to_json(self) -> dict:
        return {"shown": self.shown, "countable": self.countable, "seen_count": self.seen_count,
                "part_share": self.part_share, "color_share": self.color_share, "proportion": self.proportion}

    @staticmethod
    def from_json(entry: dict) -> Look:
        """From an objects.json entry (which holds to_json's keys among others)."""
        return Look(**{k: entry[k] for k in Look.__dataclass_fields__})


def contrasting(model: ObjectModel) -> np.ndarray:
    """(parts, parts + 1): is the border of part k with part j (the last column: the background) an edge
    one sees? Flush parts have no edge against the background."""
    colors = [part.color for part in model.parts]
    return np.array([[color_distance(a.color, b) >= MIN_COLOR_CONTRAST for b in colors] + [a.role not in FLUSH_ROLES]
                     for a in model.parts])


def parts_made_out(model: ObjectModel, measures: list[ViewMeasure], edge: np.ndarray) -> np.ndarray:
    """(views, parts): can the part be made out in the view? edge: contrasting(model)."""
    pixels = np.stack([m.part_pixels for m in measures])
    outline = np.stack([m.contact.sum(axis=1) for m in measures])
    edges = np.stack([(m.contact * edge).sum(axis=1) for m in measures])
    big_enough = (pixels >= MIN_PART_PIXELS) & (pixels >= MIN_OBJECT_SHARE * pixels.sum(axis=1, keepdims=True)) \
        & (pixels >= MIN_SHARE_OF_BEST_VIEW * pixels.max(axis=0, keepdims=True))
    return big_enough & (edges >= MIN_EDGE_SHARE * np.maximum(outline, 1))


def run_together(measures: list[ViewMeasure], columns: list[int], edge: np.ndarray) -> np.ndarray:
    """(views,): do two of these parts (one role) share a border without an edge in the view?
    edge: contrasting(model)."""
    joined = np.zeros(len(measures), bool)
    for i, a in enumerate(columns):
        for b in columns[i + 1:]:
            if not edge[a, b]:
                joined |= np.array([m.contact[a, b] > MAX_TOUCHING_BORDER for m in measures])
    return joined


def look(model: ObjectModel, measures: list[ViewMeasure]) -> Look:
    edge = contrasting(model)
    seen = parts_made_out(model, measures, edge)
    pixels = np.stack([m.part_pixels for m in measures]).astype(float)
    totals = np.maximum(pixels.sum(axis=1), 1)
    shown, countable, seen_count, part_share = {}, {}, {}, {}
    for role in model.attributes["parts"]:
        columns = [k for k, part in enumerate(model.parts) if part.role == role]
        shown[role] = [int(v) for v in np.nonzero(seen[:, columns].any(axis=1))[0]]
        apart = seen[:, columns] & ~run_together(measures, columns, edge)[:, None]
        countable[role] = [int(v) for v in np.nonzero(apart.all(axis=1))[0]]
        seen_count[role] = int(apart.sum(axis=1).max())
        share = pixels[:, columns].sum(axis=1) / totals
        part_share[role] = round(float(share[shown[role]].max()), 4) if shown[role] else 0.0
    by_color: dict[str, float] = {}
    for k, part in enumerate(model.parts):
        by_color[part.color] = by_color.get(part.color, 0.0) + float(pixels[:, k].sum())
    color_share = {c: round(n / max(float(pixels.sum()), 1.0), 4) for c, n in sorted(by_color.items()) if n > 0}
    proportion = float(np.mean([m.box[0] / max(m.box[1], 1) for m in measures]))
    return Look(shown, countable, seen_count, part_share, color_share, round(proportion, 4))
