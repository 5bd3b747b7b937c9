"""SimSNARE's views are seen like the robot's: from its range of elevations, with the object off the camera's
axis, rendered in a window that gives the pixels of the full frame, and cropped without a table-coloured rim."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

from snare_ros.crops import square_crop
from snare_ros.dataset.simsnare import render
from snare_ros.dataset.simsnare.render import ELEVATION_RANGE_DEG, ViewCamera, ViewRenderer, turning_sphere
from snare_ros.referent import SECOND_VANTAGES
from snare_ros.sim.geometry import spherical_eye
from snare_ros.sim.objects import build_object
from snare_ros.sim.world import DEFAULT_VANTAGES, WorldConfig

# Where benchmarks/episodes.py puts the two objects, and the centre heights of objects 3 to 24 cm tall.
OBJECT_Y_M = (-0.085, 0.085)
CENTRE_HEIGHTS_M = (0.015, 0.05, 0.12)
CYAN = (0.0, 1.0, 1.0, 1.0)  # no palette colour, nor its mix with the background grey, is cyan


def robot_elevations() -> list[float]:
    """Elevation of the line from the camera to each object's centre, from each vantage the grounder uses."""
    centre = np.array(WorldConfig().workspace_centre)
    out = []
    for name in ("initial", *SECOND_VANTAGES):
        v = DEFAULT_VANTAGES[name]
        eye = spherical_eye(centre, v.azimuth_deg, v.elevation_deg, v.distance)
        for y in OBJECT_Y_M:
            for z in CENTRE_HEIGHTS_M:
                sight = np.array([centre[0], y, z]) - eye
                out.append(math.degrees(math.atan2(-sight[2], math.hypot(sight[0], sight[1]))))
    return out


def cyan_pixels(crop: np.ndarray) -> int:
    r, g, b = (crop[..., k].astype(int) for k in range(3))
    return int(((g - r > 80) & (b - r > 80)).sum())


def test_camera_draw_covers_the_robots_elevations():
    elevations = robot_elevations()
    low, high = ELEVATION_RANGE_DEG
    assert low <= min(elevations) and max(elevations) <= high
    drawn = [ViewCamera.draw(np.random.default_rng(seed)) for seed in range(400)]
    assert min(c.elevation_deg for c in drawn) < min(elevations) + 2
    assert max(c.elevation_deg for c in drawn) > max(elevations) - 2
    assert all(c.aim_offset_m > 0 for c in drawn)
    assert ViewCamera.draw(np.random.default_rng(3)) == ViewCamera.draw(np.random.default_rng(3))


@pytest.mark.parametrize("camera", [ViewCamera(ELEVATION_RANGE_DEG[1], 0.4, 0.11, 90.0),
                                    ViewCamera(ELEVATION_RANGE_DEG[0], 0.4, 0.11, 0.0)])
def test_off_axis_window_gives_the_full_frames_crops(camera):
    model = build_object("box", 5)
    with ViewRenderer(64) as window, ViewRenderer(64, full_frame=True) as full:
        target, radius = turning_sphere(model)
        left, top, width, height = window.window(*camera.eye_and_aim(target), target, radius)
        windowed, framed = window.render(model, camera), full.render(model, camera)
    spec = window.camera
    shift = math.hypot(left + width / 2 - spec.width / 2, top + height / 2 - spec.height / 2)
    assert shift > 40  # the object stands off the camera's axis
    assert 0 <= left and left + width <= spec.width and 0 <= top and top + height <= spec.height
    for a, b in zip(windowed.crops, framed.crops, strict=True):
        assert np.array_equal(a, b)
    assert np.array_equal(windowed.part_pixels, framed.part_pixels)


def test_off_axis_object_leans():
    """A box's vertical edges lean in the crop of an off-axis camera and stand upright on the axis."""
    model = build_object("box", 5)

    def lean(camera: ViewCamera) -> float:
        with ViewRenderer(96) as renderer:
            on = np.linalg.norm(renderer.render(model, camera).crops[0].astype(float) - 128, axis=-1) > 12
        rows = np.nonzero(on.any(axis=1))[0]
        middle = [np.nonzero(on[r])[0].mean() for r in (rows[len(rows) // 4], rows[3 * len(rows) // 4])]
        return abs(middle[1] - middle[0])

    assert lean(ViewCamera(70.0, 0.45, 0.1, 90.0)) > lean(ViewCamera(70.0, 0.45)) + 2


def test_crops_have_no_table_coloured_rim(monkeypatch):
    monkeypatch.setattr(render, "TABLE_RGBA", CYAN)
    model = build_object("mug", 2)
    camera = ViewCamera(60.0, 0.45, 0.08, 45.0)
    with ViewRenderer(96) as renderer:
        assert sum(cyan_pixels(c) for c in renderer.render(model, camera).crops) == 0
        # The check sees a rim where there is one: the crops of a mask dilated by 2 px have it.
        monkeypatch.setattr(render, "square_crop", functools.partial(square_crop, dilate_px=2))
        assert all(cyan_pixels(c) > 0 for c in renderer.render(model, camera).crops)


def test_part_crops_name_the_part_at_each_pixel_square_crop_shows():
    model = build_object("mug", 3)
    with ViewRenderer(96) as renderer:
        views = renderer.render(model, ViewCamera(50.0, 0.45, 0.08, 30.0))
    handle = 1 + next(k for k, part in enumerate(model.parts) if part.role == "handle")
    for crop, parts in zip(views.crops, views.part_crops, strict=True):
        assert parts.shape == crop.shape[:2] and parts.dtype == np.uint8
        assert set(np.unique(parts)) <= set(range(len(model.parts) + 1))
        object_pixels = (crop != square_crop(np.zeros_like(crop), np.zeros(crop.shape[:2], bool), 96)).any(-1)
        assert ((parts > 0) == object_pixels).mean() > 0.97  # all but the silhouette's blended rim
    shown = [(labels == handle - 1).sum() for labels in views.labels]
    assert all(((parts == handle).sum() > 0) == (pixels > 0) for parts, pixels in
               zip(views.part_crops, shown, strict=True) if pixels == 0 or pixels > 30)
