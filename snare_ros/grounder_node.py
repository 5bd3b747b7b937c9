"""Grounder node: a referring expression in, the chosen object out, after a second look.

Expressions are queued and answered one at a time, in arrival order, each with exactly one
GroundingResult. The ROS callbacks only hand messages over; a worker thread runs the library's
ReferentSelector against this node's view of the robot (the arm's action, the segmenter's views).
"""

from __future__ import annotations

import queue
import threading
import time
from collections import deque

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rcl_interfaces.srv import GetParameters
from rclpy.action import ActionClient
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.time import Time
from sensor_msgs.msg import Image
from snare_msgs.action import MoveToVantage
from snare_msgs.msg import GroundingResult, SegmentedView
from std_msgs.msg import Header, String

from snare_ros import qos
from snare_ros.crops import DEFAULT_CROP_SIZE
from snare_ros.node_runner import ParameterError, declare, run
from snare_ros.referent import (
    POLICIES,
    Answer,
    ReferentSelector,
    RequestError,
    SeenObject,
    SelectorConfig,
    Status,
    debug_image,
)
from snare_ros.ros_io import image_to_numpy, numpy_to_image, point, stamp_seconds
from snare_ros.timing import LookTimes, Timings

SECOND_VANTAGES = ["left_high", "right_high", "left", "right", "far_left", "far_right"]


class GrounderNode(Node):
    def __init__(self) -> None:
        super().__init__("grounder")
        checkpoint = declare(self, "checkpoint", "", "Model checkpoint (empty: the shipped offline model)")
        head = declare(self, "model", "lagor", "Grounding head: zero-shot, match or lagor")
        policy = declare(self, "view_policy", "fixed", f"How the next vantage is chosen: {', '.join(POLICIES)}")
        self.view_timeout = declare(self, "view_timeout", 10.0, "Longest wait for a segmented view, s", 0.1, 300.0)
        self.move_timeout = declare(self, "move_timeout", 60.0, "Longest wait for an arm move, s", 1.0, 600.0)
        settings = dict(
            num_views=declare(self, "num_views", 2, "Most views of the candidates per answer", 1, 8),
            policy=policy,
            initial_vantage=declare(self, "initial_vantage", "initial", "Vantage of the first look"),
            fixed_vantage=declare(self, "fixed_vantage", "left_high", "The fixed policy's second vantage"),
            second_vantages=tuple(declare(self, "second_vantages", SECOND_VANTAGES,
                                          "Vantages the random and next-best-view policies choose from")),
            confidence_threshold=declare(self, "confidence_threshold", 0.6,
                                         "Below this probability the answer says it is unsure", 0.0, 1.0),
            stop_confidence=declare(self, "stop_confidence", 0.9,
                                    "next-best-view answers without moving once this confident", 0.0, 1.0),
            max_expression_chars=declare(self, "max_expression_chars", 1000, "Longer expressions are cut",
                                         1, 100000))
        seed = declare(self, "seed", 0, "Seed of the random view policy", 0, 2**31 - 1)
        if policy not in POLICIES:
            raise ParameterError(f"view_policy must be one of {', '.join(POLICIES)}, got {policy!r}")
        self.settings, self.seed = settings, seed
        self.add_on_set_parameters_callback(self.on_parameters)
        self.model = self.load_model(checkpoint, head)
        self.selector: ReferentSelector | None = None
        group = ReentrantCallbackGroup()
        self.views: deque[tuple[SegmentedView, float]] = deque(maxlen=8)  # with when each arrived
        self.colours: deque[Image] = deque(maxlen=8)
        self.seen = threading.Condition()
        self.create_subscription(SegmentedView, "/snare/objects", self.on_view, qos.RESULTS, callback_group=group)
        self.create_subscription(Image, "/wrist_camera/color/image_raw", lambda msg: self.colours.append(msg),
                                 qos.SENSOR, callback_group=group)
        # Its own mutually exclusive group: expressions are queued one at a time, in arrival order.
        self.create_subscription(String, "/snare/expression", self.on_expression, qos.RESULTS,
                                 callback_group=MutuallyExclusiveCallbackGroup())
        self.result_pub = self.create_publisher(GroundingResult, "/snare/referent", qos.RESULTS)
        self.debug_pub = self.create_publisher(Image, "/snare/debug_image", qos.SENSOR)
        self.arm = ActionClient(self, MoveToVantage, "/arm/move_to_vantage", callback_group=group)
        self.arm_params = self.create_client(GetParameters, "/arm/get_parameters", callback_group=group)
        self.requests: queue.Queue[tuple[int, str] | None] = queue.Queue()
        self.received = 0
        self.last_view: SegmentedView | None = None
        self.timings = Timings()  # the current request's, besides the model's (in its Answer)
        self.settled: Time | None = None  # when the arm came to rest after the last move
        self.worker = threading.Thread(target=self.serve, name="grounder-worker", daemon=True)
        self.worker.start()
        self.get_logger().info(f"ready: {head} head, {settings['num_views']} view(s), {policy} vantage")

    def on_parameters(self, params) -> SetParametersResult:
        """Selector settings and timeouts change at run time; the next request uses them."""
        updates = {}
        for param in params:
            name = "policy" if param.name == "view_policy" else param.name
            if name in ("checkpoint", "model", "seed"):
                return SetParametersResult(successful=False, reason=f"{param.name} is read at start-up only")
            if name in self.settings:
                updates[name] = tuple(param.value) if name == "second_vantages" else param.value
        try:
            SelectorConfig(**{**self.settings, **updates})
        except ValueError as err:
            return SetParametersResult(successful=False, reason=str(err))
        for param in params:
            if param.name in ("view_timeout", "move_timeout"):
                setattr(self, param.name, param.value)
        self.settings.update(updates)
        self.selector = None
        return SetParametersResult(successful=True)

    def load_model(self, checkpoint: str, head: str):
        from snare_ros.models import load_grounding_model

        try:
            model = load_grounding_model(checkpoint or None, head=head)
        except (OSError, ValueError) as err:
            raise ParameterError(f"cannot load the grounding model: {err}") from err
        model.encode_text(["warm up"])  # encoders load lazily: pay for it now, not in the first answer
        model.encode_images([np.full((DEFAULT_CROP_SIZE, DEFAULT_CROP_SIZE, 3), 128, np.uint8)])
        return model

    # Callbacks only hand over.
    def on_view(self, msg: SegmentedView, info: dict) -> None:
        with self.seen:
            self.views.append((msg, info["received_timestamp"] * 1e-9))
            self.seen.notify_all()

    def on_expression(self, msg: String) -> None:
        self.requests.put((self.received, msg.data))
        self.received += 1

    def close(self) -> None:
        self.requests.put(None)
        self.worker.join(timeout=5)

    # The worker.
    def serve(self) -> None:
        while (item := self.requests.get()) is not None:
            request_id, text = item
            start = time.monotonic()
            self.last_view, self.timings, self.settled = None, Timings(), None
            answer = self.get_selector().answer(text, self)
            if not self.context.ok():
                return
            self.publish(request_id, answer, time.monotonic() - start)

    def get_selector(self) -> ReferentSelector:
        """Built at the first request, once the arm can say where its vantage points are."""
        if self.selector is None:
            self.selector = ReferentSelector(self.model, SelectorConfig(**self.settings,
                                                                        azimuths=self.vantage_azimuths()), self.seed)
        return self.selector

    def vantage_azimuths(self) -> dict[str, float]:
        """Azimuths of the vantage points, from the arm's vantages.<name> parameters ({} if it does not say)."""
        if not self.arm_params.wait_for_service(timeout_sec=self.view_timeout):
            self.get_logger().warning("the arm's parameters are not available: next-best-view cannot predict views")
            return {}
        names = [f"vantages.{n}" for n in [self.settings["initial_vantage"], *self.settings["second_vantages"]]]
        reply = self.wait(self.arm_params.call_async(GetParameters.Request(names=names)), 5.0, "the arm")
        return {name.split(".", 1)[1]: float(value.double_array_value[0])
                for name, value in zip(names, reply.values, strict=True) if len(value.double_array_value) == 3}

    # The Robot protocol of snare_ros.referent, over ROS.
    def move(self, vantage: str) -> bool:
        if not self.arm.wait_for_server(timeout_sec=self.view_timeout):
            raise RequestError(Status.ERROR, "the arm's /arm/move_to_vantage action server is not up")
        sent = time.monotonic()
        handle = self.wait(self.arm.send_goal_async(MoveToVantage.Goal(vantage=vantage)), self.move_timeout, "the arm")
        accepted = time.monotonic()
        outcome = self.wait(handle.get_result_async(), self.move_timeout, "the arm").result
        self.timings.arm_wait += accepted - sent + outcome.wait_seconds
        self.timings.motion += time.monotonic() - accepted - outcome.wait_seconds
        self.timings.motion_sim_s += outcome.motion_seconds
        self.settled = Time.from_msg(outcome.settled) if outcome.settled.sec else None
        if not outcome.success:
            self.get_logger().warning(f"move to {vantage}: {outcome.message}")
        return outcome.success

    def look(self) -> list[SeenObject]:
        called = self.get_clock().now()
        # A frame captured once the arm came to rest shows this vantage, even one captured before the call.
        after = called if self.settled is None else self.settled
        self.settled = None
        view, delivered = self.next_view(after)
        LookTimes(called.nanoseconds * 1e-9, stamp_seconds(view.header.stamp), stamp_seconds(view.frame_published),
                  stamp_seconds(view.frame_received), stamp_seconds(view.segmented), delivered).add_to(self.timings)
        self.last_view = view
        return [SeenObject(o.id, image_to_numpy(o.crop), (o.centroid.x, o.centroid.y, o.centroid.z),
                           (o.box.x_offset, o.box.y_offset, o.box.width, o.box.height)) for o in view.objects]

    def next_view(self, after: Time) -> tuple[SegmentedView, float]:
        """The first view of a frame captured after `after`, and when it arrived."""
        deadline = time.monotonic() + self.view_timeout
        with self.seen:
            while True:
                fresh = [v for v in self.views if Time.from_msg(v[0].header.stamp) > after]
                if fresh:
                    return fresh[0]
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise RequestError(Status.CAMERA_TIMEOUT,
                                       f"no segmented view arrived on /snare/objects within {self.view_timeout:g} s")
                self.seen.wait(remaining)

    def wait(self, future, timeout: float, what: str):
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(timeout):
            raise RequestError(Status.ERROR, f"no answer from {what} within {timeout:g} s")
        return future.result()

    # Results.
    def publish(self, request_id: int, answer: Answer, total: float) -> None:
        decided = time.monotonic()
        timings = self.timings.plus(answer.timings)
        result = GroundingResult(
            header=Header(frame_id="world", stamp=self.get_clock().now().to_msg()), request_id=request_id,
            expression=answer.expression, status=int(answer.status), message=answer.message,
            chosen_id=answer.chosen_id, chosen_position=point(answer.chosen_position),
            candidate_ids=answer.candidate_ids, probabilities=answer.probabilities,
            estimated_views=answer.estimated_views, num_views=len(answer.vantages),
            vantage_points=answer.vantages, perception_time=answer.perception_time,
            motion_time=answer.motion_time, model_time=answer.model_time, total_time=total,
            motion_sim_time=timings.motion_sim_s, arm_wait_time=timings.arm_wait,
            frame_wait_time=timings.frame_wait, render_time=timings.rendering, transport_time=timings.transport,
            segmentation_time=timings.segmentation, encoding_time=timings.encoding, head_time=timings.head)
        result.publication_time = time.monotonic() - decided
        self.result_pub.publish(result)
        status = answer.status.name.lower()
        self.get_logger().info(f"#{request_id} {answer.expression[:60]!r}: {status}: {answer.message}")
        if self.last_view is not None:
            self.publish_debug(answer, self.last_view, status)

    def publish_debug(self, answer: Answer, view: SegmentedView, status: str) -> None:
        frame = next((c for c in self.colours if c.header.stamp == view.header.stamp), None)
        if frame is None:
            return
        boxes = {o.id: o.box for o in answer.last_view}
        probabilities = dict(zip(answer.candidate_ids, answer.probabilities, strict=True))
        image = debug_image(image_to_numpy(frame), boxes, probabilities, answer.chosen_id or None,
                            answer.expression, status)
        self.debug_pub.publish(numpy_to_image(image, "rgb8", view.header))


def main(argv: list[str] | None = None) -> int:
    return run(lambda: [GrounderNode()], argv)


if __name__ == "__main__":
    raise SystemExit(main())
