"""Segmenter node: every object on the table in each camera frame, cropped and placed in the world.

Frames are assembled by stamp from the camera topics, queued (oldest dropped when the node falls
behind) and segmented on a worker thread, so that subscriptions never wait for the segmentation.
"""

from __future__ import annotations

import threading
import time

from geometry_msgs.msg import PoseStamped, Vector3
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image, RegionOfInterest
from snare_msgs.msg import SegmentedObject, SegmentedView
from std_srvs.srv import Trigger

from snare_ros import qos
from snare_ros.node_runner import ParameterError, declare, run
from snare_ros.perception import Detection, ObjectTracker, Segmenter, SegmenterConfig
from snare_ros.perception.instances import SplitConfig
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

TOPICS = {
    "color": (Image, "/wrist_camera/color/image_raw"),
    "depth": (Image, "/wrist_camera/depth/image_raw"),
    "info": (CameraInfo, "/wrist_camera/color/camera_info"),
    "pose": (PoseStamped, "/wrist_camera/pose"),
    "segmentation": (Image, "/wrist_camera/segmentation/image_raw"),
}
OUTPUT_TOPIC = "/snare/objects"
WAIT_SECONDS = 0.2


class SegmenterNode(Node):
    """Camera frames in, one SegmentedView per processed frame out; /segmenter/reset forgets the ids."""

    def __init__(self) -> None:
        super().__init__("segmenter")
        self.ground_truth = declare(self, "ground_truth", False,
                                    "Take instances from the sim's segmentation buffer (evaluation only)")
        self.segmenter = Segmenter(self._segmenter_config())
        self.tracker = ObjectTracker(declare(
            self, "association_tolerance_m", 0.04,
            "Largest world distance between an object's anchors (middle of its 3D box's top) in two views "
            "that still counts as the same object", 0.001, 1.0))
        parts = tuple(p for p in TOPICS if self.ground_truth or p != "segmentation")
        self.matcher = StampMatcher(parts, declare(self, "sync_cache_size", 10,
                                                   "Frames kept waiting for their missing parts", 1, 1000))
        self.frames: DropOldestQueue[dict] = DropOldestQueue(declare(
            self, "queue_size", 1, "Complete frames waiting for segmentation; older ones are dropped", 1, 100))
        self.parts_lock = threading.Lock()
        self.tracker_lock = threading.Lock()
        self.reported: set[str] = set()
        self.publisher = self.create_publisher(SegmentedView, OUTPUT_TOPIC, qos.SENSOR)
        for part in parts:
            msg_type, topic = TOPICS[part]
            self.create_subscription(msg_type, topic, lambda msg, info, part=part: self.on_part(part, msg, info),
                                     qos.SENSOR)
        self.create_service(Trigger, "/segmenter/reset", self.handle_reset)
        self.running = True
        self.worker = threading.Thread(target=self.work, name="segmentation", daemon=True)
        self.worker.start()
        self.get_logger().info(f"segmenting {'(ground truth) ' if self.ground_truth else ''}into {OUTPUT_TOPIC}")

    def _segmenter_config(self) -> SegmenterConfig:
        d, s = SegmenterConfig(), SplitConfig()
        try:
            split = SplitConfig(
                depth_jump_m=declare(self, "depth_jump_m", s.depth_jump_m,
                                     "A depth step above this (plus depth_jump_ratio * depth) separates objects",
                                     0.0, 1.0),
                depth_jump_ratio=declare(self, "depth_jump_ratio", s.depth_jump_ratio,
                                         "Depth-proportional part of the depth step that separates objects", 0.0, 1.0),
                chroma_jump=declare(self, "chroma_jump", s.chroma_jump,
                                    "A chromaticity step above this separates objects (1.0: never)", 0.0, 1.0),
                support_m=declare(self, "support_m", s.support_m,
                                  "A colour region whose lowest point is higher above the table (and higher "
                                  "than support_ratio of its top) is part of the object it touches", 0.0, 1.0),
                support_ratio=declare(self, "support_ratio", s.support_ratio,
                                      "See support_m", 0.0, 1.0),
                min_contact_px=declare(self, "min_contact_px", s.min_contact_px,
                                       "Neighbour pixel pairs without a depth jump that join such a region "
                                       "to the region it touches", 1, 1_000_000),
                min_support_overlap=declare(self, "min_support_overlap", s.min_support_overlap,
                                            "Share of such a region's footprint over another region that "
                                            "joins them (the region stands on it)", 0.0, 1.0),
                min_pixels=declare(self, "min_object_pixels", s.min_pixels,
                                   "Smaller instances are dropped as specks", 1, 1_000_000))
            return SegmenterConfig(
                min_depth_m=declare(self, "min_depth_m", d.min_depth_m, "Nearer depth is no return", 0.0, 100.0),
                max_depth_m=declare(self, "max_depth_m", d.max_depth_m, "Farther depth is no return", 0.0, 100.0),
                plane_inlier_m=declare(self, "plane_inlier_m", d.plane_inlier_m,
                                       "Distance from the table plane that still counts as table", 0.0001, 0.1),
                plane_iterations=declare(self, "plane_iterations", d.plane_iterations,
                                         "RANSAC candidate planes per frame", 1, 10000),
                max_table_tilt_deg=declare(self, "max_table_tilt_deg", d.max_table_tilt_deg,
                                           "Planes tilted more than this from level are not the table", 0.0, 90.0),
                min_table_fraction=declare(self, "min_table_fraction", d.min_table_fraction,
                                           "Share of the valid pixels the table must cover to be found", 0.0, 1.0),
                min_height_m=declare(self, "min_height_m", d.min_height_m,
                                     "Lower points above the table are table", 0.0, 1.0),
                max_height_m=declare(self, "max_height_m", d.max_height_m,
                                     "Higher points above the table are ignored (the gripper)", 0.0, 10.0),
                table_margin_m=declare(self, "table_margin_m", d.table_margin_m,
                                       "How far past the visible table edge an object may stand", 0.0, 1.0),
                crop_size=declare(self, "crop_size", d.crop_size, "Side of the square crops, pixels", 8, 4096),
                split=split)
        except ValueError as err:
            raise ParameterError(str(err)) from err

    def on_part(self, part: str, msg, info: dict) -> None:
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        with self.parts_lock:
            discarded = self.matcher.discarded
            frame = self.matcher.add(part, stamp, msg)
            if self.matcher.discarded > discarded:
                missing = sorted(self.matcher.last_missing)
                self.report_once(f"frames discarded incomplete: nothing with their stamp on "
                                 f"{', '.join(TOPICS[p][1] for p in missing)}")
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
        pixel_count=detection.pixel_count,
        truncated=detection.truncated,
    )


def main(argv: list[str] | None = None) -> int:
    return run(lambda: [SegmenterNode()], argv)


if __name__ == "__main__":
    import sys

    sys.exit(main())
