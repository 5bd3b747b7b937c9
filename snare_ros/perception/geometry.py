"""Back-projection of depth images into the world frame."""

from __future__ import annotations

import numpy as np

from snare_ros.sim.geometry import Pose


def valid_depth(depth: np.ndarray, min_depth: float, max_depth: float) -> np.ndarray:
    """Pixels with a usable return: finite and inside (min_depth, max_depth); NaN, zero and far are not."""
    with np.errstate(invalid="ignore"):
        return np.isfinite(depth) & (depth > min_depth) & (depth < max_depth)


def world_points(depth: np.ndarray, intrinsics: np.ndarray, camera_pose: Pose) -> np.ndarray:
    """HxWx3 world-frame point of every pixel (NaN where depth is NaN), camera in optical convention."""
    height, width = depth.shape
    fx, fy, cx, cy = intrinsics[0, 0], intrinsics[1, 1], intrinsics[0, 2], intrinsics[1, 2]
    u = (np.arange(width, dtype=np.float32) - np.float32(cx)) / np.float32(fx)
    v = (np.arange(height, dtype=np.float32) - np.float32(cy)) / np.float32(fy)
    z = depth.astype(np.float32)
    camera = np.stack([u[None, :] * z, v[:, None] * z, z], axis=-1)
    rotation = camera_pose.rotation.astype(np.float32)
    return camera @ rotation.T + camera_pose.position.astype(np.float32)
