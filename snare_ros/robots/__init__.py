"""What the grounder's procedure needs of a robot, and the robots that provide it: SimRobot in-process
(robots.sim_robot: the benchmarks, tests against the simulator) and RosRobot over ROS (robots.ros_robot: the
grounder node). This module imports neither, so the selector needs neither pybullet nor rclpy."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


@dataclass(frozen=True)
class SeenObject:
    """One segmented object in one view: its stable id, masked square crop, world centroid and image box, and
    its measured size (x and y extent of its visible points, height above the table; metres) where known."""

    id: int
    crop: np.ndarray
    position: tuple[float, float, float]
    box: tuple[int, int, int, int]
    size: tuple[float, float, float] | None = None


class Robot(Protocol):
    def vantages(self) -> dict[str, float]:
        """The arm's named vantage points with their azimuths (degrees); {} while the arm has not said."""

    def move(self, vantage: str) -> bool:
        """Bring the camera to vantage; False when the arm cannot."""

    def look(self, leave_for: str | None = None) -> list[SeenObject]:
        """The objects of the first segmented view taken after the call; RequestError on a silent camera.

        leave_for: the vantage the next move() goes to, which the camera may set off for once this view's frame
        is captured, while the frame is rendered and segmented (a robot that does one thing at a time moves at
        move())."""
