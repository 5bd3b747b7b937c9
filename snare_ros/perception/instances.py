"""Splitting what stands on the table into instances: cut at depth jumps and colour changes.

Two touching objects come apart where the depth jumps between them (one in front of the other)
or where their chromaticity differs; two touching objects of one colour at one depth stay one.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

# The four neighbour offsets (dy, dx) used to compare a pixel with its neighbours.
NEIGHBOURS = ((0, 1), (1, 0), (0, -1), (-1, 0))
# Added to r + g + b before normalising so that near-black pixels do not make noisy chromaticity.
DARK_DAMPING = 10.0


@dataclass(frozen=True)
class SplitConfig:
    depth_jump_m: float = 0.01  # a depth step larger than this plus depth_jump_ratio * depth cuts
    depth_jump_ratio: float = 0.02
    chroma_jump: float = 0.06  # a chromaticity (r, g, b over r + g + b) step larger than this cuts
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


def _cut_pixels(candidate: np.ndarray, depth: np.ndarray, chroma: np.ndarray, config: SplitConfig) -> np.ndarray:
    """Pixels on the far side of a depth jump, or after a colour change, to a candidate neighbour."""
    cut = np.zeros_like(candidate)
    threshold = config.depth_jump_m + config.depth_jump_ratio * depth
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
                smooth = step <= config.depth_jump_m + config.depth_jump_ratio * depth[ys, xs]
            better = (other > 0) & smooth & (cost < best_cost)
            best_cost[better] = cost[better]
            best_label[better] = other[better]
        if not best_label.any():
            break
        labels[ys, xs] = np.where(best_label > 0, best_label, labels[ys, xs])
    return labels


def split_instances(candidate: np.ndarray, depth: np.ndarray, rgb: np.ndarray, config: SplitConfig) -> list[np.ndarray]:
    """Boolean masks (full image size) of the instances among candidate pixels, largest first; specks dropped."""
    ys, xs = np.nonzero(candidate)
    if len(ys) == 0:
        return []
    roi = (slice(ys.min(), ys.max() + 1), slice(xs.min(), xs.max() + 1))
    local, depth, chroma = candidate[roi], depth[roi], chromaticity(rgb[roi])
    cut = _cut_pixels(local, depth, chroma, config)
    count, labels = cv2.connectedComponents((local & ~cut).astype(np.uint8), connectivity=4)
    labels = _reattach(labels.astype(np.int32), local & cut, depth, chroma, config)
    sizes = np.bincount(labels.ravel(), minlength=count)
    masks = []
    for label in np.argsort(-sizes):
        if label > 0 and sizes[label] >= config.min_pixels:
            mask = np.zeros_like(candidate)
            mask[roi] = labels == label
            masks.append(mask)
    return masks
