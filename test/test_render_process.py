"""Frames rendered in a child process: the same pixels as a render in the sim's own process."""

import numpy as np
import pybullet as p
import pytest

from snare_ros.sim.camera import CameraSpec
from snare_ros.sim.render_process import RenderProcess, snapshot
from snare_ros.sim.scene import Scene, SceneObject
from snare_ros.sim.world import SimWorld

BOX = SceneObject("box", 0.5, 0.0, 0.3, "box", (0.06, 0.06, 0.1), (0.9, 0.1, 0.1))
CAN = SceneObject("can", 0.52, 0.12, 0.0, "cylinder", (0.07, 0.07, 0.08), (0.1, 0.3, 0.9))
BALL = SceneObject("ball", 0.45, -0.1, 0.0, "sphere", (0.06, 0.06, 0.06), (0.2, 0.8, 0.2))
SPEC = CameraSpec(width=160, height=120)


@pytest.fixture(scope="module")
def world():
    w = SimWorld()
    yield w
    w.close()


@pytest.fixture(scope="module")
def renderer():
    r = RenderProcess()
    yield r
    r.close()


def assert_same_frame(world: SimWorld, renderer: RenderProcess) -> None:
    here, there = world.capture(SPEC), renderer.capture(world, SPEC)
    np.testing.assert_array_equal(there.rgb, here.rgb)
    np.testing.assert_array_equal(np.isnan(there.depth), np.isnan(here.depth))
    np.testing.assert_allclose(there.depth, here.depth, equal_nan=True, atol=1e-6)
    np.testing.assert_array_equal(there.segmentation, here.segmentation)  # the sim's body ids, not the child's
    assert there.camera_pose.distance_to(here.camera_pose) == pytest.approx((0.0, 0.0), abs=1e-9)


def test_a_snapshot_holds_every_joint_the_panda_can_move(world):
    robot, client = world.panda.body, world.client
    movable = {j for j in range(p.getNumJoints(robot, physicsClientId=client))
               if p.getJointInfo(robot, j, physicsClientId=client)[2] != p.JOINT_FIXED}
    assert set(snapshot(world).joints) == movable


def test_the_world_may_move_once_a_frame_is_exposed(world, renderer):
    world.load_scene(Scene((BOX, CAN)))
    before = world.capture(SPEC)
    exposed = []

    def move_during_the_render(pose) -> None:
        exposed.append(pose)
        world.move_camera(world.vantage_pose("far_left"))

    frame = renderer.capture(world, SPEC, move_during_the_render)
    assert exposed[0].distance_to(frame.camera_pose) == pytest.approx((0.0, 0.0), abs=1e-9)
    assert world.camera_pose().distance_to(frame.camera_pose)[0] > 0.1
    np.testing.assert_array_equal(frame.rgb, before.rgb)


def test_frames_match_across_scenes_and_arm_moves(world, renderer):
    assert_same_frame(world, renderer)  # a clear table
    world.load_scene(Scene((BOX, CAN)))
    assert_same_frame(world, renderer)
    world.move_camera(world.vantage_pose("left"))
    world.step(60)  # objects settle a little further on the physics clock
    assert_same_frame(world, renderer)
    world.load_scene(Scene((BALL, BOX)))  # new bodies, ids reused in another order
    frame = renderer.capture(world, SPEC)
    assert set(np.unique(frame.segmentation)) <= {-1, world.table, world.panda.body, *world.objects.values()}
    assert_same_frame(world, renderer)


def test_a_render_process_that_died_is_started_again(world, renderer):
    world.load_scene(Scene((CAN,)))
    renderer.capture(world, SPEC)
    renderer.child.kill()
    renderer.child.wait()
    world.move_camera(world.vantage_pose("left"))
    assert_same_frame(world, renderer)



def test_a_scene_prepared_ahead_renders_without_being_sent_again(world, renderer):
    world.load_scene(Scene((BALL, CAN)))
    renderer.prepare(world)
    assert renderer.sent_version == world.scene_version
    renderer.prepare(world)  # nothing new: no request to the child
    frame = renderer.capture(world, SPEC)
    assert set(np.unique(frame.segmentation)) >= {world.objects["ball"], world.objects["can"]}
    assert_same_frame(world, renderer)


def test_the_camera_node_builds_a_new_scene_in_its_render_process_before_the_load_returns(ros):
    """The sim publishes a scene's ground truth after its load: the first look then waits for no build."""
    from snare_ros.camera_node import CameraNode

    world = SimWorld()
    camera = CameraNode(world)
    try:
        for scene in (Scene((BOX, CAN)), Scene((BALL,))):
            world.load_scene(scene)
            assert camera.renderer.sent_version == world.scene_version
    finally:
        camera.close()
        camera.destroy_node()
        world.close()
