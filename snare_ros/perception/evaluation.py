"""Random tabletop scenes and ground-truth comparisons, shared by the tests and the benchmark."""

from __future__ import annotations

import colorsys
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from snare_ros.sim.camera import Frame
from snare_ros.sim.scene import SHAPES, Scene, SceneObject
from snare_ros.sim.world import SimWorld

from .geometry import valid_depth, world_points
from .segmenter import Segmenter
from .tracking import ObjectTracker

# Where the objects are placed: around the workspace centre, in view from every named vantage.
AREA_X = (0.40, 0.60)
AREA_Y = (-0.12, 0.12)
GAP_M = 0.02  # between the bounding circles of objects that do not touch
TOUCH_GAP_M = 0.001
MIN_TOUCHING_HUE_STEP = 0.15  # touching objects differ this much in hue (0..1), else colour cannot split them


def _size(rng: np.random.Generator, shape: str) -> tuple[float, float, float]:
    if shape == "sphere":
        return (float(rng.uniform(0.035, 0.07)),) * 3
    width = float(rng.uniform(0.03, 0.08))
    depth = width if shape == "cylinder" else float(rng.uniform(0.03, 0.08))
    return width, depth, float(rng.uniform(0.03, 0.15))


def _colour(rng: np.random.Generator, hue: float) -> tuple[float, float, float]:
    return tuple(float(c) for c in colorsys.hsv_to_rgb(hue % 1.0, rng.uniform(0.5, 1.0), rng.uniform(0.35, 1.0)))


def _radius(obj: SceneObject) -> float:
    return float(np.hypot(obj.size[0], obj.size[1]) / 2)


def random_scene(rng: np.random.Generator, count: int, touching: bool) -> Scene:
    """count primitives of random shape, size and colour at random poses, no two overlapping.

    With touching, the first two stand face to face (box faces, or tangent curved sides) with
    a millimetre between them, turned alike.
    """
    hues = rng.uniform(0, 1, size=count)
    if touching:
        hues[1] = hues[0] + rng.uniform(MIN_TOUCHING_HUE_STEP, 1 - MIN_TOUCHING_HUE_STEP)
    objects: list[SceneObject] = []
    while len(objects) < count:
        index = len(objects)
        shape = SHAPES[int(rng.integers(len(SHAPES)))]
        size, yaw = _size(rng, shape), float(rng.uniform(-np.pi, np.pi))
        partner = touching and index == 1
        if partner:
            first = objects[0]
            reach = first.size[0] / 2 + size[0] / 2 + TOUCH_GAP_M
            x, y, yaw = first.x + reach * np.cos(first.yaw), first.y + reach * np.sin(first.yaw), first.yaw
        else:
            x, y = rng.uniform(*AREA_X), rng.uniform(*AREA_Y)
        candidate = SceneObject(f"object_{index}", float(x), float(y), yaw, shape, size, _colour(rng, hues[index]))
        if partner or all(np.hypot(candidate.x - o.x, candidate.y - o.y) >= _radius(candidate) + _radius(o) + GAP_M
                          for o in objects):
            objects.append(candidate)
    return Scene(tuple(objects))


@dataclass(frozen=True)
class TruthObject:
    body: int
    mask: np.ndarray
    centroid: np.ndarray  # mean of the visible points (the mask's pixels with depth)


def visible_truth(frame: Frame, intrinsics: np.ndarray, bodies: list[int], min_pixels: int) -> list[TruthObject]:
    """The objects of bodies that the frame shows with at least min_pixels pixels."""
    points = world_points(frame.depth, intrinsics, frame.camera_pose)
    valid = valid_depth(frame.depth, 0.0, np.inf)
    truth = []
    for body in bodies:
        mask = frame.segmentation == body
        if mask.sum() >= min_pixels and (mask & valid).any():
            truth.append(TruthObject(body, mask, points[mask & valid].mean(axis=0).astype(float)))
    return truth


def match_masks(predicted: list[np.ndarray], truth: list[np.ndarray]) -> list[tuple[int, int, float]]:
    """(predicted index, truth index, IoU) pairs of the assignment with the largest total IoU (IoU > 0)."""
    if not predicted or not truth:
        return []
    iou = np.zeros((len(predicted), len(truth)))
    for i, p in enumerate(predicted):
        for j, t in enumerate(truth):
            union = (p | t).sum()
            iou[i, j] = (p & t).sum() / union if union else 0.0
    rows, cols = linear_sum_assignment(-iou)
    return [(int(r), int(c), float(iou[r, c])) for r, c in zip(rows, cols, strict=True) if iou[r, c] > 0]


@dataclass(frozen=True)
class ViewResult:
    vantage: str
    predicted: int  # instances found
    visible: int  # objects the view shows with at least min_pixels pixels
    ious: list[float]  # per visible object, 0 where nothing matched it
    centroid_errors: list[float]  # metres, per matched object
    pieces: list[tuple[str, int]]  # per visible object: its kind and how many detections are mostly it (1 is right)
    seconds: float  # wall time of segmentation and id assignment
    cpu_seconds: float  # process CPU time of the same


@dataclass(frozen=True)
class SceneResult:
    views: list[ViewResult]
    same_id: int  # objects matched in the first and in a later view that kept their id
    changed_id: int


def evaluate_scene(world: SimWorld, segmenter: Segmenter, scene: Scene, vantages: list[str],
                   tolerance_m: float) -> SceneResult:
    world.load_scene(scene)
    return evaluate_views(world, segmenter, {world.objects[o.name]: o.shape for o in scene.objects}, vantages,
                          tolerance_m)


def pieces_of(detections: list[np.ndarray], truth: list[TruthObject], segmentation: np.ndarray) -> list[int]:
    """How many of the detection masks have most of their pixels on each truth object's body."""
    owners = []
    for mask in detections:
        bodies, counts = np.unique(segmentation[mask], return_counts=True)
        owners.append(bodies[np.argmax(counts)])
    return [sum(owner == t.body for owner in owners) for t in truth]


def evaluate_views(world: SimWorld, segmenter: Segmenter, bodies: dict[int, str], vantages: list[str],
                   tolerance_m: float) -> SceneResult:
    """Segment the world from each vantage in turn, as the node does, and compare with pybullet's truth.

    bodies maps each object's body id to its kind (a shape or a SimSNARE category).
    """
    tracker = ObjectTracker(tolerance_m)
    intrinsics = world.config.camera.matrix
    first_ids: dict[int, int] = {}
    same = changed = 0
    views = []
    for index, vantage in enumerate(vantages):
        world.move_camera(world.vantage_pose(vantage))
        frame = world.capture()
        start, cpu_start = time.perf_counter(), time.process_time()
        detections = segmenter.segment(frame.rgb, frame.depth, intrinsics, frame.camera_pose).detections
        ids = tracker.assign([d.anchor for d in detections])
        seconds, cpu_seconds = time.perf_counter() - start, time.process_time() - cpu_start
        truth = visible_truth(frame, intrinsics, list(bodies), segmenter.config.split.min_pixels)
        matches = match_masks([d.mask for d in detections], [t.mask for t in truth])
        iou_of = {t: iou for _, t, iou in matches}
        for d, t, _ in matches:
            body = truth[t].body
            if index == 0:
                first_ids[body] = ids[d]
            elif body in first_ids:
                same += first_ids[body] == ids[d]
                changed += first_ids[body] != ids[d]
        views.append(ViewResult(vantage, len(detections), len(truth), [iou_of.get(t, 0.0) for t in range(len(truth))],
                                [float(np.linalg.norm(detections[d].centroid - truth[t].centroid))
                                 for d, t, _ in matches],
                                list(zip([bodies[t.body] for t in truth],
                                         pieces_of([d.mask for d in detections], truth, frame.segmentation),
                                         strict=True)),
                                seconds, cpu_seconds))
    return SceneResult(views, same, changed)


def place_procedural(world: SimWorld, rng: np.random.Generator, models: list) -> dict[int, str]:
    """SimSNARE procedural objects (ObjectModels) at random, apart, settled; body id -> category."""
    from snare_ros.sim.objects.spawn import spawn_object

    world.clear_scene()
    placed: list[tuple[float, float, float]] = []
    kinds = {}
    while len(placed) < len(models):
        model = models[len(placed)]
        low, high = model.bounds
        radius = float(np.hypot(*(high[:2] - low[:2])) / 2)
        x, y = rng.uniform(AREA_X[0] - 0.04, AREA_X[1] + 0.04), rng.uniform(AREA_Y[0] - 0.06, AREA_Y[1] + 0.06)
        if all(np.hypot(x - px, y - py) >= radius + pr + GAP_M for px, py, pr in placed):
            body = spawn_object(world.client, model, (float(x), float(y)), float(rng.uniform(-np.pi, np.pi)))
            world.objects[f"{model.object_id}_{len(placed)}"] = body
            kinds[body] = model.category
            placed.append((float(x), float(y), radius))
    world.step(120)
    return kinds
