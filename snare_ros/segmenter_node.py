"""Segmenter node: every object on the table in each camera frame, cropped and placed in the world.

Frames are assembled by stamp from the camera topics, queued (oldest dropped when the node falls
behind) and segmented on a worker thread, so that subscriptions never wait for the segmentation.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

from geometry_msgs.msg import PoseStamped, Vector3
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image, RegionOfInterest
from snare_msgs.msg import SegmentedObject, SegmentedView
from std_srvs.srv import Trigger

from snare_ros import qos
from snare_ros.node_runner import run
from snare_ros.parameters import described
from snare_ros.perception import Detection, ObjectTracker, Segmenter, SegmenterConfig
from snare_ros.perception.sync import DropOldestQueue, StampMatcher
from snare_ros.ros_io import (
    box_mask,
    image_to_numpy,
    intrinsics_from_info,
    msg_to_pose,
    numpy_to_image,
    point,
    to_stamp,
)
from snare_ros.ros_parameters import ConfigParameters, declare_config

TOPICS = {
    "color": (Image, "wrist_camera/color/image_raw"),
    "depth": (Image, "wrist_camera/depth/image_raw"),
    "info": (CameraInfo, "wrist_camera/color/camera_info"),
    "pose": (PoseStamped, "wrist_camera/pose"),
    "segmentation": (Image, "wrist_camera/segmentation/image_raw"),
}
OUTPUT_TOPIC = "snare/objects"
WAIT_SECONDS = 0.2


@dataclass(frozen=True)
class SegmenterNodeConfig:
    """The node's own settings; the segmentation's are SegmenterConfig's."""

    ground_truth: bool = described(False, "Take instances from the sim's segmentation buffer (evaluation only)")
    association_tolerance_m: float = described(
        0.04, "Largest world distance between an object's anchors (middle of its 3D box's top) in two views "
        "that still counts as the same object", 0.001, 1.0, runtime=True)
    sync_cache_size: int = described(10, "Frames kept waiting for their missing parts", 1, 1000)
    queue_size: int = described(1, "Complete frames waiting for segmentation; older ones are dropped", 1, 100)


class SegmenterNode(Node):
    """Camera frames in, one SegmentedView per processed frame out; /segmenter/reset forgets the ids."""

    NAME = "segmenter"
    CONFIGS = (SegmenterNodeConfig, SegmenterConfig)

    def __init__(self) -> None:
        super().__init__(self.NAME)
        self.tracker_lock = threading.Lock()
        self.settings = ConfigParameters(self, SegmenterNodeConfig, on_change=self.on_change)
        config = self.settings.value
        self.ground_truth = config.ground_truth
        self.segmenter = Segmenter(declare_config(self, SegmenterConfig))
        self.tracker = ObjectTracker(config.association_tolerance_m)
        parts = tuple(p for p in TOPICS if self.ground_truth or p != "segmentation")
        self.matcher = StampMatcher(parts, config.sync_cache_size)
        self.frames: DropOldestQueue[dict] = DropOldestQueue(config.queue_size)
        self.parts_lock = threading.Lock()
        self.reported: set[str] = set()
        self.publisher = self.create_publisher(SegmentedView, OUTPUT_TOPIC, qos.SENSOR)
        self.topic_names = {}  # part -> its topic as resolved in this node's namespace, for warnings
        for part in parts:
            msg_type, topic = TOPICS[part]
            self.topic_names[part] = self.create_subscription(
                msg_type, topic, lambda msg, info, part=part: self.on_part(part, msg, info), qos.SENSOR).topic_name
        self.create_service(Trigger, "~/reset", self.handle_reset)
        self.running = True
        self.worker = threading.Thread(target=self.work, name="segmentation", daemon=True)
        self.worker.start()
        mode = "(ground truth) " if self.ground_truth else ""
        self.get_logger().info(f"segmenting {mode}into {self.publisher.topic_name}")

    def on_change(self, config: SegmenterNodeConfig, _changed: set[str]) -> None:
        with self.tracker_lock:
            self.tracker.tolerance_m = config.association_tolerance_m

    def on_part(self, part: str, msg, info: dict) -> None:
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        with self.parts_lock:
            discarded = self.matcher.discarded
            frame = self.matcher.add(part, stamp, msg)
            if self.matcher.discarded > discarded:
                missing = sorted(self.matcher.last_missing)
                self.report_once(f"frames discarded incomplete: nothing with their stamp on "
                                 f"{', '.join(self.topic_names[p] for p in missing)}")
        if frame is not None:
            # For the timing breakdown: when the camera had published all of the frame, when it was all here.
            frame["times"] = (info["source_timestamp"] * 1e-9, time.time())
            self.frames.put(frame)

    def work(self) -> None:
        while self.running:
            frame = self.frames.get(WAIT_SECONDS)
            if frame is None:
                continue
            try:
                view = self.segment(frame)
            except ValueError as err:
                self.report_once(f"skipping frame: {err}")
                continue
            self.publisher.publish(view)

    def segment(self, frame: dict) -> SegmentedView:
        """The view message of one frame; ValueError with the reason when the frame is unusable."""
        if frame["color"].encoding != "rgb8" or frame["depth"].encoding != "32FC1":
            raise ValueError(f"need rgb8 colour and 32FC1 depth, got {frame['color'].encoding} and "
                             f"{frame['depth'].encoding}")
        rgb = image_to_numpy(frame["color"])
        depth = image_to_numpy(frame["depth"])
        info = frame["info"]
        if (info.width, info.height) != (rgb.shape[1], rgb.shape[0]):
            raise ValueError(f"camera info is for {info.width}x{info.height} but the colour image is "
                             f"{rgb.shape[1]}x{rgb.shape[0]}")
        body_ids = image_to_numpy(frame["segmentation"]) if self.ground_truth else None
        result = self.segmenter.segment(rgb, depth, intrinsics_from_info(info),
                                        msg_to_pose(frame["pose"].pose), body_ids)
        if result.table is None:
            self.report_once("no table plane in view: publishing no objects")
        with self.tracker_lock:
            ids = self.tracker.assign([d.anchor for d in result.detections])
        header = frame["color"].header
        published, received = frame["times"]
        return SegmentedView(header=header, camera_pose=frame["pose"].pose,
                             objects=[object_msg(i, d, header) for i, d in zip(ids, result.detections, strict=True)],
                             frame_published=to_stamp(published), frame_received=to_stamp(received),
                             segmented=to_stamp(time.time()))

    def report_once(self, problem: str) -> None:
        """Warn about a problem the first time it happens: a bad stream would otherwise flood the log."""
        if problem not in self.reported:
            self.reported.add(problem)
            self.get_logger().warning(f"{problem} (reported once)")

    def handle_reset(self, _request, response: Trigger.Response) -> Trigger.Response:
        with self.tracker_lock:
            forgotten = len(self.tracker.tracks)
            self.tracker.reset()
        response.success, response.message = True, f"forgot {forgotten} objects; ids start again at 1"
        self.get_logger().info(response.message)
        return response

    def close(self) -> None:
        self.running = False
        self.worker.join(timeout=5.0)


def object_msg(object_id: int, detection: Detection, header) -> SegmentedObject:
    x, y, width, height = detection.box
    return SegmentedObject(
        id=object_id,
        box=RegionOfInterest(x_offset=x, y_offset=y, width=width, height=height),
        mask=box_mask(detection.mask, detection.box, header),
        crop=numpy_to_image(detection.crop, "rgb8", header),
        centroid=point(detection.centroid),
        extent=Vector3(x=float(detection.extent[0]), y=float(detection.extent[1]), z=float(detection.extent[2])),
        height=detection.height,
        pixel_count=detection.pixel_count,
        truncated=detection.truncated,
    )


def main(argv: list[str] | None = None) -> int:
    return run(lambda: [SegmenterNode()], argv)

