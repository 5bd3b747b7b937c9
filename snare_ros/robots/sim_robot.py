"""The robot in one process: the simulated Panda and the segmenter, without ROS.

The nodes run the same library code across processes (robots.ros_robot); this is the fast path for the
robot-episode benchmarks and for tests of the selector against the real simulator.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from snare_ros.perception import ObjectTracker, Segmenter
from snare_ros.robots import SeenObject
from snare_ros.sim.camera import Frame
from snare_ros.sim.panda import UnreachableError
from snare_ros.sim.world import SimWorld
from snare_ros.timing import Timings


@dataclass
class RobotTimes(Timings):
    """Seconds per stage (motion_sim_s: what the moves would cost a real robot), and the camera's travel."""

    travel_m: float = 0.0
    moves: int = 0
    refused: list[str] = field(default_factory=list)


class SimRobot:
    """The Robot protocol over an in-process SimWorld and Segmenter."""

    def __init__(self, world: SimWorld, segmenter: Segmenter | None = None, tolerance_m: float = 0.04) -> None:
        self.world = world
        self.segmenter = segmenter or Segmenter()
        self.tracker = ObjectTracker(tolerance_m)
        self.times = RobotTimes()

    def new_scene(self) -> None:
        """Forget object ids and timings: the next look starts a new episode."""
        self.tracker.reset()
        self.times = RobotTimes()

    def vantages(self) -> dict[str, float]:
        return {name: vantage.azimuth_deg for name, vantage in self.world.config.vantages.items()}

    def move(self, vantage: str) -> bool:
        tick = time.monotonic()
        start = self.world.camera_pose().position
        try:
            self.times.motion_sim_s += self.world.move_camera(self.world.vantage_pose(vantage)).sim_seconds
        except (KeyError, UnreachableError):
            self.times.refused.append(vantage)
            return False
        finally:
            self.times.motion += time.monotonic() - tick
        moved = float(((self.world.camera_pose().position - start) ** 2).sum() ** 0.5)
        self.times.travel_m += moved
        self.times.moves += moved > 0.01
        return True

    def look(self, leave_for: str | None = None) -> list[SeenObject]:
        """One thing at a time in one process: the move to leave_for waits for move()."""
        return self.objects_in(self.capture())

    def capture(self) -> Frame:
        """A frame from where the camera stands, its render time counted."""
        tick = time.monotonic()
        frame = self.world.capture()
        self.times.rendering += time.monotonic() - tick
        return frame

    def objects_in(self, frame: Frame) -> list[SeenObject]:
        """The segmenter's objects of a captured frame, with the ids the tracker gives them."""
        tick = time.monotonic()
        view = self.segmenter.segment(frame.rgb, frame.depth, self.world.config.camera.matrix, frame.camera_pose)
        ids = self.tracker.assign([d.anchor for d in view.detections])
        self.times.segmentation += time.monotonic() - tick
        return [SeenObject(i, d.crop, tuple(float(v) for v in d.centroid), d.box,
                           (float(d.extent[0]), float(d.extent[1]), d.height))
                for i, d in zip(ids, view.detections, strict=True)]
