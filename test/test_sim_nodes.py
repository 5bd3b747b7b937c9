"""The sim executable in a real process: camera topics, the vantage-point action, bad parameters."""

import subprocess
import sys

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.action import ActionClient
from sensor_msgs.msg import CameraInfo, Image, JointState
from snare_msgs.action import MoveToVantage
from snare_msgs.msg import GroundingResult, VantageTable

from snare_ros import qos
from snare_ros.launcher import ProcessGroup, config_dir, node_env
from snare_ros.probe import Probe
from snare_ros.ros_io import image_to_numpy, intrinsics_from_info, msg_to_pose, pose_to_msg
from snare_ros.sim.geometry import look_at, spherical_eye
from snare_ros.sim.world import DEFAULT_VANTAGES, WorldConfig

pytestmark = pytest.mark.integration

TOPICS = {"/wrist_camera/color/image_raw": Image, "/wrist_camera/depth/image_raw": Image,
          "/wrist_camera/color/camera_info": CameraInfo, "/wrist_camera/pose": PoseStamped}
RED_BOX_TOP = np.array([0.5, -0.08, 0.12])
JOINTS = "/joint_states"


@pytest.fixture(scope="module")
def probe(ros, tmp_path_factory):
    with ProcessGroup(tmp_path_factory.mktemp("logs")) as group:
        group.start("sim", {"scene_file": str(config_dir() / "scenes" / "two_blocks.json"),
                            "real_time_factor": 4.0, "rate_hz": 5.0})
        p = Probe()
        for topic, msg_type in TOPICS.items():
            p.subscribe(msg_type, topic, qos.SENSOR)
        p.subscribe(VantageTable, "/arm/vantages", qos.LATCHED)
        p.subscribe(JointState, JOINTS, qos.RESULTS)  # deep: the test reads a whole move's states
        p.moves = ActionClient(p.node, MoveToVantage, "/arm/move_to_vantage")
        p.spin_until(lambda: all(len(p.inbox[t]) >= 3 for t in TOPICS), 60, "three frames on every camera topic")
        yield p
        p.close()


def move(probe, vantage="", camera_pose=None):
    assert probe.moves.wait_for_server(timeout_sec=10)
    goal = MoveToVantage.Goal(vantage=vantage)
    if camera_pose is not None:
        goal.camera_pose = pose_to_msg(camera_pose)
    handle = probe.wait_future(probe.moves.send_goal_async(goal), 10, "goal acceptance")
    return probe.wait_future(handle.get_result_async(), 60, f"the move to {vantage or 'a pose'}")


def test_colour_depth_info_and_pose_share_stamps(probe):
    stamps = [{(m.header.stamp.sec, m.header.stamp.nanosec) for m in probe.inbox[t]} for t in TOPICS]
    assert len(set.intersection(*stamps)) >= 2
    info = probe.inbox["/wrist_camera/color/camera_info"][-1]
    assert (info.width, info.height) == (640, 480)
    assert probe.inbox["/wrist_camera/color/image_raw"][-1].encoding == "rgb8"
    assert probe.inbox["/wrist_camera/depth/image_raw"][-1].encoding == "32FC1"


def test_depth_at_a_known_object_matches_geometry(probe):
    result = move(probe, "top")
    assert result.status == 4 and result.result.success  # GoalStatus.STATUS_SUCCEEDED
    n = len(probe.inbox["/wrist_camera/pose"])
    probe.spin_until(lambda: len(probe.inbox["/wrist_camera/pose"]) > n + 2, 30, "frames after the move")
    by_stamp = [{(m.header.stamp.sec, m.header.stamp.nanosec): m for m in probe.inbox[t]} for t in TOPICS]
    stamp = max(set.intersection(*(set(d) for d in by_stamp)))  # the newest frame with all four messages
    _, depth_msg, info, pose_msg = (d[stamp] for d in by_stamp)
    pose = msg_to_pose(pose_msg.pose)
    in_camera = pose.rotation.T @ (RED_BOX_TOP - pose.position)
    u, v, _ = intrinsics_from_info(info) @ (in_camera / in_camera[2])
    depth = image_to_numpy(depth_msg)
    assert abs(float(depth[int(v), int(u)]) - in_camera[2]) < 0.01


@pytest.mark.parametrize("name", list(DEFAULT_VANTAGES))
def test_the_arm_reaches_each_named_vantage(probe, name):
    response = move(probe, name)
    assert response.result.success, response.result.message
    centre = WorldConfig().workspace_centre
    v = DEFAULT_VANTAGES[name]
    goal = look_at(spherical_eye(centre, v.azimuth_deg, v.elevation_deg, v.distance), centre)
    pos_err, orn_err = msg_to_pose(response.result.camera_pose).distance_to(goal)
    assert pos_err < 0.01 and orn_err < 2.0


def test_the_arm_publishes_its_vantage_table(probe):
    probe.spin_until(lambda: probe.inbox["/arm/vantages"], 10, "the latched vantage table")
    table = probe.inbox["/arm/vantages"][-1]
    assert {v.name: (v.azimuth_deg, v.elevation_deg, v.distance) for v in table.vantages} == {
        name: (v.azimuth_deg, v.elevation_deg, v.distance) for name, v in DEFAULT_VANTAGES.items()}


def test_unreachable_goals_abort_with_a_message_and_the_arm_stays_usable(probe):
    far = move(probe, camera_pose=look_at((1.9, 0.0, 0.4), (2.5, 0.0, 0.0)))
    assert far.status == 6 and not far.result.success  # GoalStatus.STATUS_ABORTED
    assert "inverse kinematics" in far.result.message
    unknown = move(probe, "behind_the_moon")
    assert unknown.status == 6 and "unknown vantage point" in unknown.result.message
    assert move(probe, "initial").result.success


def nanoseconds(msg) -> int:
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def frames_during(probe, motion) -> int:
    """Colour frames stamped while the arm moved in motion(): between the first and the last joint state
    (stamped by the sim process, as the frames are) that differs from the one before, whenever the test
    process reads them."""
    states = probe.inbox[JOINTS]
    start = len(states)
    motion()
    probe.spin_until(lambda: len(states) > start + 3 and np.allclose(states[-1].position, states[-2].position),
                     10, "the joint states after the move")
    moving = [nanoseconds(b) for a, b in zip(states[start:], states[start + 1:], strict=False)
              if not np.allclose(a.position, b.position, atol=1e-4)]
    assert moving and moving[-1] - moving[0] > 1e9, "the move was too short to see whether frames pause"
    return sum(moving[0] < nanoseconds(m) < moving[-1] for m in probe.inbox["/wrist_camera/color/image_raw"])


def frames_during_a_move(probe, vantage: str) -> int:
    return frames_during(probe, lambda: move(probe, vantage).result.success or pytest.fail(f"no move to {vantage}"))


def test_frames_pause_while_the_arm_moves_unless_asked_to_stream(probe):
    probe.set_parameters("sim", real_time_factor=0.5)  # far_left to far_right is about 1 s of motion at 1
    try:
        assert frames_during_a_move(probe, "far_left") == 0
        probe.set_parameters("camera", stream_while_moving=True)
        assert frames_during_a_move(probe, "far_right") >= 2
    finally:
        probe.set_parameters("camera", stream_while_moving=False)
        probe.set_parameters("sim", real_time_factor=4.0)


def test_the_first_frame_after_a_move_comes_as_the_arm_stops_whatever_the_camera_period(probe):
    """A move shorter than the frame period used to wait for the period's end: a look waited up to a period."""
    probe.set_parameters("camera", rate_hz=0.2)
    try:
        for vantage in ("left", "initial"):
            result = move(probe, vantage).result
            assert result.success, result.message
            settled = result.settled.sec * 10**9 + result.settled.nanosec
            probe.spin_until(lambda at=settled: nanoseconds(probe.inbox["/wrist_camera/color/image_raw"][-1]) > at,
                             2.0, "a frame captured after the arm came to rest, well within the 5 s period")
    finally:
        probe.set_parameters("camera", rate_hz=5.0)


def test_a_vantage_goal_takes_over_a_pre_grasp_without_the_arm_resting_between(probe):
    """A rest would render and segment a frame that no look asks for."""
    referent = probe.node.create_publisher(GroundingResult, "/snare/referent", qos.RESULTS)
    answer = GroundingResult(status=GroundingResult.STATUS_OK, chosen_id=1)
    answer.chosen_position.x, answer.chosen_position.y, answer.chosen_position.z = RED_BOX_TOP.tolist()
    states = probe.inbox[JOINTS]

    def pregrasp_then_vantage() -> None:
        referent.publish(answer)
        start = len(states)
        probe.spin_until(lambda: len(states) > start + 2 and not np.allclose(states[-1].position,
                                                                             states[-2].position),
                         10, "the pre-grasp under way")
        result = move(probe, "initial")
        assert result.result.success and result.result.wait_seconds < 0.5, result.result.message

    assert move(probe, "far_left").result.success
    probe.spin_until(lambda: referent.get_subscription_count() > 0, 10, "the arm's referent subscription")
    probe.set_parameters("sim", real_time_factor=0.5)
    try:
        assert frames_during(probe, pregrasp_then_vantage) == 0
    finally:
        probe.set_parameters("sim", real_time_factor=4.0)
        probe.node.destroy_publisher(referent)


@pytest.mark.parametrize("executable,arg,message", [
    ("camera", "rate_hz:=-2.0", "rate_hz"),
    ("camera", "width:=0", "width"),
    ("camera", "height:=0", "height"),
    ("arm", "initial_vantage:=nowhere", "unknown vantage point 'nowhere'"),
    ("arm", "vantages.left:=[120.0,50.0]", "vantages.left: needs [azimuth_deg"),
    ("camera", "near:=5.0", "need 0 < near < far"),
    ("sim", "scene_file:=/etc/passwd", "parameter 'scene_file': scene file /etc/passwd is outside"),
    ("sim", "use_sim_time:=true", "parameter 'use_sim_time': use_sim_time needs a /clock"),
])
def test_bad_parameters_give_a_clear_error_not_a_traceback(executable, arg, message):
    done = subprocess.run([sys.executable, "-m", "snare_ros.executables", executable, "--ros-args", "-p", arg],
                          env=node_env(), capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert message in done.stderr and "Traceback" not in done.stderr
