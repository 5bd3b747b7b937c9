"""Camera node: the wrist camera's colour, depth, intrinsics and pose, one stamp per frame."""

from __future__ import annotations

import threading
import time

from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from snare_ros import qos
from snare_ros.node_runner import ParameterError, declare
from snare_ros.ros_io import camera_info, numpy_to_image, pose_to_msg
from snare_ros.sim.camera import CameraSpec
from snare_ros.sim.world import SimWorld

MOTION_POLL_S = 0.01  # how often a paused camera checks whether the arm has stopped
OPTICAL_FRAME = "wrist_camera_optical_frame"
WORLD_FRAME = "world"


class CameraNode(Node):
    """Publishes what the wrist camera of a SimWorld sees; a real robot replaces it with its camera driver."""

    def __init__(self, world: SimWorld) -> None:
        super().__init__("camera")
        self.world = world
        rate = declare(self, "rate_hz", 5.0, "Frames per second to render and publish", 0.01, 120.0)
        default = world.config.camera
        try:
            self.spec = CameraSpec(
                width=declare(self, "width", default.width, "Image width in pixels", 1, 4096),
                height=declare(self, "height", default.height, "Image height in pixels", 1, 4096),
                vertical_fov_deg=declare(self, "vertical_fov_deg", default.vertical_fov_deg,
                                         "Vertical field of view, degrees", 1.0, 170.0),
                near=declare(self, "near", default.near, "Nearest valid depth, metres", 0.001, 10.0),
                far=declare(self, "far", default.far, "Farthest valid depth, metres (NaN beyond)", 0.01, 100.0))
        except ValueError as err:
            raise ParameterError(str(err)) from err
        self.publish_segmentation = declare(
            self, "publish_segmentation", False,
            "Also publish pybullet's body-id segmentation (ground truth, for evaluation only)")
        self.stream_while_moving = declare(
            self, "stream_while_moving", False,
            "Render frames while the arm moves too (for a viewer; slows the simulated arm on a small CPU)")
        self.color_pub = self.create_publisher(Image, "/wrist_camera/color/image_raw", qos.SENSOR)
        self.depth_pub = self.create_publisher(Image, "/wrist_camera/depth/image_raw", qos.SENSOR)
        self.info_pub = self.create_publisher(CameraInfo, "/wrist_camera/color/camera_info", qos.SENSOR)
        self.pose_pub = self.create_publisher(PoseStamped, "/wrist_camera/pose", qos.SENSOR)
        self.seg_pub = (self.create_publisher(Image, "/wrist_camera/segmentation/image_raw", qos.SENSOR)
                        if self.publish_segmentation else None)
        # Frames come from a thread of their own rather than a timer: a render holds the GIL for most of a
        # frame period, and an executor's dispatch of each timer call came on top (0.74-0.83 of the raw rate).
        self.period = 1.0 / rate
        self.stopping = False
        self.wake = threading.Event()  # a new rate or close() ends the wait for the next frame
        self.streamer = threading.Thread(target=self.stream, name="camera", daemon=True)
        self.streamer.start()
        self.add_on_set_parameters_callback(self.on_parameters)
        self.get_logger().info(f"publishing {self.spec.width}x{self.spec.height} RGB-D at {rate:g} Hz")

    def on_parameters(self, params) -> SetParametersResult:
        """rate_hz and stream_while_moving change at run time; the image format is fixed at start-up."""
        for param in params:
            if param.name == "rate_hz":
                self.period = 1.0 / param.value
                self.wake.set()
            elif param.name == "stream_while_moving":
                self.stream_while_moving = param.value
            elif param.name != "use_sim_time":
                return SetParametersResult(successful=False, reason=f"{param.name} is read at start-up only")
        return SetParametersResult(successful=True)

    def stream(self) -> None:
        """One frame per period; a late frame starts the next period, without a burst to catch up.

        By default no frames while the arm moves: in the simulator a render takes the physics its CPU (one
        GIL), the segmenter would spend its own on views nobody asks for, and the first frame after the arm
        stops would queue behind them; it comes as soon as the arm stops. A real camera streams on its own
        hardware regardless (stream_while_moving does so here). A frame that fails is logged and the next
        one is tried: the thread must not die while the node stays up.
        """
        due = time.monotonic()
        while not self.stopping:
            if self.world.moving and not self.stream_while_moving:  # the first frame comes once it stops
                due = time.monotonic()
                self.wake.wait(MOTION_POLL_S)
            elif time.monotonic() < due:
                self.wake.wait(due - time.monotonic())
            else:
                try:
                    self.publish_frame()
                except Exception as err:
                    if not self.context.ok():  # shut down by a signal before close() stopped this thread
                        return
                    self.get_logger().error(f"frame not published: {type(err).__name__}: {err}",
                                            throttle_duration_sec=5.0)
                due = max(due + self.period, time.monotonic())
                continue
            self.wake.clear()
            due = min(due, time.monotonic() + self.period)  # a shorter period applies at once

    def close(self) -> None:
        self.stopping = True
        self.wake.set()
        self.streamer.join(timeout=5.0)

    def publish_frame(self) -> None:
        # Stamped with the moment the world is captured, as a camera stamps the exposure, not the readout.
        header = Header(frame_id=OPTICAL_FRAME, stamp=self.get_clock().now().to_msg())
        frame = self.world.capture(self.spec)
        pose = PoseStamped(header=Header(stamp=header.stamp, frame_id=WORLD_FRAME),
                           pose=pose_to_msg(frame.camera_pose))
        self.color_pub.publish(numpy_to_image(frame.rgb, "rgb8", header))
        self.depth_pub.publish(numpy_to_image(frame.depth, "32FC1", header))
        self.info_pub.publish(camera_info(self.spec, header))
        self.pose_pub.publish(pose)
        if self.seg_pub is not None:
            self.seg_pub.publish(numpy_to_image(frame.segmentation, "32SC1", header))


def main(argv: list[str] | None = None) -> int:
    """Standalone: the camera on a private SimWorld (the `sim` executable shares one world)."""
    from snare_ros.sim_node import run_with_world

    return run_with_world([CameraNode], argv)


if __name__ == "__main__":
    import sys

    sys.exit(main())
