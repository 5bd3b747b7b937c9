"""The 8 horizontal views of one object, rendered as the robot's wrist camera would see it.

The camera stays put in a pybullet DIRECT client of its own and the object turns under it on a
table top like the robot's, so the lighting relative to the camera (TinyRenderer's default, as in
the robot's camera) is the same in every view and does not give the view away. Only a window
around the object is rendered, at the robot camera's pixel focal length, so each crop has the
resolution a robot crop would have.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from snare_ros.constants import NUM_VIEWS
from snare_ros.crops import DEFAULT_CROP_SIZE, square_crop
from snare_ros.sim.camera import CameraSpec
from snare_ros.sim.objects import ObjectModel, spawn_object
from snare_ros.sim.world import TABLE_RGBA

from .visibility import ViewMeasure, measure_view

VIEW_STEP_DEG = 360.0 / NUM_VIEWS
# Renders stand on the robot world's table colour, so the rim that square_crop's mask dilation keeps
# around the object is the same colour in training crops as in robot crops.
TABLE_HALF_EXTENTS = (0.5, 0.5, 0.01)


@dataclass(frozen=True)
class ViewCamera:
    """Where the camera sits relative to the object: like the Panda's wrist camera above a table."""

    elevation_deg: float
    distance: float

    @staticmethod
    def draw(rng: np.random.Generator) -> ViewCamera:
        return ViewCamera(float(rng.uniform(30.0, 55.0)), float(rng.uniform(0.4, 0.55)))


@dataclass(frozen=True)
class ObjectViews:
    """crops[i] is view i (camera at azimuth i*45 degrees, 0 = front); measures[i] is what view i
    shows of each part (pixels, what it touches, the silhouette's box)."""

    crops: list[np.ndarray]
    measures: list[ViewMeasure]

    @property
    def part_pixels(self) -> np.ndarray:
        """(views, parts) pixel counts."""
        return np.stack([m.part_pixels for m in self.measures])


class ViewRenderer:
    """One private DIRECT client, reused for every object it renders."""

    def __init__(self, image_size: int = DEFAULT_CROP_SIZE, camera: CameraSpec | None = None,
                 full_frame: bool = False) -> None:
        """full_frame renders the robot camera's whole image instead of the window (same crops, slower)."""
        self.image_size = image_size
        self.camera = camera or CameraSpec()
        self.full_frame = full_frame
        self.client = p.connect(p.DIRECT)

    def close(self) -> None:
        p.disconnect(self.client)

    def __enter__(self) -> ViewRenderer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def frame(self, radius: float, distance: float) -> tuple[int, int, float]:
        """Image width, height and vertical FOV (degrees): a square window just around an object of
        this bounding radius at the robot camera's focal length, or the robot camera's whole frame."""
        if self.full_frame:
            return self.camera.width, self.camera.height, self.camera.vertical_fov_deg
        focal = self.camera.focal_px
        window = int(min(2 * math.ceil(1.1 * focal * radius / (distance - radius)), self.camera.height))
        return window, window, math.degrees(2 * math.atan(window / 2 / focal))

    def render(self, model: ObjectModel, camera: ViewCamera) -> ObjectViews:
        p.resetSimulation(physicsClientId=self.client)
        table = p.createVisualShape(p.GEOM_BOX, halfExtents=TABLE_HALF_EXTENTS, rgbaColor=TABLE_RGBA,
                                    physicsClientId=self.client)
        p.createMultiBody(0, -1, table, [0, 0, -TABLE_HALF_EXTENTS[2]], physicsClientId=self.client)
        body = spawn_object(self.client, model, (0.0, 0.0), 0.0)
        resting = p.getBasePositionAndOrientation(body, physicsClientId=self.client)[0]
        lo, hi = model.bounds
        target = [0.0, 0.0, float(hi[2]) / 2]
        # The object turns about its own vertical axis, which need not pass through its box's centre.
        radius = float(np.linalg.norm([max(-lo[0], hi[0]), max(-lo[1], hi[1]), hi[2] / 2]))
        elevation = math.radians(camera.elevation_deg)
        eye = [-camera.distance * math.cos(elevation), 0.0, target[2] + camera.distance * math.sin(elevation)]
        view = p.computeViewMatrix(eye, target, [0, 0, 1])
        width, height, fov = self.frame(radius, camera.distance)
        projection = p.computeProjectionMatrixFOV(fov, width / height, 0.05, 2.0)
        crops, measures = [], []
        for i in range(NUM_VIEWS):
            # The camera is at world azimuth 180 degrees; turning the object by 180 - i*45 puts it at
            # azimuth i*45 in the object's frame.
            yaw = math.radians(180.0 - i * VIEW_STEP_DEG)
            p.resetBasePositionAndOrientation(body, resting, p.getQuaternionFromEuler([0, 0, yaw]),
                                              physicsClientId=self.client)
            _, _, rgba, _, seg = p.getCameraImage(width, height, view, projection, renderer=p.ER_TINY_RENDERER,
                                                  flags=p.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX,
                                                  physicsClientId=self.client)
            rgb = np.asarray(rgba, np.uint8).reshape(height, width, 4)[..., :3]
            seg = np.asarray(seg, np.int64).reshape(height, width)
            on = (seg >= 0) & ((seg & ((1 << 24) - 1)) == body)
            if on[0].any() or on[-1].any() or on[:, 0].any() or on[:, -1].any():
                raise RuntimeError(f"{model.object_id} view {i} runs off the rendered window")
            crops.append(square_crop(rgb, on, self.image_size))
            measures.append(measure_view(np.where(on, seg >> 24, -1), len(model.parts)))
        return ObjectViews(crops, measures)

