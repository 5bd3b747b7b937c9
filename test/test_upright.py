"""Upright crops: the level camera's homography maps every point where that camera sees it, and a rolled wrist
view of a tall box is cropped standing up, as SimSNARE's renders show it."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from snare_ros.crops import BACKGROUND_RGB
from snare_ros.perception import Segmenter, SegmenterConfig
from snare_ros.perception.upright import level_rotation, upright_homography, upright_view
from snare_ros.sim.camera import render
from snare_ros.sim.geometry import Pose
from snare_ros.sim.scene import Scene, SceneObject
from snare_ros.sim.world import SimWorld

K = np.array([[500.0, 0.0, 320.0], [0.0, 500.0, 240.0], [0.0, 0.0, 1.0]])


def project(pose: Pose, point: np.ndarray) -> np.ndarray:
    camera = pose.rotation.T @ (point - pose.position)
    pixel = K @ camera
    return pixel[:2] / pixel[2]


def test_level_rotation_looks_at_the_target_with_the_world_up_as_up():
    eye, target = np.array([0.2, -0.3, 0.6]), np.array([0.55, 0.1, 0.05])
    axes = level_rotation(eye, target)
    assert axes.T @ axes == pytest.approx(np.eye(3), abs=1e-9)
    assert np.linalg.det(axes) == pytest.approx(1.0)
    assert axes[:, 2] == pytest.approx((target - eye) / np.linalg.norm(target - eye))
    assert axes[2, 0] == pytest.approx(0.0, abs=1e-12)  # the image's rows are level
    assert axes[2, 1] < 0  # and its down points down


def test_homography_maps_each_point_to_where_the_level_camera_sees_it():
    rng = np.random.default_rng(3)
    target = np.array([0.5, 0.0, 0.05])
    for _ in range(20):
        eye = target + rng.uniform([-0.4, -0.4, 0.2], [-0.15, 0.4, 0.6])
        aimed = level_rotation(eye, target + rng.uniform(-0.1, 0.1, 3))
        roll = Rotation.from_euler("z", rng.uniform(-60, 60), degrees=True).as_matrix()
        pose = Pose.of(eye, Rotation.from_matrix(aimed @ roll).as_quat())
        level = Pose.of(eye, Rotation.from_matrix(level_rotation(eye, target)).as_quat())
        homography = upright_homography(K, pose, target)
        for point in target + rng.uniform(-0.1, 0.1, (5, 3)):
            mapped = homography @ np.append(project(pose, point), 1.0)
            assert mapped[:2] / mapped[2] == pytest.approx(project(level, point), abs=1e-6)
        assert project(level, target) == pytest.approx(K[:2, 2])


def test_a_view_straight_down_is_kept_as_it_is():
    down = Pose.of([0.5, 0.0, 0.6], Rotation.from_euler("x", 180, degrees=True).as_quat())
    assert upright_homography(K, down, np.array([0.5, 0.0, 0.0])) is None
    rgb, mask = np.zeros((480, 640, 3), np.uint8), np.zeros((480, 640), bool)
    kept_rgb, kept_mask = upright_view(rgb, mask, K, down, np.array([0.5, 0.0, 0.0]))
    assert kept_rgb is rgb and kept_mask is mask


@pytest.fixture(scope="module")
def world():
    w = SimWorld()
    w.load_scene(Scene((SceneObject("tall", 0.5, 0.0, 0.0, "box", (0.04, 0.04, 0.16), (0.8, 0.1, 0.1)),)))
    yield w
    w.close()


def lean_from_vertical_deg(crop: np.ndarray) -> float:
    """Angle of the object's long axis in the crop (its pixels that are not the background) from the vertical."""
    ys, xs = np.nonzero((crop != BACKGROUND_RGB).any(-1))
    covariance = np.cov(np.stack([xs, ys]).astype(float))
    axis = np.linalg.eigh(covariance)[1][:, -1]
    return float(np.degrees(np.arccos(abs(axis[1]))))


@pytest.mark.parametrize("roll_deg", [-45.0, 35.0])
def test_a_rolled_wrist_view_of_a_tall_box_is_cropped_standing_up(world, roll_deg):
    eye, target = np.array([0.2, 0.0, 0.45]), np.array([0.5, 0.0, 0.08])
    rolled = level_rotation(eye, target) @ Rotation.from_euler("z", roll_deg, degrees=True).as_matrix()
    frame = render(world.client, world.config.camera, Pose.of(eye, Rotation.from_matrix(rolled).as_quat()))
    leans = {}
    for upright in (False, True):
        segmenter = Segmenter(SegmenterConfig(upright_crops=upright))
        (detection,) = segmenter.segment(frame.rgb, frame.depth, world.config.camera.matrix, frame.camera_pose,
                                         frame.segmentation).detections
        leans[upright] = lean_from_vertical_deg(detection.crop)
    assert leans[False] > abs(roll_deg) - 10
    assert leans[True] < 5
