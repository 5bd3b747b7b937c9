"""The simulated Panda as a library: vantage points, unreachable goals, depth against geometry, scenes."""

import numpy as np
import pytest

from snare_ros.sim.geometry import Pose, look_at
from snare_ros.sim.panda import UnreachableError
from snare_ros.sim.scene import Scene, SceneObject
from snare_ros.sim.world import DEFAULT_VANTAGES, SimWorld

BOX = SceneObject("box", 0.5, 0.0, 0.0, "box", (0.06, 0.06, 0.1), (0.9, 0.1, 0.1))
CAN = SceneObject("can", 0.52, 0.12, 0.0, "cylinder", (0.07, 0.07, 0.08), (0.1, 0.3, 0.9))


@pytest.fixture(scope="module")
def shared_world():
    w = SimWorld()
    w.load_scene(Scene((BOX, CAN)))
    yield w
    w.close()


@pytest.fixture
def world(shared_world):
    """The module's world with the arm back at the initial vantage point, whatever the test before did."""
    shared_world.go_home()
    return shared_world


@pytest.mark.parametrize("name", list(DEFAULT_VANTAGES))
def test_each_vantage_is_reached_within_1cm_and_2deg(world, name):
    goal = world.vantage_pose(name)
    result = world.move_camera(goal)
    pos_err, orn_err = world.camera_pose().distance_to(goal)
    assert pos_err < 0.01 and orn_err < 2.0
    assert result.position_error == pytest.approx(pos_err)


def test_unreachable_goal_raises_and_the_arm_stays_usable(world):
    before = world.joints()
    with pytest.raises(UnreachableError, match="inverse kinematics"):
        world.plan_camera_move(look_at((1.8, 0.0, 0.5), (2.5, 0.0, 0.0)))
    np.testing.assert_allclose(world.joints(), before, atol=1e-9)
    world.move_camera(world.vantage_pose("initial"))
    assert world.camera_pose().distance_to(world.vantage_pose("initial"))[0] < 0.01


def test_a_goal_under_the_table_is_refused(world):
    with pytest.raises(UnreachableError, match="clearance"):
        world.plan_camera_move(look_at((0.5, 0.0, 0.005), (0.6, 0.0, 0.0)))
    with pytest.raises(UnreachableError):
        world.plan_hand_move(Pose.of((0.5, 0.3, 0.02), (1.0, 0.0, 0.0, 0.0)))


def test_a_non_finite_goal_is_unreachable_and_the_arm_stays_put(world):
    before = world.joints()
    for position in ((float("nan"), 0.0, 0.3), (0.5, float("inf"), 0.3)):
        with pytest.raises(UnreachableError, match="not a finite pose"):
            world.plan_hand_move(world.pregrasp_pose(position, 0.12))
        with pytest.raises(UnreachableError, match="not a finite pose"):
            world.plan_camera_move(look_at((0.5, 0.0, 0.4), (0.5, 0.0, 0.0)) * Pose.of(position))
    np.testing.assert_allclose(world.joints(), before, atol=1e-9)


def test_depth_at_the_box_top_matches_geometry(world):
    world.move_camera(world.vantage_pose("top"))
    frame = world.capture()
    top_centre = np.array([BOX.x, BOX.y, BOX.size[2]])
    in_camera = frame.camera_pose.inverse().rotation @ (top_centre - frame.camera_pose.position)
    u, v, _ = world.config.camera.matrix @ (in_camera / in_camera[2])
    assert abs(float(frame.depth[int(v), int(u)]) - in_camera[2]) < 0.01
    assert frame.segmentation[int(v), int(u)] == world.objects["box"]


def test_frames_have_the_configured_intrinsics(world):
    frame = world.capture()
    spec = world.config.camera
    assert frame.rgb.shape == (spec.height, spec.width, 3) and frame.rgb.dtype == np.uint8
    assert frame.depth.shape == (spec.height, spec.width) and frame.depth.dtype == np.float32
    valid = frame.depth[np.isfinite(frame.depth)]
    assert valid.min() >= spec.near and valid.max() <= spec.far


def test_scene_load_clear_reset_and_ground_truth():
    w = SimWorld()
    try:
        ids = w.load_scene(Scene((BOX, CAN))).bodies
        truth = {t["name"]: t for t in w.ground_truth()}
        assert set(truth) == {"box", "can"} and truth["box"]["body"] == ids["box"]
        np.testing.assert_allclose(truth["can"]["position"][:2], (CAN.x, CAN.y), atol=0.005)
        assert truth["box"]["position"][2] == pytest.approx(0.05, abs=0.005)
        w.clear_scene()
        assert w.ground_truth() == []
        w.load_scene(Scene((BOX,)))
        w.move_camera(w.vantage_pose("left"))
        w.reset()
        assert [t["name"] for t in w.ground_truth()] == ["box"]
        assert w.camera_pose().distance_to(w.vantage_pose("initial"))[0] < 0.01
    finally:
        w.close()


def test_a_new_scene_never_spawns_inside_the_gripper_after_a_pregrasp():
    w = SimWorld()
    try:
        w.load_scene(Scene((BOX,)))
        w.run_motion(w.plan_hand_move(w.pregrasp_pose((BOX.x, BOX.y, 0.05), 0.12)))
        tall = SceneObject("tall", BOX.x, BOX.y, 0.0, "box", (0.06, 0.06, 0.2), (0.2, 0.8, 0.2))
        w.load_scene(Scene((tall,)))
        assert w.camera_pose().distance_to(w.vantage_pose("initial"))[0] < 0.01
        w.move_camera(w.vantage_pose("left"))
        assert w.camera_pose().distance_to(w.vantage_pose("left"))[0] < 0.01
    finally:
        w.close()


def test_scene_json_round_trip_and_bad_objects(tmp_path):
    scene = Scene((BOX, CAN))
    path = tmp_path / "scene.json"
    path.write_text(scene.to_json())
    assert Scene.load(path) == scene
    with pytest.raises(ValueError, match="unknown shape"):
        SceneObject("x", 0.5, 0.0, shape="torus")
    with pytest.raises(ValueError, match="cannot read scene file"):
        Scene.load(tmp_path / "missing.json")


def test_only_a_shown_motion_end_reaches_the_stop_listeners(world):
    """The camera renders at once where a look waits (a vantage move), not after a pre-grasp or a new scene."""
    heard = []
    world.stop_listeners.append(lambda: heard.append(world.stopped_at))
    try:
        for show_end in (False, True):
            shown_before = world.shown_stop_at
            world.start_motion(world.plan_camera_move(world.vantage_pose("left" if show_end else "right")), show_end)
            while world.moving:
                world.step(50)
            assert (world.shown_stop_at > shown_before) is show_end and len(heard) == int(show_end)
        world.load_scene(world.scene)  # the arm is put home at once: nobody looks at that
        world.step()
        assert len(heard) == 1 and world.stopped_at > heard[0]
    finally:
        world.stop_listeners.clear()
