"""Views turned upright: the camera rotated about its own centre to look at an object with the world's up as up.

SimSNARE's renders, which the encoder and the heads are trained on, come from a level camera (its up is the
world's up) aimed near the object. A wrist camera may roll with the arm, and an object off its axis leans in its
image (on the simulated Panda the camera is nearly level and the lean is that perspective). Turning a camera
about its centre moves no point of the scene against another, so the view it would have seen is a homography of
the image it saw: u' ~ K R_v^T R_c K^-1 u, with R_c the camera's orientation and R_v the level one aimed at the
object. Off by default (SegmenterConfig.upright_crops): on the simulated Panda it measured no gain (README).
"""

from __future__ import annotations

import cv2
import numpy as np

from snare_ros.sim.geometry import Pose

WORLD_UP = np.array([0.0, 0.0, 1.0])
# Nearer than this to straight down (or up), the world's up has no direction in the image: the view is kept.
MIN_ANGLE_FROM_VERTICAL_DEG = 5.0


def level_rotation(eye: np.ndarray, target: np.ndarray, up: np.ndarray = WORLD_UP) -> np.ndarray | None:
    """Optical-frame axes (x right, y down, z forward, as columns) of a camera at eye aimed at target with up
    as its up; None when it would look along up."""
    forward = np.asarray(target, float) - np.asarray(eye, float)
    length = np.linalg.norm(forward)
    if length == 0:
        return None
    forward /= length
    if abs(forward @ up) > np.cos(np.radians(MIN_ANGLE_FROM_VERTICAL_DEG)):
        return None
    down = (up @ forward) * forward - up
    down /= np.linalg.norm(down)
    return np.column_stack([np.cross(down, forward), down, forward])


def upright_homography(intrinsics: np.ndarray, camera_pose: Pose, target: np.ndarray) -> np.ndarray | None:
    """3x3 map of pixels of the camera to those of the level camera at its centre aimed at target."""
    level = level_rotation(camera_pose.position, target)
    if level is None:
        return None
    return intrinsics @ level.T @ camera_pose.rotation @ np.linalg.inv(intrinsics)


def upright_view(rgb: np.ndarray, mask: np.ndarray, intrinsics: np.ndarray, camera_pose: Pose,
                 target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The image and the object's mask as the level camera aimed at target sees them (unchanged when it
    cannot be levelled); what the camera did not see is black and off the mask."""
    homography = upright_homography(intrinsics, camera_pose, target)
    if homography is None:
        return rgb, mask
    size = rgb.shape[1], rgb.shape[0]
    turned = cv2.warpPerspective(rgb, homography, size, flags=cv2.INTER_LINEAR)
    turned_mask = cv2.warpPerspective(mask.astype(np.uint8), homography, size, flags=cv2.INTER_NEAREST)
    return turned, turned_mask.astype(bool)
