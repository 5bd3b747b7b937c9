"""Splitting what stands on the table into instances: cut at depth jumps and colour changes.

Two touching objects come apart where the depth jumps between them (one in front of the other)
or where their chromaticity differs; two touching objects of one colour at one depth stay one.
A colour region that does not reach down to the table (a lid, a band, a lamp shade) cannot
stand there alone: it joins the regions it touches without a depth jump, and the regions that
stand under it. A region mostly surrounded by one other without a depth jump (a label, a stripe)
is a patch on it and joins it too.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

# The four neighbour offsets (dy, dx) used to compare a pixel with its neighbours.
NEIGHBOURS = ((0, 1), (1, 0), (0, -1), (-1, 0))
# Added to r + g + b before normalising so that near-black pixels do not make noisy chromaticity.
DARK_DAMPING = 10.0


@dataclass(frozen=True)
class SplitConfig:
    depth_jump_m: float = 0.01  # a depth step larger than this plus depth_jump_ratio * depth cuts
    depth_jump_ratio: float = 0.02
    chroma_jump: float = 0.06  # a chromaticity (r, g, b over r + g + b) step larger than this cuts
    # A region is unsupported (part of another object) when its lowest point is higher above the table
    # than support_m and than support_ratio times its highest (a sphere's hidden underside is not that).
    support_m: float = 0.01
    support_ratio: float = 0.35
    min_contact_px: int = 5  # neighbour pairs without a depth jump that join such a region to another
    min_support_overlap: float = 0.5  # footprint overlap (share of the smaller) that joins such a region
    enclosed_share: float = 0.6  # a region with this share of its border smooth against one other is a patch on it
    min_pixels: int = 80


def chromaticity(rgb: np.ndarray) -> np.ndarray:
    """Brightness-invariant colour: shading changes r, g and b together, so box faces look alike."""
    rgb = rgb.astype(np.float32)
    return rgb / (rgb.sum(axis=-1, keepdims=True) + DARK_DAMPING)


def _span(length: int, step: int) -> slice:
    return slice(max(0, step), length + min(0, step))


def _shifted(array: np.ndarray, dy: int, dx: int, fill) -> np.ndarray:
    """array moved so that out[y, x] = array[y + dy, x + dx]; fill where that falls outside."""
    out = np.full_like(array, fill)
    h, w = array.shape[:2]
    out[_span(h, -dy), _span(w, -dx)] = array[_span(h, dy), _span(w, dx)]
    return out


def _jump(config: SplitConfig, depth: np.ndarray) -> np.ndarray:
    """The smallest depth step away from a pixel at depth that separates objects."""
    return config.depth_jump_m + config.depth_jump_ratio * depth


def _cut_pixels(candidate: np.ndarray, depth: np.ndarray, chroma: np.ndarray, config: SplitConfig) -> np.ndarray:
    """Pixels on the far side of a depth jump, or after a colour change, to a candidate neighbour."""
    cut = np.zeros_like(candidate)
    threshold = _jump(config, depth)
    for dy, dx in NEIGHBOURS[:2]:
        other_on = _shifted(candidate, dy, dx, False)
        other_depth = _shifted(depth, dy, dx, np.nan)
        other_chroma = _shifted(chroma, dy, dx, 0.0)
        both = candidate & other_on
        with np.errstate(invalid="ignore"):
            farther = both & (depth - other_depth > threshold)
            nearer = both & (other_depth - depth > threshold)
        colour = both & (np.abs(chroma - other_chroma).max(axis=-1) > config.chroma_jump)
        cut |= farther | colour
        cut |= _shifted(nearer, -dy, -dx, False)
    return cut


def _reattach(labels: np.ndarray, loose: np.ndarray, depth: np.ndarray, chroma: np.ndarray,
              config: SplitConfig) -> np.ndarray:
    """Give each loose (cut) pixel the label of its most alike labelled neighbour, growing inwards.

    Only neighbours without a depth jump qualify, so a sliver seen behind an edge stays apart.
    """
    labels = labels.copy()
    height, width = labels.shape
    for _ in range(8):
        ys, xs = np.nonzero(loose & (labels == 0))
        if len(ys) == 0:
            break
        best_cost = np.full(len(ys), np.inf, np.float32)
        best_label = np.zeros(len(ys), labels.dtype)
        for dy, dx in NEIGHBOURS:
            ny, nx = np.clip(ys + dy, 0, height - 1), np.clip(xs + dx, 0, width - 1)
            other = labels[ny, nx]
            step = np.abs(depth[ys, xs] - depth[ny, nx])
            cost = step * 10.0 + np.abs(chroma[ys, xs] - chroma[ny, nx]).sum(axis=-1)
            with np.errstate(invalid="ignore"):
                smooth = step <= _jump(config, depth[ys, xs])
            better = (other > 0) & smooth & (cost < best_cost)
            best_cost[better] = cost[better]
            best_label[better] = other[better]
        if not best_label.any():
            break
        labels[ys, xs] = np.where(best_label > 0, best_label, labels[ys, xs])
    return labels


@dataclass(frozen=True)
class Contact:
    """Neighbour pixel pairs without a depth jump between two regions, and how low they reach on each side."""

    pairs: int
    lowest_first: float  # lowest height above the table of the first region's pixels in the contact
    lowest_second: float


def _smooth_contacts(labels: np.ndarray, depth: np.ndarray, height: np.ndarray,
                     config: SplitConfig) -> dict[tuple[int, int], Contact]:
    """The contacts between each two labels a < b."""
    base = int(labels.max()) + 1
    codes, first_heights, second_heights = [], [], []
    for dy, dx in NEIGHBOURS[:2]:
        other, other_depth = _shifted(labels, dy, dx, 0), _shifted(depth, dy, dx, np.nan)
        other_height = _shifted(height, dy, dx, np.nan)
        with np.errstate(invalid="ignore"):
            smooth = np.abs(depth - other_depth) <= _jump(config, depth)
        pair = smooth & (labels > 0) & (other > 0) & (labels != other)
        mine_first = labels[pair] < other[pair]
        codes.append(np.minimum(labels[pair], other[pair]).astype(np.int64) * base
                     + np.maximum(labels[pair], other[pair]))
        first_heights.append(np.where(mine_first, height[pair], other_height[pair]))
        second_heights.append(np.where(mine_first, other_height[pair], height[pair]))
    codes_all = np.concatenate(codes)
    order = np.argsort(codes_all, kind="stable")
    found, starts, counts = np.unique(codes_all[order], return_index=True, return_counts=True)
    if len(found) == 0:
        return {}
    first_low = np.minimum.reduceat(np.nan_to_num(np.concatenate(first_heights)[order], nan=np.inf), starts)
    second_low = np.minimum.reduceat(np.nan_to_num(np.concatenate(second_heights)[order], nan=np.inf), starts)
    return {(int(c // base), int(c % base)): Contact(int(n), float(f), float(s))
            for c, n, f, s in zip(found, counts, first_low, second_low, strict=True)}


def _extremes(values: np.ndarray, labels: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """Smallest and largest finite value under each label 0..count-1 (inf and -inf where none)."""
    kept = (labels > 0) & np.isfinite(values)
    lowest, highest = np.full(count, np.inf), np.full(count, -np.inf)
    if kept.any():
        index = np.arange(1, count)
        low, high, _, _ = ndimage.extrema(values[kept], labels[kept], index)
        present = np.isin(index, labels[kept])
        lowest[1:][present], highest[1:][present] = np.asarray(low)[present], np.asarray(high)[present]
    return lowest, highest


def _footprints(labels: np.ndarray, count: int, points: np.ndarray) -> np.ndarray:
    """count x 4 world-frame (x0, y0, x1, y1) box of each label's points."""
    (x0, x1), (y0, y1) = _extremes(points[..., 0], labels, count), _extremes(points[..., 1], labels, count)
    return np.stack([x0, y0, x1, y1], axis=1)


def _overlap(first: np.ndarray, second: np.ndarray) -> float:
    """Intersection of two (x0, y0, x1, y1) boxes as a share of the smaller: 1 when one stands over the other."""
    width = min(first[2], second[2]) - max(first[0], second[0])
    depth = min(first[3], second[3]) - max(first[1], second[1])
    area = min((b[2] - b[0]) * (b[3] - b[1]) for b in (first, second))
    return float(max(width, 0) * max(depth, 0) / area) if area > 0 else 0.0


def _border_lengths(labels: np.ndarray, count: int) -> np.ndarray:
    """Neighbour pixel pairs of each label with any other label (background included)."""
    lengths = np.zeros(count, np.int64)
    for dy, dx in NEIGHBOURS:
        differs = labels != _shifted(labels, dy, dx, 0)
        lengths += np.bincount(labels[differs], minlength=count)
    return lengths


def _join_unsupported(labels: np.ndarray, count: int, depth: np.ndarray, height: np.ndarray,
                      points: np.ndarray, config: SplitConfig) -> np.ndarray:
    """Relabel so that each region not reaching the table shares the label of what holds it."""
    lowest, highest = _extremes(height, labels, count)
    unsupported = (lowest > config.support_m) & (lowest > config.support_ratio * np.maximum(highest, 0.0))
    unsupported[0] = False
    parent = list(range(count))

    def root(label: int) -> int:
        while parent[label] != label:
            parent[label] = parent[parent[label]]
            label = parent[label]
        return label

    border = _border_lengths(labels, count)
    for (a, b), contact in _smooth_contacts(labels, depth, height, config).items():
        # Held: an unsupported region touching another at its own bottom (a lid, a band, a seat back),
        # not part way up (the top of an object seen behind another).
        held = contact.pairs >= config.min_contact_px and (
            (unsupported[a] and contact.lowest_first <= lowest[a] + config.support_m)
            or (unsupported[b] and contact.lowest_second <= lowest[b] + config.support_m))
        if held or contact.pairs >= config.enclosed_share * min(border[a], border[b]):
            parent[root(a)] = root(b)
    boxes = _footprints(labels, count, points)
    for region in np.flatnonzero(unsupported):
        for other in range(1, count):
            if other != region and _overlap(boxes[region], boxes[other]) >= config.min_support_overlap:
                parent[root(region)] = root(other)
    return np.array([root(label) for label in range(count)], np.int32)[labels]


def split_instances(candidate: np.ndarray, depth: np.ndarray, rgb: np.ndarray, points: np.ndarray,
                    height: np.ndarray, config: SplitConfig) -> list[np.ndarray]:
    """Boolean masks (full image size) of the instances among candidate pixels, largest first; specks dropped.

    points are the pixels' world points and height their heights above the table.
    """
    ys, xs = np.nonzero(candidate)
    if len(ys) == 0:
        return []
    roi = (slice(ys.min(), ys.max() + 1), slice(xs.min(), xs.max() + 1))
    local, depth, chroma = candidate[roi], depth[roi], chromaticity(rgb[roi])
    cut = _cut_pixels(local, depth, chroma, config)
    count, labels = cv2.connectedComponents((local & ~cut).astype(np.uint8), connectivity=4)
    labels = _reattach(labels.astype(np.int32), local & cut, depth, chroma, config)
    labels = _join_unsupported(labels, count, depth, height[roi], points[roi], config)
    sizes = np.bincount(labels.ravel(), minlength=count)
    masks = []
    for label in np.argsort(-sizes):
        if label > 0 and sizes[label] >= config.min_pixels:
            mask = np.zeros_like(candidate)
            mask[roi] = labels == label
            masks.append(mask)
    return masks
