"""A pinhole RGB-D camera rendered with pybullet's TinyRenderer (no GPU needed)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p

from snare_ros.parameters import described

from .geometry import Pose


@dataclass(frozen=True)
class CameraSpec:
    """Intrinsics like a RealSense D435's colour stream: 640x480, about 60 degrees vertical FOV."""

    width: int = described(640, "Image width in pixels", 1, 4096)
    height: int = described(480, "Image height in pixels", 1, 4096)
    vertical_fov_deg: float = described(58.0, "Vertical field of view, degrees", 1.0, 170.0)
    near: float = described(0.1, "Nearest valid depth, metres", 0.001, 10.0)
    far: float = described(3.0, "Farthest valid depth, metres (NaN beyond)", 0.01, 100.0)

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"camera resolution must be positive, got {self.width}x{self.height}")
        if not 1.0 <= self.vertical_fov_deg <= 170.0:
            raise ValueError(f"vertical_fov_deg must be in [1, 170], got {self.vertical_fov_deg}")
        if not 0 < self.near < self.far:
            raise ValueError(f"need 0 < near < far, got near={self.near} far={self.far}")

    @property
    def focal_px(self) -> float:
        return 0.5 * self.height / np.tan(np.radians(self.vertical_fov_deg) / 2)

    @property
    def matrix(self) -> np.ndarray:
        """3x3 intrinsic matrix K (principal point at the image centre)."""
        f = self.focal_px
        return np.array([[f, 0, self.width / 2], [0, f, self.height / 2], [0, 0, 1]])


@dataclass(frozen=True)
class Frame:
    """One render: colour (HxWx3 uint8), depth (HxW float32 metres, NaN beyond far), body-id segmentation."""

    rgb: np.ndarray
    depth: np.ndarray
    segmentation: np.ndarray
    camera_pose: Pose


def render(client: int, spec: CameraSpec, camera_pose: Pose) -> Frame:
    """Render from camera_pose (optical frame: z forward, x right, y down)."""
    rot = camera_pose.rotation
    eye = camera_pose.position
    view = p.computeViewMatrix(eye.tolist(), (eye + rot[:, 2]).tolist(), (-rot[:, 1]).tolist())
    proj = p.computeProjectionMatrixFOV(spec.vertical_fov_deg, spec.width / spec.height, spec.near, spec.far)
    _, _, rgba, zbuf, seg = p.getCameraImage(
        spec.width, spec.height, view, proj, renderer=p.ER_TINY_RENDERER,
        flags=p.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX, physicsClientId=client)
    rgba = np.asarray(rgba, np.uint8).reshape(spec.height, spec.width, 4)
    zbuf = np.asarray(zbuf, np.float64).reshape(spec.height, spec.width)
    depth = spec.far * spec.near / (spec.far - (spec.far - spec.near) * zbuf)
    depth[zbuf >= 1.0] = np.nan
    seg = np.asarray(seg, np.int64).reshape(spec.height, spec.width)
    body = np.where(seg >= 0, seg & ((1 << 24) - 1), -1).astype(np.int32)
    return Frame(rgba[..., :3].copy(), depth.astype(np.float32), body, camera_pose)
