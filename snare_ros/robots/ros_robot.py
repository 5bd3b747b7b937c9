"""The robot over ROS: the arm's action and vantage table, the segmenter's views (what the grounder node drives).

Every wait checks `check(stage)` a few times a second, so that a node stopping (or a goal cancelled) ends the
request at once with the RequestError that check raises.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from geometry_msgs.msg import PoseStamped
from rclpy.action.client import ClientGoalHandle
from rclpy.callback_groups import CallbackGroup
from rclpy.node import Node
from rclpy.task import Future
from rclpy.time import Time
from snare_msgs.action import MoveToVantage
from snare_msgs.msg import SegmentedView, VantageTable

from snare_ros import qos
from snare_ros.action_client import ThreadSafeActionClient
from snare_ros.referent import RequestError, Status
from snare_ros.requests import vantage_table_problems, view_problems
from snare_ros.robots import SeenObject
from snare_ros.ros_io import crop_problem, image_to_numpy, stamp_seconds
from snare_ros.timing import LookTimes, Timings

Check = Callable[[str], None]
ARM_ACTION = "arm/move_to_vantage"
VIEWS = "snare/objects"
EXPOSURES = "wrist_camera/pose"  # the camera pose of each frame, published as the frame is captured
# A request to a just-restarted server can be lost while discovery still matches its services: nothing would
# ever answer it, so a goal or result request unanswered this long is sent again.
RESEND_S = 5.0


@dataclass(frozen=True)
class Departure:
    """A vantage goal the arm has taken (during a look, or at move()), and when it was sent and taken."""

    vantage: str
    handle: ClientGoalHandle
    sent: float
    accepted: float


class RosRobot:
    """The Robot protocol over the arm (arm/move_to_vantage, arm/vantages) and the segmenter (snare/objects).

    It keeps the current request's timings, the view it last looked at (for the debug image), when the arm
    last came to rest and a move set off during a look; start_request() clears them (a move left from a
    request that ended early runs out or is preempted by the next request's first goal).
    """

    def __init__(self, node: Node, group: CallbackGroup, check: Check, view_timeout: float,
                 move_timeout: float) -> None:
        self.node, self.check = node, check
        self.view_timeout, self.move_timeout = view_timeout, move_timeout
        self.views: deque[tuple[SegmentedView, float]] = deque(maxlen=8)  # with when each arrived
        self.seen = threading.Condition()
        self.table: dict[str, float] = {}
        self.captured: Time | None = None  # the stamp of the camera's latest frame
        self.views_topic = node.resolve_topic_name(VIEWS)
        self.subscriptions = [
            node.create_subscription(SegmentedView, VIEWS, self.on_view, qos.SENSOR, callback_group=group),
            node.create_subscription(PoseStamped, EXPOSURES, self.on_exposure, qos.SENSOR, callback_group=group),
            node.create_subscription(VantageTable, "arm/vantages", self.on_table, qos.LATCHED, callback_group=group)]
        self.arm = ThreadSafeActionClient(node, MoveToVantage, ARM_ACTION, callback_group=group)
        self.timings = Timings()
        self.last_view: SegmentedView | None = None
        self.settled: Time | None = None  # when the arm came to rest after the last move
        self.departure: Departure | None = None

    def destroy(self) -> None:
        for subscription in self.subscriptions:
            self.node.destroy_subscription(subscription)
        self.arm.destroy()

    def start_request(self) -> None:
        self.timings, self.last_view, self.settled, self.departure = Timings(), None, None, None

    def on_view(self, msg: SegmentedView, info: dict) -> None:
        problems = view_problems([o.id for o in msg.objects],
                                 [(o.centroid.x, o.centroid.y, o.centroid.z) for o in msg.objects],
                                 [crop_problem(o.crop) for o in msg.objects])
        if problems:
            self.node.get_logger().warning(f"ignoring a view on {self.views_topic}: {'; '.join(problems)}",
                                           throttle_duration_sec=5.0)
            return
        with self.seen:
            self.views.append((msg, info["received_timestamp"] * 1e-9))
            self.seen.notify_all()

    def on_exposure(self, msg: PoseStamped) -> None:
        with self.seen:
            self.captured = Time.from_msg(msg.header.stamp)
            self.seen.notify_all()

    def on_table(self, msg: VantageTable) -> None:
        problems = vantage_table_problems([v.name for v in msg.vantages], [v.azimuth_deg for v in msg.vantages])
        if problems:
            self.node.get_logger().warning(f"ignoring a vantage table (keeping the last good one, "
                                           f"{', '.join(self.table) or 'none'}): {'; '.join(problems)}",
                                           throttle_duration_sec=5.0)
            return
        table = {v.name: v.azimuth_deg for v in msg.vantages}
        if table != self.table:  # the same table again (a latched republish, a flood) is not news
            self.table = table
            self.node.get_logger().info(f"the arm's vantage points: {', '.join(self.table)}")

    def vantages(self) -> dict[str, float]:
        return dict(self.table)

    def move(self, vantage: str) -> bool:
        departure, self.departure = self.departure, None
        if departure is None or departure.vantage != vantage:
            departure = self.depart(vantage)
        outcome = self.wait(departure.handle.get_result_async, self.move_timeout, "the arm's move").result
        self.timings.arm_wait += departure.accepted - departure.sent + outcome.wait_seconds
        self.timings.motion += time.monotonic() - departure.accepted - outcome.wait_seconds
        self.timings.motion_sim_s += outcome.motion_seconds
        self.settled = Time.from_msg(outcome.settled) if outcome.settled.sec else None
        if not outcome.success:
            self.node.get_logger().warning(f"move to {vantage}: {outcome.message}")
        return outcome.success

    def depart(self, vantage: str) -> Departure:
        """Send the arm a vantage goal; once it has taken it."""
        if not self.arm.wait_for_server(timeout_sec=self.view_timeout):
            raise RequestError(Status.ERROR,
                               f"the arm's {self.node.resolve_topic_name(ARM_ACTION)} action server is not up")
        sent = time.monotonic()
        handle = self.wait(lambda: self.arm.send_goal_async(MoveToVantage.Goal(vantage=vantage)),
                           self.move_timeout, "the arm to take the goal")
        return Departure(vantage, handle, sent, time.monotonic())

    def look(self, leave_for: str | None = None) -> list[SeenObject]:
        called = self.node.get_clock().now()
        # A frame captured once the arm came to rest shows this vantage, even one captured before the call.
        after = called if self.settled is None else self.settled
        self.settled = None
        if leave_for is not None:  # a frame once captured is the camera's: the arm may go while it is rendered
            self.wait_for(lambda: self.captured is not None and self.captured > after or self.fresh(after))
            self.departure = self.depart(leave_for)
        view, delivered = self.next_view(after)
        LookTimes(called.nanoseconds * 1e-9, stamp_seconds(view.header.stamp), stamp_seconds(view.frame_published),
                  stamp_seconds(view.frame_received), stamp_seconds(view.segmented), delivered).add_to(self.timings)
        self.last_view = view
        return [SeenObject(o.id, image_to_numpy(o.crop), (o.centroid.x, o.centroid.y, o.centroid.z),
                           (o.box.x_offset, o.box.y_offset, o.box.width, o.box.height),
                           (o.extent.x, o.extent.y, o.height)) for o in view.objects]

    def next_view(self, after: Time) -> tuple[SegmentedView, float]:
        """The first view of a frame captured after `after`, and when it arrived."""
        return self.wait_for(lambda: self.fresh(after))

    def fresh(self, after: Time) -> tuple[SegmentedView, float] | None:
        """The first view received of a frame captured after `after`, and when it arrived (None: none yet)."""
        return next((v for v in self.views if Time.from_msg(v[0].header.stamp) > after), None)

    def wait_for(self, found: Callable[[], object]):
        """found()'s first true value, asked under the lock each time a frame or a view comes; CAMERA_TIMEOUT
        after view_timeout seconds."""
        deadline = time.monotonic() + self.view_timeout
        with self.seen:
            while True:
                value = found()
                if value:
                    return value
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise RequestError(Status.CAMERA_TIMEOUT, f"no segmented view arrived on {self.views_topic} "
                                       f"within {self.view_timeout:g} s")
                self.check("looking")
                self.seen.wait(min(remaining, 0.2))

    def wait(self, request: Callable[[], Future], timeout: float, what: str):
        """The result of the first of request()'s futures to finish, asking again every RESEND_S meanwhile."""
        done = threading.Event()
        futures: list[Future] = []

        def ask() -> None:
            futures.append(request())
            futures[-1].add_done_callback(lambda _f: done.set())

        ask()
        deadline, resend = time.monotonic() + timeout, time.monotonic() + RESEND_S
        while not done.wait(min(0.2, max(0.0, deadline - time.monotonic()))):
            self.check(f"waiting for {what}")
            if time.monotonic() >= deadline:
                raise RequestError(Status.ERROR, f"no answer from {what} within {timeout:g} s")
            if time.monotonic() >= resend:
                ask()
                resend = time.monotonic() + RESEND_S
        return next(f for f in futures if f.done()).result()
