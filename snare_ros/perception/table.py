"""The table as the dominant near-horizontal plane, found by RANSAC (no hard-coded height)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

WORLD_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class TablePlane:
    """normal . p + offset = 0 on the table; normal points up, so height() is the distance above it."""

    normal: np.ndarray
    offset: float
    hull: np.ndarray | None = None  # convex hull of the visible table in plane coordinates (cv2 contour)
    basis: np.ndarray | None = None  # 2x3: the two in-plane axes of the hull's coordinates

    def height(self, points: np.ndarray) -> np.ndarray:
        return points @ self.normal.astype(points.dtype) + np.asarray(self.offset, points.dtype)

    def contains(self, point: np.ndarray, margin: float = 0.0) -> bool:
        """Whether point's projection onto the plane lies over the visible table (within margin metres)."""
        if self.hull is None:
            return True
        uv = (self.basis @ point).astype(np.float32)
        return cv2.pointPolygonTest(self.hull, (float(uv[0]), float(uv[1])), True) >= -margin


def _plane_basis(normal: np.ndarray) -> np.ndarray:
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    first = np.cross(normal, helper)
    first /= np.linalg.norm(first)
    return np.stack([first, np.cross(normal, first)])


# RANSAC scores candidate planes on this many of the points; the winner is refined on all of them.
SCORING_POINTS = 4000


def fit_table_plane(points: np.ndarray, inlier_m: float, iterations: int, max_tilt_deg: float,
                    min_fraction: float, rng: np.random.Generator) -> TablePlane | None:
    """RANSAC over Nx3 world points; planes tilted more than max_tilt_deg from level are not tables.

    Of the level candidates the one with the most inliers wins and is refined by least squares;
    None when no candidate holds min_fraction of the points.
    """
    if len(points) < 3:
        return None
    points = points.astype(np.float64)
    scoring = points[rng.integers(0, len(points), size=min(SCORING_POINTS, len(points)))]
    samples = scoring[rng.integers(0, len(scoring), size=(iterations, 3))]
    normals = np.cross(samples[:, 1] - samples[:, 0], samples[:, 2] - samples[:, 0])
    norms = np.linalg.norm(normals, axis=1)
    keep = norms > 1e-9
    normals = normals[keep] / norms[keep, None]
    normals *= np.sign(normals @ WORLD_UP)[:, None]
    level = normals @ WORLD_UP >= np.cos(np.radians(max_tilt_deg))
    if not level.any():
        return None
    normals, anchors = normals[level], samples[keep][level, 0]
    offsets = -np.einsum("ij,ij->i", normals, anchors)
    counts = (np.abs(scoring @ normals.T + offsets) < inlier_m).sum(axis=0)
    best = int(np.argmax(counts))
    if counts[best] < max(3, min_fraction * len(scoring)):
        return None
    inliers = points[np.abs(points @ normals[best] + offsets[best]) < inlier_m]
    centre = inliers.mean(axis=0)
    normal = np.linalg.svd(inliers - centre, full_matrices=False)[2][2]
    normal *= np.sign(normal @ WORLD_UP)
    return TablePlane(normal, float(-normal @ centre))


def with_extent(plane: TablePlane, grid: np.ndarray, inlier_m: float) -> TablePlane:
    """plane with the hull of its largest connected patch in an HxWx3 point grid.

    The opening removes thin strips at table height that are not table, such as the bottom
    rows of something standing beside it, which would otherwise stretch the hull to them.
    """
    with np.errstate(invalid="ignore"):
        on = (np.abs(plane.height(grid)) < inlier_m).astype(np.uint8)
    on = cv2.morphologyEx(on, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    count, labels, stats, _ = cv2.connectedComponentsWithStats(on, connectivity=4)
    if count < 2:
        return plane
    largest = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    basis = _plane_basis(plane.normal)
    hull = cv2.convexHull((grid[labels == largest] @ basis.T.astype(grid.dtype)).astype(np.float32))
    return replace(plane, hull=hull, basis=basis)
