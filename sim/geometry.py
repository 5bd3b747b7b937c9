"""Rigid transforms as (position, quaternion xyzw) pairs, pybullet's convention."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class Pose:
    """A rigid transform: position in metres, orientation as a unit quaternion (x, y, z, w)."""

    position: np.ndarray
    orientation: np.ndarray

    @staticmethod
    def of(position, orientation=(0.0, 0.0, 0.0, 1.0)) -> Pose:
        q = np.asarray(orientation, float)
        return Pose(np.asarray(position, float), q / np.linalg.norm(q))

    @property
    def rotation(self) -> np.ndarray:
        """3x3 rotation matrix; its columns are the frame's axes in the parent frame."""
        return Rotation.from_quat(self.orientation).as_matrix()

    def __mul__(self, other: Pose) -> Pose:
        r = Rotation.from_quat(self.orientation)
        return Pose.of(self.position + r.apply(other.position),
                       (r * Rotation.from_quat(other.orientation)).as_quat())

    def inverse(self) -> Pose:
        r = Rotation.from_quat(self.orientation).inv()
        return Pose.of(-r.apply(self.position), r.as_quat())

    def distance_to(self, other: Pose) -> tuple[float, float]:
        """Position error in metres and orientation error in degrees."""
        rel = Rotation.from_quat(self.orientation).inv() * Rotation.from_quat(other.orientation)
        return float(np.linalg.norm(self.position - other.position)), float(np.degrees(rel.magnitude()))


def look_at(eye, target, world_up=(0.0, 0.0, 1.0)) -> Pose:
    """Pose of a camera optical frame (z forward, x right, y down) at eye looking at target."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(world_up, float))
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(z, (1.0, 0.0, 0.0))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return Pose.of(eye, Rotation.from_matrix(np.column_stack([x, y, z])).as_quat())


def spherical_eye(target, azimuth_deg: float, elevation_deg: float, distance: float) -> np.ndarray:
    """Point at distance from target; azimuth 0 is +x (away from the robot), elevation from the table."""
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    offset = distance * np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    return np.asarray(target, float) + offset
