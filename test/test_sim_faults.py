"""Hostile input to the sim executable (sim, camera, arm) and the segmenter in real processes: bad scenes
and bad parameters are refused with the reason, the table stays as it was, and no node exits."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest
from geometry_msgs.msg import Point
from rclpy.action import ActionClient
from sensor_msgs.msg import Image
from snare_msgs.action import MoveToVantage
from snare_msgs.msg import GroundingResult, VantageTable
from std_msgs.msg import String
from std_srvs.srv import Trigger

from snare_ros import qos
from snare_ros.launcher import ProcessGroup, config_dir, node_env
from snare_ros.probe import Probe
from snare_ros.ros_io import image_to_numpy, msg_to_pose, pose_to_msg
from snare_ros.sim.geometry import look_at, spherical_eye
from snare_ros.sim.scene import Scene, SceneObject
from snare_ros.sim.world import Vantage, WorldConfig

pytestmark = pytest.mark.integration

DEPTH = "/wrist_camera/depth/image_raw"
TRUTH = "/sim/ground_truth"
VANTAGES = "/arm/vantages"
TWO_BLOCKS = str(config_dir() / "scenes" / "two_blocks.json")
BALL = SceneObject("ball", 0.4, 0.0, shape="sphere", size=(0.05,) * 3)
MUG = SceneObject("mug", 0.6, 0.0, dataset_id="mug_0000")


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    """A scene directory the sim is allowed to read, with scenes it must refuse, and a scene outside it."""
    root = tmp_path_factory.mktemp("scenes")
    allowed, outside = root / "allowed", root / "outside"
    allowed.mkdir(), outside.mkdir()
    (allowed / "missing_dataset.json").write_text(Scene((BALL, MUG), "/nonexistent/simsnare").to_json())
    (allowed / "no_dataset_dir.json").write_text(Scene((BALL, MUG)).to_json())
    (allowed / "overlapping.json").write_text(Scene((BALL, SceneObject("box", 0.41, 0.0))).to_json())
    (allowed / "touching.json").write_text(Scene((BALL, SceneObject("box", 0.455, 0.0))).to_json())
    (outside / "ball.json").write_text(Scene((BALL,)).to_json())
    (allowed / "loop_a.json").symlink_to(allowed / "loop_b.json")
    (allowed / "loop_b.json").symlink_to(allowed / "loop_a.json")
    return allowed, outside


@pytest.fixture(scope="module")
def sim(ros, scenes, tmp_path_factory):
    """One sim process (sim, camera and arm nodes) for every run-time case."""
    with ProcessGroup(tmp_path_factory.mktemp("logs")) as group:
        process = group.start("sim", {"scene_file": TWO_BLOCKS, "scene_dirs": [str(scenes[0]), str(config_dir())],
                                      "rate_hz": 5.0, "real_time_factor": 4.0}).process
        probe = Probe("sim_faults")
        probe.subscribe(Image, DEPTH, qos.SENSOR)
        probe.subscribe(String, TRUTH, qos.LATCHED)
        probe.subscribe(VantageTable, VANTAGES, qos.LATCHED)
        probe.moves = ActionClient(probe.node, MoveToVantage, "/arm/move_to_vantage")
        probe.reset = probe.node.create_client(Trigger, "/sim/reset")
        probe.spin_until(lambda: len(probe.inbox[DEPTH]) >= 2 and probe.inbox[TRUTH], 120, "frames and ground truth")
        probe.process, probe.log = process, group.processes[0].log
        yield probe
        probe.close()
        assert process.poll() is None, "the sim exited during the tests"


def refused(probe: Probe, node: str, name: str, value, reason: str) -> None:
    with pytest.raises(ValueError, match=re.escape(reason)):
        probe.set_parameters(node, **{name: value})


def new_depth_frame(probe: Probe) -> np.ndarray:
    count = len(probe.inbox[DEPTH])
    probe.spin_until(lambda: len(probe.inbox[DEPTH]) > count + 1, 30, "two new depth frames")
    return image_to_numpy(probe.inbox[DEPTH][-1])


def truth_names(probe: Probe) -> list[str]:
    return [o["name"] for o in json.loads(probe.inbox[TRUTH][-1].data)["objects"]]


def move(probe: Probe, vantage: str = "", camera_pose=None) -> MoveToVantage.Result:
    assert probe.moves.wait_for_server(timeout_sec=10)
    goal = MoveToVantage.Goal(vantage=vantage) if camera_pose is None else MoveToVantage.Goal(camera_pose=camera_pose)
    handle = probe.wait_future(probe.moves.send_goal_async(goal), 10, "acceptance")
    return probe.wait_future(handle.get_result_async(), 60, f"the move to {vantage or 'a pose'}").result


def test_a_scene_whose_dataset_is_missing_is_refused_and_the_sim_keeps_running(sim, scenes):
    refused(sim, "sim", "scene_file", str(scenes[0] / "missing_dataset.json"),
            "dataset_dir /nonexistent/simsnare has no objects.json (object 'mug')")
    assert sim.process.poll() is None
    new_depth_frame(sim)


def test_a_refused_scene_leaves_the_table_and_its_ground_truth_as_they_were(sim, scenes):
    for scene, reason in (("no_dataset_dir.json", "the scene no dataset_dir"),
                          ("overlapping.json", "objects 'ball' and 'box' overlap by")):
        before = new_depth_frame(sim)
        refused(sim, "sim", "scene_file", str(scenes[0] / scene), reason)
        moved = np.abs(np.nan_to_num(new_depth_frame(sim) - before, nan=1.0)) > 0.005
        assert moved.mean() < 0.001, f"{moved.mean():.1%} of the depth image changed after refusing {scene}"
    assert truth_names(sim) == ["red_box", "blue_can"]
    count = len(sim.inbox[TRUTH])
    assert sim.wait_future(sim.reset.call_async(Trigger.Request()), 30, "the reset").success
    sim.spin_until(lambda: len(sim.inbox[TRUTH]) > count, 10, "the ground truth after the reset")
    assert truth_names(sim) == ["red_box", "blue_can"]


def test_a_touching_scene_loads_with_a_warning_in_the_log(sim, scenes):
    count = len(sim.inbox[TRUTH])
    sim.set_parameters("sim", scene_file=str(scenes[0] / "touching.json"))
    try:
        sim.spin_until(lambda: len(sim.inbox[TRUTH]) > count, 30, "the touching scene's ground truth")
        assert truth_names(sim) == ["ball", "box"]
        assert "objects 'ball' and 'box' are 0.5 cm apart; the segmenter may see" in sim.log.read_text()
    finally:
        sim.set_parameters("sim", scene_file=TWO_BLOCKS)


def test_scene_files_outside_the_scene_directories_or_unreadable_are_refused(sim, scenes):
    for path in (scenes[1] / "ball.json", scenes[0] / ".." / "outside" / "ball.json", "/etc/passwd"):
        refused(sim, "sim", "scene_file", str(path), "is outside the scene directories")
    refused(sim, "sim", "scene_file", str(scenes[0] / "loop_a.json"), "Symlink loop")
    refused(sim, "sim", "scene_file", str(scenes[0] / ("a" * 5000)), "File name too long")
    assert sim.process.poll() is None


BAD_RUN_TIME_PARAMETERS = [
    ("sim", "real_time_factor", -1.0, "out of range"),
    ("sim", "real_time_factor", 1000.0, "out of range"),
    ("sim", "real_time_factor", float("nan"), "out of range"),
    ("sim", "real_time_factor", "fast", "type"),
    ("sim", "scene_file", 5, "type"),
    ("sim", "scene_file", "/nonexistent.json", "outside the scene directories"),
    ("sim", "scene_dirs", ["/"], "read-only"),
    ("sim", "gravity", 0.0, "undeclared parameter"),
    ("sim", "use_sim_time", True, "use_sim_time needs a /clock"),
    ("camera", "use_sim_time", True, "use_sim_time needs a /clock"),
    ("arm", "use_sim_time", True, "use_sim_time needs a /clock"),
    ("camera", "rate_hz", 0.0, "out of range"),
    ("camera", "rate_hz", float("inf"), "out of range"),
    ("camera", "rate_hz", 5, "type"),
    ("camera", "width", 320, "read-only"),
    ("camera", "far", 0.01, "read-only"),
    ("camera", "publish_segmentation", True, "read-only"),
    ("arm", "vantages.left", [120.0, 50.0], "three finite numbers"),
    ("arm", "vantages.left", [120.0, float("nan"), 0.45], "three finite numbers"),
    ("arm", "vantages.left", [120.0, 50.0, 0.0], "distance 0.0 is outside"),
    ("arm", "vantages.left", [120.0, 120.0, 0.45], "elevation 120.0 is outside"),
    ("arm", "vantages.left", ["a", "b", "c"], "type"),
    ("arm", "vantages.left", 5.0, "type"),
    ("arm", "vantages.nowhere", [0.0, 50.0, 0.45], "undeclared parameter"),
    ("arm", "initial_vantage", "left", "read-only"),
    ("arm", "pregrasp_height", 5.0, "out of range"),
    ("arm", "motion_timeout", 0.0, "out of range"),
    ("arm", "pregrasp", "yes", "type"),
]


def test_bad_run_time_parameters_are_refused_and_every_node_keeps_working(sim):
    for node, name, value, reason in BAD_RUN_TIME_PARAMETERS:
        refused(sim, node, name, value, reason)
    assert sim.process.poll() is None
    new_depth_frame(sim)
    assert camera_at(move(sim, "left"), WorldConfig().vantages["left"])


def test_non_finite_positions_from_a_peer_are_refused_and_the_arm_keeps_working(sim):
    nan = float("nan")
    referents = sim.node.create_publisher(GroundingResult, "/snare/referent", qos.RESULTS)
    sim.spin_until(lambda: referents.get_subscription_count() > 0, 10, "the arm's referent subscription")
    referents.publish(GroundingResult(status=GroundingResult.STATUS_OK, chosen_id=1,
                                      chosen_position=Point(x=nan, y=0.0, z=0.1)))
    far = pose_to_msg(look_at((0.5, 0.0, 0.4), (0.5, 0.0, 0.0)))
    far.position.x = nan
    aborted = move(sim, camera_pose=far)
    assert not aborted.success and "not a finite pose" in aborted.message
    assert camera_at(move(sim, "initial"), WorldConfig().vantages["initial"])
    assert sim.process.poll() is None


def test_a_changed_vantage_applies_to_the_next_move_and_the_arm_publishes_its_table(sim):
    count = len(sim.inbox[VANTAGES])
    sim.set_parameters("arm", **{"vantages.left": [110.0, 60.0, 0.45]})
    try:
        result = move(sim, "left")
        sim.spin_until(lambda: len(sim.inbox[VANTAGES]) > count, 10, "the changed vantage table")
        table = {v.name: (v.azimuth_deg, v.elevation_deg, v.distance) for v in sim.inbox[VANTAGES][-1].vantages}
    finally:
        sim.set_parameters("arm", **{"vantages.left": [120.0, 50.0, 0.45]})
    assert result.success and camera_at(result, Vantage(110.0, 60.0, 0.45))
    assert table["left"] == (110.0, 60.0, 0.45) and table["right"] == (-120.0, 50.0, 0.45)


def camera_at(result: MoveToVantage.Result, vantage: Vantage) -> bool:
    centre = WorldConfig().workspace_centre
    goal = look_at(spherical_eye(centre, vantage.azimuth_deg, vantage.elevation_deg, vantage.distance), centre)
    position_error, orientation_error = msg_to_pose(result.camera_pose).distance_to(goal)
    return position_error < 0.01 and orientation_error < 2.0


def test_bad_segmenter_parameters_are_refused_and_it_keeps_running(ros, tmp_path):
    with ProcessGroup(tmp_path) as group:
        process = group.start("segmenter").process
        probe = Probe("segmenter_faults")
        try:
            probe.set_parameters("segmenter", timeout=120.0, association_tolerance_m=0.04)  # up and answering
            for name, value, reason in [("association_tolerance_m", 5.0, "out of range"),
                                        ("association_tolerance_m", "far", "type"),
                                        ("queue_size", 0, "read-only"),
                                        ("ground_truth", True, "read-only"),
                                        ("chroma_jump", 0.5, "read-only"),  # start-up only, as all thresholds
                                        ("threshold", 0.5, "undeclared parameter")]:
                refused(probe, "segmenter", name, value, reason)
            assert process.poll() is None
        finally:
            probe.close()


def test_a_start_up_scene_whose_dataset_is_missing_exits_2_with_one_line(scenes):
    done = subprocess.run([sys.executable, "-m", "snare_ros.executables", "sim", "--ros-args",
                           "-p", f"scene_dirs:=[{scenes[0]}]",
                           "-p", f"scene_file:={scenes[0] / 'missing_dataset.json'}"],
                          env=node_env(), capture_output=True, text=True, timeout=60)
    assert done.returncode == 2, done.stderr
    assert "error: parameter 'scene_file': dataset_dir /nonexistent/simsnare has no objects.json" in done.stderr
    assert "Traceback" not in done.stderr
