"""Grounder node: a referring expression in, the chosen object out, after a second look.

Expressions are queued and answered one at a time, in arrival order, each with exactly one
GroundingResult; the ROS callbacks only hand messages over, a worker thread does the looking.
"""

from __future__ import annotations

import queue
import random
import threading
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np
from rcl_interfaces.srv import GetParameters
from rclpy.action import ActionClient
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.time import Time
from sensor_msgs.msg import Image
from snare_msgs.action import MoveToVantage
from snare_msgs.msg import GroundingResult, SegmentedView
from std_msgs.msg import Header, String

from snare_ros import qos
from snare_ros.node_runner import ParameterError, declare, run
from snare_ros.referent import POLICIES, ExpressionError, choose_vantage, clean_expression, debug_image
from snare_ros.ros_io import image_to_numpy, numpy_to_image

SECOND_VANTAGES = ["left_high", "right_high", "left", "right", "far_left", "far_right"]
STATUS_NAMES = {getattr(GroundingResult, n): n[len("STATUS_"):].lower() for n in dir(GroundingResult)
                if n.startswith("STATUS_")}


class RequestError(Exception):
    """A request ends early with this status and message."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


@dataclass
class Looks:
    """What the grounder has seen for one request: candidates' crops' features per view, timings."""

    candidates: list[int] = field(default_factory=list)
    features: dict[int, list[np.ndarray]] = field(default_factory=dict)
    positions: dict[int, tuple[float, float, float]] = field(default_factory=dict)
    vantages: list[str] = field(default_factory=list)
    last_view: SegmentedView | None = None
    perception_time: float = 0.0
    motion_time: float = 0.0
    model_time: float = 0.0

    def stacked(self) -> np.ndarray:
        """[M, N, D]: every candidate's views, the last one repeated where a view missed it."""
        n = max(len(self.features[c]) for c in self.candidates)
        return np.stack([np.stack(self.features[c] + [self.features[c][-1]] * (n - len(self.features[c])))
                         for c in self.candidates])


class GrounderNode(Node):
    def __init__(self) -> None:
        super().__init__("grounder")
        checkpoint = declare(self, "checkpoint", "", "Model checkpoint (empty: the shipped offline model)")
        self.head = declare(self, "model", "lagor", "Grounding head: zero-shot, match or lagor")
        self.num_views = declare(self, "num_views", 2, "Most views of the candidates per answer", 1, 8)
        self.policy = declare(self, "view_policy", "fixed", f"How the next vantage is chosen: {', '.join(POLICIES)}")
        self.initial_vantage = declare(self, "initial_vantage", "initial", "Vantage of the first look")
        self.second_vantages = declare(self, "second_vantages", SECOND_VANTAGES,
                                       "Vantages the random and next-best-view policies choose from")
        self.fixed_vantage = declare(self, "fixed_vantage", "left_high", "The fixed policy's second vantage")
        self.confidence = declare(self, "confidence_threshold", 0.6,
                                  "Below this probability the answer says it is unsure", 0.0, 1.0)
        self.stop_confidence = declare(self, "stop_confidence", 0.9,
                                       "next-best-view answers without moving once this confident", 0.0, 1.0)
        self.view_timeout = declare(self, "view_timeout", 10.0, "Longest wait for a segmented view, s", 0.1, 300.0)
        self.move_timeout = declare(self, "move_timeout", 60.0, "Longest wait for an arm move, s", 1.0, 600.0)
        self.max_chars = declare(self, "max_expression_chars", 1000, "Longer expressions are cut", 1, 100000)
        seed = declare(self, "seed", 0, "Seed of the random view policy", 0, 2**31 - 1)
        if self.policy not in POLICIES:
            raise ParameterError(f"view_policy must be one of {', '.join(POLICIES)}, got {self.policy!r}")
        self.model = self.load_model(checkpoint)
        self.rng = random.Random(seed)
        group = ReentrantCallbackGroup()
        self.views: deque[SegmentedView] = deque(maxlen=8)
        self.colours: deque[Image] = deque(maxlen=8)
        self.seen = threading.Condition()
        self.create_subscription(SegmentedView, "/snare/objects", self.on_view, qos.RESULTS, callback_group=group)
        self.create_subscription(Image, "/wrist_camera/color/image_raw", self.on_colour, qos.SENSOR,
                                 callback_group=group)
        self.create_subscription(String, "/snare/expression", self.on_expression, qos.RESULTS, callback_group=group)
        self.result_pub = self.create_publisher(GroundingResult, "/snare/referent", qos.RESULTS)
        self.debug_pub = self.create_publisher(Image, "/snare/debug_image", qos.SENSOR)
        self.arm = ActionClient(self, MoveToVantage, "/arm/move_to_vantage", callback_group=group)
        self.arm_params = self.create_client(GetParameters, "/arm/get_parameters", callback_group=group)
        self.azimuths: dict[str, float] = {}
        self.at_vantage: str | None = None
        self.requests: queue.Queue[tuple[int, str] | None] = queue.Queue()
        self.received = 0
        self.worker = threading.Thread(target=self.serve, name="grounder-worker", daemon=True)
        self.worker.start()
        self.get_logger().info(f"ready: {self.head} on {self.model.meta.get('name', checkpoint or 'default')}, "
                               f"{self.num_views} view(s), {self.policy} vantage")

    def load_model(self, checkpoint: str):
        from snare_ros.models import load_grounding_model

        try:
            return load_grounding_model(checkpoint or None, head=self.head)
        except (OSError, ValueError) as err:
            raise ParameterError(f"cannot load the grounding model: {err}") from err

    # Callbacks: hand over and return.
    def on_view(self, msg: SegmentedView) -> None:
        with self.seen:
            self.views.append(msg)
            self.seen.notify_all()

    def on_colour(self, msg: Image) -> None:
        self.colours.append(msg)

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
            looks = Looks()
            result = GroundingResult(request_id=request_id, expression=text[:self.max_chars])
            try:
                self.answer(result, looks)
            except RequestError as failure:
                result.status, result.message = failure.status, str(failure)
            except Exception as err:  # a request must get its answer whatever went wrong
                self.get_logger().error(f"request {request_id}: {err!r}")
                result.status, result.message = GroundingResult.STATUS_ERROR, f"internal error: {err!r}"
            self.publish(result, looks, time.monotonic() - start)

    def answer(self, result: GroundingResult, looks: Looks) -> None:
        try:
            expression = clean_expression(result.expression, self.max_chars)
        except ExpressionError as err:
            raise RequestError(GroundingResult.STATUS_BAD_EXPRESSION, str(err)) from err
        result.expression = expression
        notes = []
        if not self.move(self.initial_vantage, looks):
            notes.append(f"could not return to {self.initial_vantage}; first look from where the camera is")
        self.look(looks, self.at_vantage or self.initial_vantage)
        if not looks.candidates:
            raise RequestError(GroundingResult.STATUS_NO_OBJECTS, "no object is visible on the table")
        if len(looks.candidates) == 1:
            self.choose(result, looks, np.ones(1), np.full((1, 1), -1))
            raise RequestError(GroundingResult.STATUS_SINGLE_OBJECT,
                             f"only object {looks.candidates[0]} is visible: nothing to choose between")
        tick = time.monotonic()
        text_feature = self.model.encode_text([expression])[0]
        decision = self.model.decide(text_feature, looks.stacked())
        looks.model_time += time.monotonic() - tick
        unreachable = []
        while len(looks.vantages) < self.num_views:
            choice = choose_vantage(self.policy, self.vantage_azimuths(), looks.vantages + unreachable,
                                    self.vantage_azimuths().get(looks.vantages[-1], 180.0),
                                    decision.estimated_views, decision.confidence, self.stop_confidence,
                                    self.rng, self.fixed_vantage)
            if choice.name is None:
                notes.append(choice.reason)
                break
            if not self.move(choice.name, looks):
                unreachable.append(choice.name)
                result.status = GroundingResult.STATUS_VANTAGE_UNREACHABLE
                notes.append(f"vantage {choice.name} unreachable: answered from {len(looks.vantages)} view(s)")
                if self.policy == "fixed" or len(unreachable) >= 2:
                    break
                continue
            self.look(looks, choice.name)
            tick = time.monotonic()
            decision = self.model.decide(text_feature, looks.stacked())
            looks.model_time += time.monotonic() - tick
        self.choose(result, looks, decision.probabilities, decision.estimated_views)
        if result.status == GroundingResult.STATUS_OK and decision.confidence < self.confidence:
            result.status = GroundingResult.STATUS_UNSURE
        result.message = "; ".join([f"object {result.chosen_id} with p={decision.confidence:.2f}"] + notes)

    def choose(self, result: GroundingResult, looks: Looks, probabilities: np.ndarray, views: np.ndarray) -> None:
        chosen = looks.candidates[int(np.argmax(probabilities))]
        result.chosen_id = chosen
        result.chosen_position.x, result.chosen_position.y, result.chosen_position.z = looks.positions[chosen]
        result.candidate_ids = list(looks.candidates)
        result.probabilities = [float(p) for p in probabilities]
        result.estimated_views = [int(v) for v in np.asarray(views).flatten()]

    def move(self, vantage: str, looks: Looks) -> bool:
        """Send the arm to vantage; False (and a log line) when the arm refuses or fails."""
        if vantage == self.at_vantage:
            return True
        tick = time.monotonic()
        try:
            if not self.arm.wait_for_server(timeout_sec=self.view_timeout):
                raise RequestError(GroundingResult.STATUS_ERROR, "the arm's /arm/move_to_vantage server is not up")
            handle = self.wait(self.arm.send_goal_async(MoveToVantage.Goal(vantage=vantage)), self.move_timeout)
            outcome = self.wait(handle.get_result_async(), self.move_timeout).result
        finally:
            looks.motion_time += time.monotonic() - tick
        self.at_vantage = vantage if outcome.success else None
        if not outcome.success:
            self.get_logger().warning(f"move to {vantage}: {outcome.message}")
        return outcome.success

    def look(self, looks: Looks, vantage: str) -> None:
        """Take the first segmented view stamped after now and add its objects to looks."""
        tick = time.monotonic()
        after = self.get_clock().now()
        view = self.next_view(after)
        looks.perception_time += time.monotonic() - tick
        if not looks.vantages:
            looks.candidates = [o.id for o in view.objects]
        present = [o for o in view.objects if o.id in looks.candidates]
        if present:
            tick = time.monotonic()
            features = self.model.encode_images([image_to_numpy(o.crop) for o in present])
            looks.model_time += time.monotonic() - tick
            for obj, feature in zip(present, features, strict=True):
                looks.features.setdefault(obj.id, []).append(feature)
                looks.positions[obj.id] = (obj.centroid.x, obj.centroid.y, obj.centroid.z)
        looks.candidates = [c for c in looks.candidates if c in looks.features]
        looks.vantages.append(vantage)
        looks.last_view = view

    def next_view(self, after: Time) -> SegmentedView:
        deadline = time.monotonic() + self.view_timeout
        with self.seen:
            while True:
                fresh = [v for v in self.views if Time.from_msg(v.header.stamp) > after]
                if fresh:
                    return fresh[0]
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise RequestError(GroundingResult.STATUS_CAMERA_TIMEOUT,
                                     f"no segmented view arrived on /snare/objects within {self.view_timeout:g} s")
                self.seen.wait(remaining)

    def wait(self, future, timeout: float):
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(timeout):
            raise RequestError(GroundingResult.STATUS_ERROR, f"no answer from the arm within {timeout:g} s")
        return future.result()

    def vantage_azimuths(self) -> dict[str, float]:
        """Azimuths of the second vantages, read once from the arm's vantages.<name> parameters."""
        if not self.azimuths and self.arm_params.wait_for_service(timeout_sec=2.0):
            names = [f"vantages.{n}" for n in [self.initial_vantage, *self.second_vantages]]
            reply = self.wait(self.arm_params.call_async(GetParameters.Request(names=names)), 5.0)
            for name, value in zip(names, reply.values, strict=True):
                if len(value.double_array_value) == 3:
                    self.azimuths[name.split(".", 1)[1]] = float(value.double_array_value[0])
        return {n: a for n, a in self.azimuths.items() if n in self.second_vantages}

    def publish(self, result: GroundingResult, looks: Looks, total: float) -> None:
        result.header = Header(frame_id="world", stamp=self.get_clock().now().to_msg())
        result.num_views = len(looks.vantages)
        result.vantage_points = list(looks.vantages)
        result.perception_time = looks.perception_time
        result.motion_time = looks.motion_time
        result.model_time = looks.model_time
        result.total_time = total
        self.result_pub.publish(result)
        status = STATUS_NAMES[result.status]
        self.get_logger().info(f"#{result.request_id} {result.expression[:60]!r}: {status}: {result.message}")
        if looks.last_view is not None:
            self.publish_debug(result, looks.last_view, status)

    def publish_debug(self, result: GroundingResult, view: SegmentedView, status: str) -> None:
        frame = next((c for c in self.colours if c.header.stamp == view.header.stamp), None)
        if frame is None:
            return
        boxes = {o.id: (o.box.x_offset, o.box.y_offset, o.box.width, o.box.height) for o in view.objects}
        probabilities = dict(zip(result.candidate_ids, result.probabilities, strict=True))
        image = debug_image(image_to_numpy(frame), boxes, probabilities, result.chosen_id or None,
                            result.expression, status)
        self.debug_pub.publish(numpy_to_image(image, "rgb8", view.header))


def main(argv: list[str] | None = None) -> int:
    return run(lambda: [GrounderNode()], argv)


if __name__ == "__main__":
    raise SystemExit(main())
