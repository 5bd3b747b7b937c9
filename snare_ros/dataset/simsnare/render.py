"""The 8 horizontal views of one object, rendered as the robot's wrist camera would see it.

The camera stays put in a pybullet DIRECT client of its own and the object turns under it on a
table top like the robot's, so the lighting relative to the camera (TinyRenderer's default, as in
the robot's camera) is the same in every view and does not give the view away. As on the robot,
the camera looks down from 35 to 82 degrees and aims beside the object, so the object stands off
the camera's axis and its vertical edges lean. Only a window of the robot camera's image around
where the object projects is rendered (an off-centre frustum at the robot camera's focal length),
so each crop has the resolution a robot crop would have, and the pixels a full frame would have.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from snare_ros.constants import NUM_VIEWS
from snare_ros.crops import DEFAULT_CROP_SIZE, square_crop, square_labels
from snare_ros.sim.camera import CameraSpec
from snare_ros.sim.objects import ObjectModel, spawn_object
from snare_ros.sim.world import TABLE_RGBA

from .visibility import ViewMeasure, measure_view

VIEW_STEP_DEG = 360.0 / NUM_VIEWS
# Renders stand on a table top of the robot world's colour.
TABLE_HALF_EXTENTS = (0.5, 0.5, 0.01)


# The robot's crops of objects on its table (the initial vantage and the grounder's second ones, objects
# 8.5 cm either side of the workspace centre) see them from 37 to 81 degrees above for objects 3 to 24 cm
# tall (39 to 82 measured in benchmarks/view_gap.py), from 0.39 to 0.51 m, with the camera aimed 0.07 to
# 0.10 m beside them, level with their centre.
ELEVATION_RANGE_DEG = (35.0, 82.0)
DISTANCE_RANGE_M = (0.4, 0.55)
AIM_OFFSET_RANGE_M = (0.04, 0.11)
# Margin of the rendered window around the projection of the object's bounding sphere.
WINDOW_MARGIN_PX = 2
NEAR_M, FAR_M = 0.05, 2.0


@dataclass(frozen=True)
class ViewCamera:
    """Where the camera sits relative to the object, like the Panda's wrist camera above a table.

    elevation_deg and distance are those of the line from the camera to the object's centre. The
    camera aims at a point aim_offset_m from the object's centre, level with it, in the direction
    aim_direction_deg (0: straight on beyond the object, 90: to its left as the camera sees it),
    as the robot aims at the middle of its workspace with the objects around it.
    """

    elevation_deg: float
    distance: float
    aim_offset_m: float = 0.0
    aim_direction_deg: float = 0.0

    @staticmethod
    def draw(rng: np.random.Generator) -> ViewCamera:
        return ViewCamera(float(rng.uniform(*ELEVATION_RANGE_DEG)), float(rng.uniform(*DISTANCE_RANGE_M)),
                          float(rng.uniform(*AIM_OFFSET_RANGE_M)), float(rng.uniform(0.0, 360.0)))

    def eye_and_aim(self, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Camera position and the point it aims at, seeing target from world azimuth 180 degrees."""
        elevation, direction = math.radians(self.elevation_deg), math.radians(self.aim_direction_deg)
        eye = target + self.distance * np.array([-math.cos(elevation), 0.0, math.sin(elevation)])
        aim = target + self.aim_offset_m * np.array([math.cos(direction), math.sin(direction), 0.0])
        return eye, aim


@dataclass(frozen=True)
class ObjectViews:
    """crops[i] is view i (camera at azimuth i*45 degrees, 0 = front); measures[i] is what view i
    shows of each part (pixels, what it touches, the silhouette's box); labels[i] is view i's rendered
    window with the part index per pixel (-1 off the object): crops[i] is square_crop of its mask, and
    part_crops[i] the part index + 1 (0 off the object) at each pixel of crops[i]."""

    crops: list[np.ndarray]
    measures: list[ViewMeasure]
    labels: list[np.ndarray]
    part_crops: list[np.ndarray]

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

    def window(self, eye: np.ndarray, aim: np.ndarray, target: np.ndarray, radius: float) -> tuple[int, int, int, int]:
        """Left, top, width and height in the robot camera's image of the part rendered: the pixels
        around the projection of a sphere of this radius at target, or the whole image."""
        spec = self.camera
        if self.full_frame:
            return 0, 0, spec.width, spec.height
        forward = (aim - eye) / np.linalg.norm(aim - eye)
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        centre = target - eye
        depth = float(centre @ forward)
        bounds = []
        for axis, middle in ((right, spec.width / 2), (down, spec.height / 2)):
            # The sphere's tangents from the eye in the plane of this image axis and the line of sight.
            across = float(centre @ axis)
            half = math.asin(min(1.0, radius / math.hypot(across, depth)))
            angles = math.atan2(across, depth) + np.array([-half, half])
            low, high = middle + spec.focal_px * np.tan(angles)
            bounds.append((math.floor(low) - WINDOW_MARGIN_PX, math.ceil(high) + WINDOW_MARGIN_PX))
        (left, right_px), (top, bottom) = bounds
        return left, top, right_px - left, bottom - top

    def projection(self, left: int, top: int, width: int, height: int) -> list[float]:
        """OpenGL frustum of these pixels of the robot camera's image (principal point at its centre)."""
        spec, scale = self.camera, NEAR_M / self.camera.focal_px
        x0, y0 = left - spec.width / 2, spec.height / 2 - top
        return p.computeProjectionMatrix(x0 * scale, (x0 + width) * scale, (y0 - height) * scale, y0 * scale,
                                         NEAR_M, FAR_M)

    def render(self, model: ObjectModel, camera: ViewCamera) -> ObjectViews:
        p.resetSimulation(physicsClientId=self.client)
        table = p.createVisualShape(p.GEOM_BOX, halfExtents=TABLE_HALF_EXTENTS, rgbaColor=TABLE_RGBA,
                                    physicsClientId=self.client)
        p.createMultiBody(0, -1, table, [0, 0, -TABLE_HALF_EXTENTS[2]], physicsClientId=self.client)
        body = spawn_object(self.client, model, (0.0, 0.0), 0.0)
        resting = p.getBasePositionAndOrientation(body, physicsClientId=self.client)[0]
        target, radius = turning_sphere(model)
        eye, aim = camera.eye_and_aim(target)
        view = p.computeViewMatrix(eye.tolist(), aim.tolist(), [0, 0, 1])
        left, top, width, height = self.window(eye, aim, target, radius)
        projection = self.projection(left, top, width, height)
        if len(model.parts) >= 255:
            raise ValueError(f"{model.object_id} has {len(model.parts)} parts: part crops hold at most 254")
        crops, measures, labels, part_crops = [], [], [], []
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
            labels.append(np.where(on, seg >> 24, -1).astype(np.int16))
            part_crops.append(square_labels((labels[-1] + 1).astype(np.uint8), on, self.image_size))
            measures.append(measure_view(labels[-1], len(model.parts)))
        return ObjectViews(crops, measures, labels, part_crops)


def turning_sphere(model: ObjectModel) -> tuple[np.ndarray, float]:
    """Centre and radius of a sphere that holds the object in every view: it turns about its own vertical
    axis, which need not pass through its box's centre."""
    lo, hi = model.bounds
    reach = np.linalg.norm([max(-lo[0], hi[0]), max(-lo[1], hi[1]), hi[2] / 2])
    return np.array([0.0, 0.0, float(hi[2]) / 2]), float(reach)
