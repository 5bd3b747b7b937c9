"""Camera node: the wrist camera's colour, depth, intrinsics and pose, one stamp per frame."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from snare_ros import qos
from snare_ros.parameters import described
from snare_ros.ros_io import camera_info, numpy_to_image, pose_to_msg
from snare_ros.ros_parameters import ConfigParameters
from snare_ros.sim.camera import CameraSpec
from snare_ros.sim.render_process import RenderProcess
from snare_ros.sim.world import SimWorld

MOTION_POLL_S = 0.01  # the longest a paused camera waits for the arm to stop before it checks again
OPTICAL_FRAME = "wrist_camera_optical_frame"
WORLD_FRAME = "world"


@dataclass(frozen=True)
class CameraConfig:
    rate_hz: float = described(2.0, "Frames per second to render and publish while the arm rests (a frame comes "
                               "as soon as it reaches a vantage point, whatever the rate)", 0.01, 120.0, runtime=True)
    publish_segmentation: bool = described(
        False, "Also publish pybullet's body-id segmentation (ground truth, for evaluation only)")
    stream_while_moving: bool = described(
        False, "Render frames while the arm moves too (for a viewer; slows the simulated arm on a small CPU)",
        runtime=True)
    spec: CameraSpec = field(default_factory=CameraSpec)


class CameraNode(Node):
    """Publishes what the wrist camera of a SimWorld sees; a real robot replaces it with its camera driver."""

    NAME = "camera"
    CONFIGS = (CameraConfig,)

    def __init__(self, world: SimWorld) -> None:
        super().__init__(self.NAME)
        self.world = world
        self.wake = threading.Event()  # a change (a new rate) or close() ends the wait for the next frame
        self.settings = ConfigParameters(self, CameraConfig, on_change=lambda _config, _changed: self.wake.set())
        config = self.settings.value
        self.spec = config.spec
        self.color_pub = self.create_publisher(Image, "wrist_camera/color/image_raw", qos.SENSOR)
        self.depth_pub = self.create_publisher(Image, "wrist_camera/depth/image_raw", qos.SENSOR)
        self.info_pub = self.create_publisher(CameraInfo, "wrist_camera/color/camera_info", qos.SENSOR)
        self.pose_pub = self.create_publisher(PoseStamped, "wrist_camera/pose", qos.SENSOR)
        self.seg_pub = (self.create_publisher(Image, "wrist_camera/segmentation/image_raw", qos.SENSOR)
                        if config.publish_segmentation else None)
        # Frames come from a thread of their own rather than a timer, whose dispatch by the executor came on
        # top of each render (0.74-0.83 of the raw rate), and are rendered in a child process: a render here
        # would hold the GIL for a frame's time, stalling the arm's goals and results and every service.
        self.renderer = RenderProcess()
        self.captured_at = 0.0  # system-clock time of the last frame's capture
        world.stop_listeners.append(self.wake.set)  # a shown motion that ends while the camera waits wakes it
        world.scene_listeners.append(self.prepare_scene)
        self.stopping = False
        self.streamer = threading.Thread(target=self.stream, name="camera", daemon=True)
        self.streamer.start()
        self.get_logger().info(f"publishing {self.spec.width}x{self.spec.height} RGB-D at {config.rate_hz:g} Hz")

    def stream(self) -> None:
        """One frame per period; a late frame starts the next period, without a burst to catch up.

        By default no frames while the arm moves: in the simulator a render takes a core the physics needs,
        the segmenter would spend its own on views nobody asks for, and the first frame after the arm
        stops would queue behind them; it comes as soon as the arm reaches a vantage point, even where the
        camera was waiting out a period the whole motion fit in (after a pre-grasp, a period later). A real
        camera streams on its own hardware regardless (stream_while_moving does so here). A frame that fails
        is logged and the next one is tried: the thread must not die while the node stays up.
        """
        due = time.monotonic()
        while not self.stopping:
            if self.world.moving and not self.settings.value.stream_while_moving:  # the first frame comes once it stops
                due = time.monotonic() + self.period  # or a period after, where its end is not shown
                if not self.prepare_scene():
                    return
                self.world.wait_stopped(MOTION_POLL_S)
                continue
            if self.world.shown_stop_at > self.captured_at:  # the arm reached a vantage after the last frame: show it
                due = time.monotonic()
            if time.monotonic() < due:
                self.wake.wait(due - time.monotonic())
                self.wake.clear()
                due = min(due, time.monotonic() + self.period)  # a shorter period applies at once
                continue
            if not self.guarded(self.publish_frame, "frame not published"):
                return
            due = max(due + self.period, time.monotonic())

    def guarded(self, action: Callable[[], None], failure: str) -> bool:
        """Run action, logging a failure instead of raising it; False once rclpy has shut down."""
        try:
            action()
        except Exception as err:
            if not self.context.ok():  # shut down by a signal before close() stopped this thread
                return False
            self.get_logger().error(f"{failure}: {type(err).__name__}: {err}", throttle_duration_sec=5.0)
        return True

    def prepare_scene(self) -> bool:
        """Build the world's scene in the render process if it lacks it; False once rclpy has shut down.

        Called as a scene loads, before the load returns: the scene's ground truth then goes out once a
        frame can show it (the first look after a new scene waited up to 1 s for the build, which
        in-process rendering never pays); and while the arm moves, for a render process started again."""
        return self.guarded(lambda: self.renderer.prepare(self.world), "scene not built for rendering")

    @property
    def period(self) -> float:
        return 1.0 / self.settings.value.rate_hz

    def close(self) -> None:
        self.stopping = True
        self.wake.set()
        self.streamer.join(timeout=5.0)
        self.world.stop_listeners.remove(self.wake.set)
        self.world.scene_listeners.remove(self.prepare_scene)
        self.renderer.close()

    def publish_frame(self) -> None:
        """The pose goes out as the world is captured, the images once rendered: whoever waits to move the
        camera until a frame is taken (the grounder's next vantage) can go during the render."""
        # Stamped with the moment the world is captured, as a camera stamps the exposure, not the readout.
        self.captured_at = time.time()
        header = Header(frame_id=OPTICAL_FRAME, stamp=self.get_clock().now().to_msg())

        def exposed(camera_pose) -> None:
            self.pose_pub.publish(PoseStamped(header=Header(stamp=header.stamp, frame_id=WORLD_FRAME),
                                              pose=pose_to_msg(camera_pose)))

        frame = self.renderer.capture(self.world, self.spec, exposed)
        self.color_pub.publish(numpy_to_image(frame.rgb, "rgb8", header))
        self.depth_pub.publish(numpy_to_image(frame.depth, "32FC1", header))
        self.info_pub.publish(camera_info(self.spec, header))
        if self.seg_pub is not None:
            self.seg_pub.publish(numpy_to_image(frame.segmentation, "32SC1", header))

