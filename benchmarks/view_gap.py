"""Robot crops against the dataset's views of the same object: how alike they are, by elevation gap, for the
old camera draw and the new one, paired on the same robot views.

    .venv/bin/python benchmarks/view_gap.py [--episodes 20] [--dataset data/simsnare] [--checkpoint PATH]

Each seeded episode puts a record's two objects on the table as benchmarks/episodes.py does; the robot looks
from the initial vantage and from every second vantage the grounder may choose (segmenter masks and crops, as
the grounder gets them). Each crop's object is the nearest ground-truth object; its elevation and azimuth are
those of the line from the camera to the object's centre. The object's 8 views are rendered on the fly with
each camera, seeded per object: "old" (30-55 degrees, the object centred on the camera's axis, as SimSNARE v1
drew), "new" (render.ViewCamera.draw), and two that copy this robot view's own camera: "robot, centred" (its
elevation and distance, aimed at the object) and "robot" (aimed where the robot's camera aims too, so the
object stands as far off the axis). The robot crop is compared with the view at the nearest of the 8
azimuths: cosine similarity of the grounding model's image features, the IoU of the two silhouettes and the
mean absolute RGB difference. The segmenter's masks are also compared with pybullet's exact ones after each
mask dilation square_crop could apply: the share of the pixels a crop keeps that are not the object (the
table-coloured rim) and the share of the object it misses. The last line of stdout is one JSON object with the
figures.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from snare_ros.constants import NUM_VIEWS
from snare_ros.crops import BACKGROUND_RGB, DILATE_PX, kept_pixels
from snare_ros.dataset.simsnare.generate import object_rng
from snare_ros.dataset.simsnare.render import VIEW_STEP_DEG, ViewCamera, ViewRenderer
from snare_ros.dataset.snare_format import load_records
from snare_ros.models import load_grounding_model
from snare_ros.perception import Segmenter
from snare_ros.referent import SECOND_VANTAGES
from snare_ros.robots.sim_robot import SimRobot
from snare_ros.sim.objects import ObjectModel
from snare_ros.sim.objects.catalogue import load_object
from snare_ros.sim.tabletop import load_tabletop
from snare_ros.sim.world import SimWorld

VANTAGES = ("initial", *SECOND_VANTAGES)
GAP_BINS_DEG = (0.0, 5.0, 15.0, 25.0, 35.0, 90.0)
ROBOT_ELEVATION_BINS_DEG = (0.0, 50.0, 55.0, 65.0, 90.0)
DRAWS = ("old", "new")
CAMERAS = (*DRAWS, "robot, centred", "robot")
# A crop pixel this far (RGB distance) from the background grey is the object's.
SILHOUETTE_THRESHOLD = 12.0
DILATIONS_PX = (0, 1, 2, 3)


@dataclass(frozen=True)
class RobotView:
    """One object in one robot view: its crop, the camera that saw it (as a ViewCamera of the object) and the
    dataset view at the nearest azimuth."""

    object_id: str
    crop: np.ndarray
    camera: ViewCamera
    view: int
    mask_fit: np.ndarray  # per DILATIONS_PX: share kept that is not the object, share of the object missed, IoU


def old_draw(rng: np.random.Generator) -> ViewCamera:
    """SimSNARE v1's camera: 30-55 degrees above the object, aimed at its centre."""
    return ViewCamera(float(rng.uniform(30.0, 55.0)), float(rng.uniform(0.4, 0.55)))


def object_camera(draw: str, object_id: str, seed: int) -> ViewCamera:
    rng = object_rng(seed, object_id, "camera")
    return old_draw(rng) if draw == "old" else ViewCamera.draw(rng)


def robot_camera(eye: np.ndarray, forward: np.ndarray, centre: np.ndarray) -> tuple[ViewCamera, float]:
    """The robot camera at eye looking along forward, as a ViewCamera of the object centred at centre, and the
    camera's azimuth (degrees, world frame) seen from the object."""
    sight = centre - eye
    elevation = math.degrees(math.atan2(-sight[2], math.hypot(sight[0], sight[1])))
    aim = eye + forward * (centre[2] - eye[2]) / forward[2]  # where the optical axis meets the centre's level
    offset = aim[:2] - centre[:2]
    direction = math.degrees(math.atan2(offset[1], offset[0]) - math.atan2(sight[1], sight[0]))
    azimuth = math.degrees(math.atan2(-sight[1], -sight[0]))
    return ViewCamera(elevation, float(np.linalg.norm(sight)), float(np.linalg.norm(offset)), direction % 360), azimuth


def look(world: SimWorld, robot: SimRobot, models: dict[str, ObjectModel]) -> list[RobotView]:
    """The segmented objects of the current view, each matched to the nearest ground-truth object."""
    frame = world.capture()
    spec = world.config.camera
    detections = robot.segmenter.segment(frame.rgb, frame.depth, spec.matrix, frame.camera_pose).detections
    truth = world.ground_truth()
    eye, forward = frame.camera_pose.position, frame.camera_pose.rotation[:, 2]
    views = []
    for d in detections:
        t = min(truth, key=lambda t: np.linalg.norm(np.array(t["position"][:2]) - d.centroid[:2]))
        model = models[t["name"]]
        centre = np.array([*t["position"][:2], float(model.bounds[1][2]) / 2])
        camera, azimuth = robot_camera(eye, forward, centre)
        yaw = math.degrees(2 * math.atan2(t["orientation"][2], t["orientation"][3]))
        view = round(((azimuth - yaw) % 360) / VIEW_STEP_DEG) % NUM_VIEWS
        views.append(RobotView(t["name"], d.crop, camera, view, mask_fit(d.mask, frame.segmentation == t["body"])))
    return views


def mask_fit(mask: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """For each dilation: the share of the pixels square_crop keeps that are not the object's, the share of the
    object's pixels it leaves out, and the IoU of the two."""
    fits = []
    for dilate_px in DILATIONS_PX:
        kept = kept_pixels(mask, dilate_px)
        both, union = (kept & truth).sum(), (kept | truth).sum()
        fits.append([1 - both / max(1, kept.sum()), 1 - both / max(1, truth.sum()), both / max(1, union)])
    return np.array(fits)


def silhouette(crop: np.ndarray) -> np.ndarray:
    return np.linalg.norm(crop.astype(float) - BACKGROUND_RGB, axis=-1) > SILHOUETTE_THRESHOLD


def pixel_measures(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Silhouette IoU and mean absolute RGB difference (0-1) of two crops."""
    sa, sb = silhouette(a), silhouette(b)
    return float((sa & sb).sum() / max(1, (sa | sb).sum())), float(np.abs(a.astype(float) - b).mean() / 255)


def robot_views(args: argparse.Namespace) -> list[RobotView]:
    records = [r for fold in ("train", "val", "test") for r in load_records(args.dataset / f"{fold}.json")
               if len(r.objects) == 2]
    rng = random.Random(args.seed)
    world = SimWorld()
    robot = SimRobot(world, Segmenter(seed=args.seed))
    views = []
    try:
        for record in tqdm([rng.choice(records) for _ in range(args.episodes)], desc="episodes", unit="episode"):
            load_tabletop(world, record.objects, rng, args.dataset)
            models = {o: load_object(args.dataset, o) for o in record.objects}
            for vantage in VANTAGES:
                if robot.move(vantage):
                    views.extend(look(world, robot, models))
    finally:
        world.close()
    return views


def dataset_crops(views: list[RobotView], dataset: Path, seed: int) -> dict[str, list[np.ndarray]]:
    """Per camera, the dataset view each robot view is compared with."""
    crops: dict[str, list[np.ndarray]] = {c: [] for c in CAMERAS}
    drawn: dict[tuple[str, str], list[np.ndarray]] = {}
    with ViewRenderer() as renderer:
        for v in tqdm(views, desc="dataset views", unit="view"):
            model = load_object(dataset, v.object_id)
            for draw in DRAWS:
                if (draw, v.object_id) not in drawn:
                    drawn[draw, v.object_id] = renderer.render(model, object_camera(draw, v.object_id, seed)).crops
                crops[draw].append(drawn[draw, v.object_id][v.view])
            centred = ViewCamera(v.camera.elevation_deg, v.camera.distance)
            crops["robot, centred"].append(renderer.render(model, centred).crops[v.view])
            crops["robot"].append(renderer.render(model, v.camera).crops[v.view])
    return crops


def mean_ci(values: np.ndarray) -> list[float]:
    """Mean and its 95% interval (normal approximation)."""
    half = 1.96 * values.std(ddof=1) / math.sqrt(len(values)) if len(values) > 1 else float("nan")
    return [round(float(v), 4) for v in (values.mean(), values.mean() - half, values.mean() + half)]


def mask_figures(views: list[RobotView]) -> dict[str, dict]:
    fits = np.stack([v.mask_fit for v in views])
    return {str(k): {"not_object_share": round(float(fits[:, i, 0].mean()), 4),
                     "missed_share": round(float(fits[:, i, 1].mean()), 4),
                     "iou_mean": round(float(fits[:, i, 2].mean()), 4),
                     "iou_median": round(float(np.median(fits[:, i, 2])), 4)} for i, k in enumerate(DILATIONS_PX)}


def binned(key: np.ndarray, edges: tuple[float, ...], cosine: np.ndarray, iou: np.ndarray) -> dict[str, dict]:
    """Mean cosine and silhouette IoU of the views whose key falls in each bin."""
    bins = {}
    for low, high in zip(edges, edges[1:], strict=False):
        inside = (key >= low) & (key < high)
        if inside.any():
            bins[f"{low:g}-{high:g}"] = {"n": int(inside.sum()), "cosine": round(float(cosine[inside].mean()), 4),
                                         "silhouette_iou": round(float(iou[inside].mean()), 4)}
    return bins


def compare(camera: str, views: list[RobotView], crops: list[np.ndarray], cosine: np.ndarray,
            seed: int) -> tuple[dict, dict[str, np.ndarray]]:
    """Figures and per-view measures of one camera's dataset views (crops; cosine: their feature similarity to
    the robot crops) against the robot views."""
    iou, diff = np.array([pixel_measures(v.crop, c) for v, c in zip(views, crops, strict=True)]).T
    elevation = np.array([v.camera.elevation_deg for v in views])
    drawn = np.array([object_camera(camera, v.object_id, seed).elevation_deg if camera in DRAWS
                      else v.camera.elevation_deg for v in views])
    figures = {"cosine": mean_ci(cosine), "silhouette_iou": mean_ci(iou), "rgb_difference": mean_ci(diff),
               "mean_gap_deg": round(float(np.abs(elevation - drawn).mean()), 1),
               "by_gap_deg": binned(np.abs(elevation - drawn), GAP_BINS_DEG, cosine, iou),
               "by_robot_elevation_deg": binned(elevation, ROBOT_ELEVATION_BINS_DEG, cosine, iou)}
    return figures, {"cosine": cosine, "silhouette_iou": iou, "rgb_difference": diff}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20, help="number of seeded episodes")
    parser.add_argument("--dataset", type=Path, default=Path("data/simsnare"), help="SimSNARE dataset")
    parser.add_argument("--checkpoint", default=None, help="grounding checkpoint (default: the shipped one)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    start = time.monotonic()
    model = load_grounding_model(args.checkpoint)
    views = robot_views(args)
    crops = dataset_crops(views, args.dataset, args.seed)

    def unit(c: list[np.ndarray]) -> np.ndarray:
        f = model.encode_images(c)
        return f / np.linalg.norm(f, axis=1, keepdims=True)

    robot = unit([v.crop for v in views])
    figures = {"episodes": args.episodes, "dataset": str(args.dataset), "robot_views": len(views),
               "dilate_px": DILATE_PX, "masks_by_dilation_px": mask_figures(views),
               "robot_elevation_deg": [round(float(np.percentile([v.camera.elevation_deg for v in views], q)), 1)
                                       for q in (0, 50, 100)], "cameras": {}, "paired_new_minus_old": {}}
    measures = {}
    print(f"{'camera':16} {'cosine':>22} {'silhouette IoU':>15} {'RGB diff':>9}   cosine by elevation gap (n)")
    for camera in CAMERAS:
        cosine = (robot * unit(crops[camera])).sum(axis=1)
        figures["cameras"][camera], measures[camera] = compare(camera, views, crops[camera], cosine, args.seed)
        f = figures["cameras"][camera]
        by_gap = "  ".join(f"{k}: {b['cosine']:.3f} ({b['n']})" for k, b in f["by_gap_deg"].items())
        print(f"{camera:16} {f['cosine'][0]:.3f} [{f['cosine'][1]:.3f}, {f['cosine'][2]:.3f}] "
              f"{f['silhouette_iou'][0]:15.3f} {f['rgb_difference'][0]:9.3f}   {by_gap}")
    for camera in DRAWS:
        by_elevation = "  ".join(f"{k}: {b['cosine']:.3f} ({b['n']})"
                                 for k, b in figures["cameras"][camera]["by_robot_elevation_deg"].items())
        print(f"{camera:16} cosine by the robot view's elevation (n): {by_elevation}")
    for name in ("cosine", "silhouette_iou", "rgb_difference"):
        figures["paired_new_minus_old"][name] = mean_ci(measures["new"][name] - measures["old"][name])
    for k, fit in figures["masks_by_dilation_px"].items():
        print(f"segmenter masks dilated {k} px: not object {fit['not_object_share']:.4f}, object missed "
              f"{fit['missed_share']:.4f}, IoU mean {fit['iou_mean']:.4f} median {fit['iou_median']:.4f}")
    figures["wall_s"] = round(time.monotonic() - start)
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
