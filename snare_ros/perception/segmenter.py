"""One RGB-D view in, the objects on the table out: masks, crops and world-frame boxes."""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from snare_ros.crops import DEFAULT_CROP_SIZE, square_crop
from snare_ros.parameters import described
from snare_ros.sim.geometry import Pose

from .geometry import valid_depth, world_points
from .instances import SplitConfig, split_instances
from .table import TablePlane, fit_table_plane, with_extent
from .upright import upright_view

# Every how many pixels (in x and y) the table fit samples the depth image.
PLANE_SAMPLE_STRIDE = 4
# Margin around a mask's box handed to square_crop: more than its dilation, so the crop is the same.
CROP_PAD_PX = 8


@dataclass(frozen=True)
class SegmenterConfig:
    min_depth_m: float = described(0.05, "Nearer depth is no return", 0.0, 100.0)
    max_depth_m: float = described(2.5, "Farther depth is no return", 0.0, 100.0)
    plane_inlier_m: float = described(0.005, "Distance from the table plane that still counts as table", 0.0001, 0.1)
    plane_iterations: int = described(150, "RANSAC candidate planes per frame", 1, 10000)
    max_table_tilt_deg: float = described(25.0, "Planes tilted more than this from level are not the table",
                                          0.0, 90.0)
    min_table_fraction: float = described(0.05, "Share of the valid pixels the table must cover to be found",
                                          0.0, 1.0)
    min_height_m: float = described(0.003, "Lower points above the table are table", 0.0, 1.0)
    max_height_m: float = described(0.30, "Higher points above the table are ignored (the gripper)", 0.0, 10.0)
    table_margin_m: float = described(0.02, "How far past the visible table edge an object may stand", 0.0, 1.0)
    crop_size: int = described(DEFAULT_CROP_SIZE, "Side of the square crops, pixels", 8, 4096)
    upright_crops: bool = described(False, "Crop each object as a level camera at the camera's position aimed at "
                                           "it would see it, as the training renders frame objects (false: as the "
                                           "camera sees it; on the simulated Panda upright crops measured no gain)")
    split: SplitConfig = field(default_factory=SplitConfig)

    def __post_init__(self) -> None:
        if self.min_depth_m >= self.max_depth_m:
            raise ValueError(f"min_depth_m ({self.min_depth_m}) must be below max_depth_m ({self.max_depth_m})")
        if self.min_height_m >= self.max_height_m:
            raise ValueError(f"min_height_m ({self.min_height_m}) must be below max_height_m ({self.max_height_m})")


@dataclass(frozen=True)
class Detection:
    """One object in one view. box is (x, y, width, height) in pixels; points are in the world frame."""

    mask: np.ndarray
    box: tuple[int, int, int, int]
    crop: np.ndarray
    centroid: np.ndarray  # mean of the visible points
    lower: np.ndarray  # corners of the axis-aligned box of the visible points
    upper: np.ndarray
    height: float  # of the highest visible point above the table plane
    truncated: bool

    @property
    def extent(self) -> np.ndarray:
        return self.upper - self.lower

    @property
    def anchor(self) -> np.ndarray:
        """Middle of the box's top: stays put between views, where the centroid follows the visible side
        and the box's bottom hides from high views."""
        return np.array([(self.lower[0] + self.upper[0]) / 2, (self.lower[1] + self.upper[1]) / 2, self.upper[2]])

    @property
    def pixel_count(self) -> int:
        return int(self.mask.sum())


@dataclass(frozen=True)
class ViewSegmentation:
    detections: list[Detection]
    table: TablePlane | None  # None when no table was found (then there are no detections)


class Segmenter:
    """Library segmentation, no ROS: the node and the benchmark both call segment()."""

    def __init__(self, config: SegmenterConfig | None = None, seed: int = 0) -> None:
        self.config = config or SegmenterConfig()
        self.rng = np.random.default_rng(seed)

    def segment(self, rgb: np.ndarray, depth: np.ndarray, intrinsics: np.ndarray, camera_pose: Pose,
                body_ids: np.ndarray | None = None) -> ViewSegmentation:
        """Objects in the view; with body_ids (pybullet's segmentation buffer) instances are ground truth."""
        check_frame(rgb, depth, body_ids)
        cfg = self.config
        valid = valid_depth(depth, cfg.min_depth_m, cfg.max_depth_m)
        points = world_points(np.where(valid, depth, np.nan), intrinsics, camera_pose)
        table = self._fit_table(points, valid)
        if table is None:
            return ViewSegmentation([], None)
        with np.errstate(invalid="ignore"):
            height = table.height(points)
            candidate = valid & (height > cfg.min_height_m) & (height < cfg.max_height_m)
        masks = (ground_truth_masks(body_ids, candidate, cfg.split.min_pixels) if body_ids is not None
                 else split_instances(candidate, depth, rgb, points, height, cfg.split))
        detections = [self._detection(rgb, points, height, mask, intrinsics, camera_pose) for mask in masks]
        return ViewSegmentation([d for d in detections
                                 if d is not None and table.contains(d.anchor, cfg.table_margin_m)], table)

    def _fit_table(self, points: np.ndarray, valid: np.ndarray) -> TablePlane | None:
        cfg = self.config
        grid = (slice(None, None, PLANE_SAMPLE_STRIDE),) * 2
        plane = fit_table_plane(points[grid][valid[grid]], cfg.plane_inlier_m, cfg.plane_iterations,
                                cfg.max_table_tilt_deg, cfg.min_table_fraction, self.rng)
        return None if plane is None else with_extent(plane, points[grid], cfg.plane_inlier_m)

    def _detection(self, rgb: np.ndarray, points: np.ndarray, heights: np.ndarray, mask: np.ndarray,
                   intrinsics: np.ndarray, camera_pose: Pose) -> Detection | None:
        x, y, width, height = cv2.boundingRect(mask.astype(np.uint8))
        box = (slice(y, y + height), slice(x, x + width))
        inside = mask[box]
        finite = np.isfinite(points[box][inside]).all(axis=1)
        object_points = points[box][inside][finite]
        if len(object_points) == 0:
            return None
        lower, upper = object_points.min(axis=0).astype(float), object_points.max(axis=0).astype(float)
        rows, cols = mask.shape
        return Detection(
            mask=mask,
            box=(x, y, width, height),
            crop=self._crop(rgb, mask, (x, y, width, height), intrinsics, camera_pose, (lower + upper) / 2),
            centroid=object_points.mean(axis=0).astype(float),
            lower=lower,
            upper=upper,
            height=float(heights[box][inside][finite].max()),
            truncated=bool(x == 0 or y == 0 or x + width == cols or y + height == rows),
        )

    def _crop(self, rgb: np.ndarray, mask: np.ndarray, box: tuple[int, int, int, int], intrinsics: np.ndarray,
              camera_pose: Pose, centre: np.ndarray) -> np.ndarray:
        """The square crop of the object under mask, whose box is (x, y, width, height)."""
        if self.config.upright_crops:
            rgb, mask = upright_view(rgb, mask, intrinsics, camera_pose, centre)
            box = cv2.boundingRect(mask.astype(np.uint8))
        x, y, width, height = box
        pad = (slice(max(0, y - CROP_PAD_PX), y + height + CROP_PAD_PX),
               slice(max(0, x - CROP_PAD_PX), x + width + CROP_PAD_PX))
        return square_crop(rgb[pad], mask[pad], self.config.crop_size)


def check_frame(rgb: np.ndarray, depth: np.ndarray, body_ids: np.ndarray | None = None) -> None:
    """ValueError with the reason when the images cannot belong to one frame."""
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"colour image has shape {rgb.shape}, expected HxWx3")
    if depth.ndim != 2 or depth.shape != rgb.shape[:2]:
        raise ValueError(f"depth image is {depth.shape[::-1]} but colour is {rgb.shape[1::-1]} (width, height)")
    if body_ids is not None and body_ids.shape != depth.shape:
        raise ValueError(f"segmentation image is {body_ids.shape[::-1]} but colour is {rgb.shape[1::-1]}")


def ground_truth_masks(body_ids: np.ndarray, candidate: np.ndarray, min_pixels: int) -> list[np.ndarray]:
    """Whole body masks of the bodies that stand on the table: most of their pixels are candidates.

    The table (at height 0), the gripper (too high) and the background fail that test, so the node
    needs no list of body ids.
    """
    masks = []
    for body in np.unique(body_ids):
        mask = body_ids == body
        if body >= 0 and mask.sum() >= min_pixels and candidate[mask].mean() > 0.5:
            masks.append(mask)
    return sorted(masks, key=lambda m: -int(m.sum()))
