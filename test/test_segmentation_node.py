"""The segmenter in a real process: against the sim executable, and against frames this test publishes."""

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.action import ActionClient
from sensor_msgs.msg import CameraInfo, Image
from snare_msgs.action import MoveToVantage
from snare_msgs.msg import SegmentedView
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from snare_ros import qos
from snare_ros.launcher import ProcessGroup, config_dir, node_env
from snare_ros.probe import Probe
from snare_ros.ros_io import camera_info, full_mask, image_to_numpy, numpy_to_image, pose_to_msg
from snare_ros.sim.objects.categories import build_object
from snare_ros.sim.scene import Scene, SceneObject
from snare_ros.sim.world import SimWorld

pytestmark = pytest.mark.integration  # node processes against frames and the sim

SCENE_FILE = config_dir() / "scenes" / "two_blocks.json"
OBJECTS = "/snare/objects"


def views_after(probe, count: int, what: str, timeout: float = 60) -> list[SegmentedView]:
    box = probe.inbox[OBJECTS]
    start = len(box)
    probe.spin_until(lambda: len(box) >= start + count, timeout, what)
    return box[start:]


def object_positions() -> dict[str, np.ndarray]:
    return {o.name: np.array([o.x, o.y]) for o in Scene.load(SCENE_FILE).objects}


def ids_by_object(view: SegmentedView) -> dict[str, int]:
    """Each scene object's id in view: the object whose centroid is nearest (and within 4 cm)."""
    found = {}
    for name, xy in object_positions().items():
        nearest = min(view.objects, key=lambda o: np.hypot(o.centroid.x - xy[0], o.centroid.y - xy[1]))
        assert np.hypot(nearest.centroid.x - xy[0], nearest.centroid.y - xy[1]) < 0.04
        found[name] = nearest.id
    return found


@pytest.fixture(scope="class")
def probe(ros, tmp_path_factory):
    with ProcessGroup(tmp_path_factory.mktemp("logs")) as group:
        group.start("sim", {"scene_file": str(SCENE_FILE), "real_time_factor": 4.0, "rate_hz": 5.0})
        group.start("segmenter")
        p = Probe()
        p.subscribe(SegmentedView, OBJECTS, qos.RESULTS)
        p.subscribe(PoseStamped, "/wrist_camera/pose", qos.RESULTS)  # deep: the test reads old poses
        p.moves = ActionClient(p.node, MoveToVantage, "/arm/move_to_vantage")
        p.reset = p.node.create_client(Trigger, "/segmenter/reset")
        views_after(p, 2, "two segmented views")
        yield p
        p.close()


@pytest.fixture(scope="class")
def rig(ros, tmp_path_factory):
    """The segmenter alone, fed by frames this test publishes."""
    with ProcessGroup(tmp_path_factory.mktemp("logs")) as group:
        node = group.start("segmenter")
        p = Probe("frame_source")
        p.subscribe(SegmentedView, OBJECTS, qos.RESULTS)
        p.publishers = {name: p.node.create_publisher(msg_type, topic, qos.SENSOR) for name, (msg_type, topic) in {
            "color": (Image, "/wrist_camera/color/image_raw"), "depth": (Image, "/wrist_camera/depth/image_raw"),
            "info": (CameraInfo, "/wrist_camera/color/camera_info"), "pose": (PoseStamped, "/wrist_camera/pose"),
        }.items()}
        p.spin_until(lambda: all(pub.get_subscription_count() > 0 for pub in p.publishers.values()), 60,
                     "the segmenter's subscriptions")
        p.log = node.log
        world = SimWorld()
        world.move_camera(world.vantage_pose("initial"))
        p.world, p.frame = world, world.capture()
        yield p
        world.close()
        p.close()

class TestAgainstTheSim:
    def test_views_carry_each_object_with_mask_crop_and_world_box(self, probe):
        view = probe.inbox[OBJECTS][-1]
        assert sorted(o.id for o in view.objects) == [1, 2]
        assert ids_by_object(view)
        for obj in view.objects:
            assert (obj.mask.width, obj.mask.height, obj.mask.encoding) == (obj.box.width, obj.box.height, "mono8")
            mask = full_mask(obj, (480, 640))
            assert int(mask.sum()) == obj.pixel_count
            ys, xs = np.nonzero(mask)
            assert (obj.box.x_offset, obj.box.y_offset) == (xs.min(), ys.min())
            assert (obj.box.width, obj.box.height) == (xs.max() - xs.min() + 1, ys.max() - ys.min() + 1)
            assert (obj.crop.width, obj.crop.height, obj.crop.encoding) == (224, 224, "rgb8")
            assert not obj.truncated
        tall = max(view.objects, key=lambda o: o.extent.z)
        assert tall.extent.z == pytest.approx(0.12, abs=0.01)  # the red box
        assert tall.height == pytest.approx(0.12, abs=0.01)

    def test_each_view_has_its_frame_stamp_and_camera_pose(self, probe):
        def stamps(topic):
            return {(m.header.stamp.sec, m.header.stamp.nanosec): m for m in probe.inbox[topic]}

        probe.spin_until(lambda: stamps(OBJECTS).keys() & stamps("/wrist_camera/pose").keys(), 30,
                         "a view whose frame's camera pose arrived too")
        poses = stamps("/wrist_camera/pose")
        matched = [v for key, v in stamps(OBJECTS).items() if key in poses]
        for view in matched:
            assert view.header.frame_id == "wrist_camera_optical_frame"
            assert view.camera_pose == poses[(view.header.stamp.sec, view.header.stamp.nanosec)].pose

    def test_ids_survive_moving_the_camera(self, probe):
        before = ids_by_object(probe.inbox[OBJECTS][-1])
        assert probe.moves.wait_for_server(timeout_sec=10)
        handle = probe.wait_future(probe.moves.send_goal_async(MoveToVantage.Goal(vantage="left")), 10, "acceptance")
        result = probe.wait_future(handle.get_result_async(), 60, "the move")
        assert result.result.success, result.result.message
        moved = result.result.camera_pose.position
        views = views_after(probe, 3, "views after the move")
        last = views[-1]
        assert np.hypot(last.camera_pose.position.x - moved.x, last.camera_pose.position.y - moved.y) < 0.01
        assert ids_by_object(last) == before

    def test_reset_forgets_the_objects(self, probe):
        assert probe.reset.wait_for_service(timeout_sec=10)
        response = probe.wait_future(probe.reset.call_async(Trigger.Request()), 10, "the reset")
        assert response.success and response.message.startswith("forgot 2 objects")
        assert sorted(o.id for o in views_after(probe, 1, "a view after the reset")[-1].objects) == [1, 2]


def multi_coloured_scene(folder: Path) -> Path:
    """A scene file with a spatula and a kettle whose parts differ in colour, as a one-file SimSNARE dataset."""
    objects, placed = {}, []
    for category, y in (("spatula", -0.08), ("kettle", 0.08)):
        model = next(m for m in (build_object(category, seed) for seed in range(100))
                     if len({p.color for p in m.parts}) > 1)
        objects[model.object_id] = {"category": category, "seed": model.seed}
        placed.append(SceneObject(category, 0.5, y, 0.4, dataset_id=model.object_id))
    (folder / "objects.json").write_text(json.dumps(objects))
    path = folder / "multi_coloured.json"
    path.write_text(Scene(tuple(placed), str(folder)).to_json())
    return path


def test_multi_coloured_objects_come_back_as_one_candidate_each(ros, tmp_path):
    scene_file = multi_coloured_scene(tmp_path)
    with ProcessGroup(tmp_path / "logs") as group:
        group.start("sim", {"scene_file": str(scene_file), "scene_dirs": [str(tmp_path)], "rate_hz": 5.0})
        group.start("segmenter")
        p = Probe()
        p.subscribe(SegmentedView, OBJECTS, qos.RESULTS)
        view = views_after(p, 2, "two segmented views of the spatula and the kettle")[-1]
        p.close()
    positions = [np.array([o.x, o.y]) for o in Scene.load(scene_file).objects]
    assert len(view.objects) == 2, [(o.centroid.x, o.centroid.y, o.pixel_count) for o in view.objects]
    for obj in view.objects:
        assert min(np.hypot(obj.centroid.x - xy[0], obj.centroid.y - xy[1]) for xy in positions) < 0.05


class TestGroundTruthMode:
    def test_masks_are_the_sims_body_masks(self, ros, tmp_path_factory):
        with ProcessGroup(tmp_path_factory.mktemp("logs")) as group:
            group.start("sim", {"scene_file": str(SCENE_FILE), "rate_hz": 5.0, "publish_segmentation": True})
            group.start("segmenter", {"ground_truth": True})
            p = Probe()
            p.subscribe(SegmentedView, OBJECTS, qos.RESULTS)
            segmentations = p.subscribe(Image, "/wrist_camera/segmentation/image_raw", qos.RESULTS)
            views_after(p, 2, "two ground-truth views")

            def matching():
                return [(v, m) for v in p.inbox[OBJECTS] for m in segmentations if m.header.stamp == v.header.stamp]

            p.spin_until(lambda: matching(), 30, "a view whose segmentation image arrived too")
            view, segmentation = matching()[-1]
            body_ids = image_to_numpy(segmentation)
            p.close()
        assert len(view.objects) == 2
        for obj in view.objects:
            mask = full_mask(obj, body_ids.shape)
            bodies = np.unique(body_ids[mask])
            assert len(bodies) == 1 and (mask == (body_ids == bodies[0])).all()


class TestBadInput:
    """Frames published by this test: the segmenter runs alone."""

    def publish(self, rig, rgb=None, depth=None, info=None, pose=True) -> Header:
        header = Header(frame_id="wrist_camera_optical_frame")
        header.stamp = rig.node.get_clock().now().to_msg()
        rig.publishers["color"].publish(numpy_to_image(rig.frame.rgb if rgb is None else rgb, "rgb8", header))
        depth_msg = depth if isinstance(depth, Image) else numpy_to_image(
            rig.frame.depth if depth is None else depth, "32FC1", header)
        depth_msg.header = header
        rig.publishers["depth"].publish(depth_msg)
        if info is not None:
            info.header = header
        rig.publishers["info"].publish(info or camera_info(rig.world.config.camera, header))
        if pose:
            rig.publishers["pose"].publish(PoseStamped(header=Header(stamp=header.stamp, frame_id="world"),
                                                       pose=pose_to_msg(rig.frame.camera_pose)))
        return header

    def wait_for_view_of(self, rig, header: Header, timeout: float = 30) -> SegmentedView:
        box = rig.inbox[OBJECTS]
        rig.spin_until(lambda: any(v.header.stamp == header.stamp for v in box), timeout, "the view of a good frame")
        return next(v for v in box if v.header.stamp == header.stamp)

    def test_an_empty_table_gives_a_view_with_no_objects(self, rig):
        view = self.wait_for_view_of(rig, self.publish(rig))
        assert list(view.objects) == []

    def test_nan_zero_and_far_depth_still_give_a_view(self, rig):
        depth = rig.frame.depth.copy()
        depth[:100], depth[100:200], depth[200:240] = np.nan, 0.0, 1e6
        assert list(self.wait_for_view_of(rig, self.publish(rig, depth=depth)).objects) == []

    @pytest.mark.parametrize(("kind", "reason"), [
        ("depth_size", "depth image is (320, 240) but colour is (640, 480)"),
        ("depth_encoding", "need rgb8 colour and 32FC1 depth, got rgb8 and 16UC1"),
        ("info_size", "camera info is for 320x240 but the colour image is 640x480"),
    ])
    def test_a_mismatched_frame_is_logged_once_and_skipped(self, rig, kind, reason):
        info = None
        depth = rig.frame.depth
        if kind == "depth_size":
            depth = depth[::2, ::2]
        elif kind == "depth_encoding":
            depth = Image(height=480, width=640, encoding="16UC1", step=1280, data=bytes(640 * 480 * 2))
        else:
            info = camera_info(rig.world.config.camera)
            info.width, info.height = 320, 240
        bad = [self.publish(rig, depth=depth, info=info)]
        rig.spin_until(lambda: reason in rig.log.read_text(), 30, "the reason in the log")
        bad.append(self.publish(rig, depth=depth, info=info))
        settled = time.monotonic() + 0.5
        rig.spin_until(lambda: time.monotonic() > settled, 5, "the second bad frame")
        good = self.wait_for_view_of(rig, self.publish(rig))  # the node is still there
        assert good.objects == []
        assert not {(h.stamp.sec, h.stamp.nanosec) for h in bad} & {
            (v.header.stamp.sec, v.header.stamp.nanosec) for v in rig.inbox[OBJECTS]}
        assert rig.log.read_text().count(reason) == 1

    def test_frames_missing_a_part_are_reported_once_with_the_topic(self, rig):
        incomplete = [self.publish(rig, pose=False) for _ in range(3)]
        complete = self.wait_for_view_of(rig, self.publish(rig))  # discards the older, incomplete frames
        assert complete.objects == []
        assert not {(h.stamp.sec, h.stamp.nanosec) for h in incomplete} & {
            (v.header.stamp.sec, v.header.stamp.nanosec) for v in rig.inbox[OBJECTS]}
        warning = "frames discarded incomplete: nothing with their stamp on /wrist_camera/pose"
        rig.spin_until(lambda: warning in rig.log.read_text(), 30, "the warning")
        assert rig.log.read_text().count(warning) == 1

    def test_frames_faster_than_processing_drop_the_oldest(self, rig):
        already = len(rig.inbox[OBJECTS])
        headers = []
        for _ in range(12):
            headers.append(self.publish(rig))
            time.sleep(0.005)
        self.wait_for_view_of(rig, headers[-1])
        settled = time.monotonic() + 1.0
        rig.spin_until(lambda: time.monotonic() > settled, 5, "stragglers")
        published = {(v.header.stamp.sec, v.header.stamp.nanosec) for v in rig.inbox[OBJECTS][already:]}
        assert len(published) < len(headers)


@pytest.mark.parametrize(("arg", "name"), [("association_tolerance_m:=-1.0", "association_tolerance_m"),
                                           ("crop_size:=0", "crop_size")])
def test_bad_parameters_give_a_clear_error_not_a_traceback(arg, name):
    done = subprocess.run([sys.executable, "-m", "snare_ros.executables", "segmenter", "--ros-args", "-p", arg],
                          env=node_env(), capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert name in done.stderr and "Traceback" not in done.stderr
