"""Grounder node: a referring expression in, the chosen object out, after a second look.

Requests come as /snare/ground goals (snare_msgs/action/Ground) and /snare/expression messages; both
join one queue, in the order the grounder takes them, and a worker thread answers them one at a time,
each with exactly one GroundingResult (published on /snare/referent; a goal also gets it as its result).
The ROS callbacks only hand requests over; the worker runs the library's ReferentSelector against this
node's view of the robot (the arm's action, the segmenter's views). On SIGINT/SIGTERM whatever is still
queued is answered SHUTDOWN before the node stops.
"""

from __future__ import annotations

import os
import queue
import signal
import threading
import time
from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rcl_interfaces.srv import GetParameters
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.time import Time
from sensor_msgs.msg import Image
from snare_msgs.action import Ground, MoveToVantage
from snare_msgs.msg import GroundingResult, SegmentedView
from std_msgs.msg import Header, String

from snare_ros import qos
from snare_ros.action_client import ThreadSafeActionClient
from snare_ros.crops import DEFAULT_CROP_SIZE
from snare_ros.node_runner import ParameterError, declare, run
from snare_ros.referent import (
    POLICIES,
    Answer,
    Progress,
    ReferentSelector,
    RequestError,
    SeenObject,
    SelectorConfig,
    Status,
    debug_image,
)
from snare_ros.requests import SequenceGaps, request_ids, view_problems
from snare_ros.ros_io import image_to_numpy, numpy_to_image, point, stamp_seconds
from snare_ros.sim.world import DEFAULT_VANTAGES
from snare_ros.timing import LookTimes, Timings

SECOND_VANTAGES = ["left_high", "right_high", "left", "right", "far_left", "far_right"]


def check_start_up_settings(settings: dict) -> None:
    """A policy or vantage name the grounder cannot work with stops start-up (ParameterError: exit 2)."""
    if settings["policy"] not in POLICIES:
        raise ParameterError(f"view_policy must be one of {', '.join(POLICIES)}, got {settings['policy']!r}")
    named = [("initial_vantage", settings["initial_vantage"]), ("fixed_vantage", settings["fixed_vantage"]),
             *(("second_vantages", name) for name in settings["second_vantages"])]
    for parameter, name in named:
        if name not in DEFAULT_VANTAGES:
            raise ParameterError(f"{parameter}: unknown vantage {name!r} (the arm has {', '.join(DEFAULT_VANTAGES)})")


@dataclass
class Request:
    """One expression to answer: from the topic (goal None) or a goal of the Ground action."""

    id: int
    text: str
    settings: dict = field(default_factory=dict)  # this request's own num_views / policy
    goal: ServerGoalHandle | None = None
    answered: threading.Event = field(default_factory=threading.Event)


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
        check_start_up_settings(settings)
        self.settings, self.seed = settings, seed
        self.add_on_set_parameters_callback(self.on_parameters)
        self.model = self.load_model(checkpoint, head)
        self.selectors: dict[tuple, ReferentSelector] = {}
        group = ReentrantCallbackGroup()
        self.views: deque[tuple[SegmentedView, float]] = deque(maxlen=8)  # with when each arrived
        self.colours: deque[Image] = deque(maxlen=8)
        self.seen = threading.Condition()
        self.create_subscription(SegmentedView, "/snare/objects", self.on_view, qos.SENSOR, callback_group=group)
        self.create_subscription(Image, "/wrist_camera/color/image_raw", lambda msg: self.colours.append(msg),
                                 qos.SENSOR, callback_group=group)
        # Its own mutually exclusive group: expressions are queued one at a time, in arrival order.
        self.create_subscription(String, "/snare/expression", self.on_expression, qos.KEEP_EVERY,
                                 callback_group=MutuallyExclusiveCallbackGroup())
        self.lost = SequenceGaps()
        self.result_pub = self.create_publisher(GroundingResult, "/snare/referent", qos.RESULTS)
        self.debug_pub = self.create_publisher(Image, "/snare/debug_image", qos.SENSOR)
        self.arm = ThreadSafeActionClient(self, MoveToVantage, "/arm/move_to_vantage", callback_group=group)
        self.arm_params = self.create_client(GetParameters, "/arm/get_parameters", callback_group=group)
        self.ids = request_ids(time.time_ns())
        self.taking = threading.RLock()  # one id order = one queue order, whichever callback takes a request
        self.unanswered = 0
        self.requests: queue.Queue[Request | None] = queue.Queue()
        self.stopping = threading.Event()
        self.ground_server = ActionServer(self, Ground, "/snare/ground", execute_callback=self.execute_goal,
                                          handle_accepted_callback=self.on_goal,
                                          goal_callback=lambda _goal: GoalResponse.REJECT if self.stopping.is_set()
                                          else GoalResponse.ACCEPT,
                                          cancel_callback=lambda _goal: CancelResponse.ACCEPT,
                                          # Goals are taken one at a time, in arrival order (execute_goal runs
                                          # as an executor task outside this group).
                                          callback_group=MutuallyExclusiveCallbackGroup(), result_timeout=60,
                                          **qos.ACTION_KEEP_EVERY)
        self.current: Request | None = None  # the goal the worker has started
        self.total_time = 0.0
        self.last_view: SegmentedView | None = None
        self.timings = Timings()  # the current request's, besides the model's (in its Answer)
        self.settled: Time | None = None  # when the arm came to rest after the last move
        self.worker = threading.Thread(target=self.serve, name="grounder-worker", daemon=True)
        self.worker.start()
        self.watch_signals()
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
        self.selectors = {}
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
        problems = view_problems([o.id for o in msg.objects],
                                 [(o.centroid.x, o.centroid.y, o.centroid.z) for o in msg.objects])
        if problems:
            self.get_logger().warning(f"ignoring a view on /snare/objects: {'; '.join(problems)}",
                                      throttle_duration_sec=5.0)
            return
        with self.seen:
            self.views.append((msg, info["received_timestamp"] * 1e-9))
            self.seen.notify_all()

    def on_expression(self, msg: String, info: dict) -> None:
        missed = self.lost.missed(info.get("publication_sequence_number"))
        if missed:
            self.get_logger().warning(f"{missed} expression(s) on /snare/expression were lost before "
                                      f"{msg.data[:40]!r}: a publisher outran its history (use the /snare/ground "
                                      "action, or publish with a deeper history)")
        self.take(msg.data)

    def on_goal(self, goal: ServerGoalHandle) -> None:
        """Queue an accepted goal; it starts executing when its turn comes (the worker calls execute())."""
        settings = {k: v for k, v in (("num_views", goal.request.num_views),
                                      ("policy", goal.request.view_policy)) if v}
        ahead = self.take(goal.request.expression, settings, goal)
        goal.publish_feedback(Ground.Feedback(stage=Ground.Feedback.STAGE_QUEUED, queued_ahead=ahead))

    def take(self, text: str, settings: dict | None = None, goal: ServerGoalHandle | None = None) -> int:
        """Queue a request; how many requests are ahead of it (the one being answered included)."""
        with self.taking:
            request = Request(next(self.ids), text, settings or {}, goal)
            self.unanswered += 1
            if self.stopping.is_set() and goal is None:  # after the worker's last request: answer here
                self.deliver(request, self.answer(request))
            else:
                self.requests.put(request)
            return self.unanswered - 1

    # The worker: one request at a time; nothing a request does can end the loop.
    def serve(self) -> None:
        while (request := self.requests.get()) is not None:
            if request.goal is None:
                self.deliver(request, self.answer(request))
                continue
            self.current = request
            request.goal.execute()  # execute_goal answers it in an executor thread
            while not request.answered.wait(0.5):
                if not self.context.ok():
                    return

    def execute_goal(self, goal: ServerGoalHandle) -> Ground.Result:
        request = self.current
        try:
            answer = self.answer(request, self.goal_progress(goal))
            result = self.deliver(request, answer)
            if answer.status == Status.CANCELED:
                goal.canceled()
            elif answer.status == Status.SHUTDOWN:
                goal.abort()
            else:
                goal.succeed()
            return Ground.Result(result=result)
        finally:
            request.answered.set()

    def goal_progress(self, goal: ServerGoalHandle) -> Progress:
        """Feedback to the goal's client at each stage; a cancelled goal stops at the next one."""
        def progress(stage: str, vantages: list[str]) -> None:
            if goal.is_cancel_requested:
                raise RequestError(Status.CANCELED, f"the client cancelled the goal before it was answered ({stage})")
            self.check_running(stage)
            goal.publish_feedback(Ground.Feedback(stage=stage, vantage_points=vantages))
        return progress

    def topic_progress(self, stage: str, _vantages: list[str]) -> None:
        self.check_running(stage)

    def check_running(self, stage: str) -> None:
        if self.stopping.is_set():
            raise RequestError(Status.SHUTDOWN, f"the grounder was stopped before it could answer ({stage})")

    def answer(self, request: Request, progress: Progress | None = None) -> Answer:
        """The request's Answer, whatever goes wrong (a failure is an ERROR answer, never the worker's end)."""
        start = time.monotonic()
        self.last_view, self.timings, self.settled = None, Timings(), None
        try:
            if request.goal is not None and request.goal.is_cancel_requested:
                raise RequestError(Status.CANCELED, "the client cancelled the goal while it was queued")
            self.check_running("queued")
            answer = self.selector(request.settings).answer(request.text, self, progress or self.topic_progress)
        except RequestError as failure:
            answer = Answer(expression=request.text, status=failure.status, message=str(failure))
        except Exception as err:  # every request must get its answer
            self.get_logger().error(f"request #{request.id}: {err!r}")
            answer = Answer(expression=request.text, status=Status.ERROR, message=f"internal error: {err!r}")
        self.total_time = time.monotonic() - start
        return answer

    def selector(self, overrides: dict) -> ReferentSelector:
        """The selector for the current settings plus a goal's own; kept while the arm's vantage table is known."""
        key = tuple(sorted(overrides.items()))
        if key in self.selectors:
            return self.selectors[key]
        try:
            config = SelectorConfig(**{**self.settings, **overrides})
        except ValueError as err:
            raise RequestError(Status.ERROR, f"the goal's settings: {err}") from err
        azimuths = self.vantage_azimuths()
        selector = ReferentSelector(self.model, replace(config, azimuths=azimuths), self.seed)
        if azimuths:
            self.selectors[key] = selector
        return selector

    def vantage_azimuths(self) -> dict[str, float]:
        """Azimuths of the vantage points, from the arm's vantages.<name> parameters ({} if it does not say)."""
        names = [f"vantages.{n}" for n in [self.settings["initial_vantage"], *self.settings["second_vantages"]]]
        try:
            if not self.arm_params.wait_for_service(timeout_sec=self.view_timeout):
                raise RequestError(Status.ERROR, "its parameter service is not up")
            reply = self.wait(self.arm_params.call_async(GetParameters.Request(names=names)), 5.0, "the arm")
        except RequestError as err:
            self.get_logger().warning(f"the arm's vantage table is not available ({err}): next-best-view "
                                      "cannot predict views for this request; asking again at the next")
            return {}
        return {name.split(".", 1)[1]: float(value.double_array_value[0])
                for name, value in zip(names, reply.values, strict=True) if len(value.double_array_value) == 3}

    def close(self) -> None:
        """Stop: the worker answers whatever is still queued SHUTDOWN (at once, while the node can publish)."""
        self.stopping.set()
        self.requests.put(None)
        self.worker.join(timeout=30)

    def watch_signals(self) -> None:
        """SIGINT/SIGTERM: answer the queue first, then shut rclpy down (its own handler would shut it down
        at once, leaving every queued request unanswered). A thread hears the signal through a wakeup fd,
        since the main thread may sit in the executor's wait for a long time."""
        read_fd, write_fd = os.pipe()
        os.set_blocking(write_fd, False)
        signal.set_wakeup_fd(write_fd)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: None)

        def on_signal() -> None:
            os.read(read_fd, 1)
            self.get_logger().info(f"stopping: answering {self.requests.qsize()} queued request(s) first")
            self.close()
            time.sleep(0.5)  # let the last answers leave before the context goes
            self.context.try_shutdown()

        threading.Thread(target=on_signal, name="grounder-signals", daemon=True).start()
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
                self.check_running("looking")
                self.seen.wait(min(remaining, 0.2))

    def wait(self, future, timeout: float, what: str):
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        deadline = time.monotonic() + timeout
        while not done.wait(min(0.2, max(0.0, deadline - time.monotonic()))):
            self.check_running(f"waiting for {what}")
            if time.monotonic() >= deadline:
                raise RequestError(Status.ERROR, f"no answer from {what} within {timeout:g} s")
        return future.result()

    # Results.
    def deliver(self, request: Request, answer: Answer) -> GroundingResult:
        """Publish the answer (and its debug image); a failure to publish is logged, never raised."""
        decided = time.monotonic()
        timings = self.timings.plus(answer.timings)
        result = GroundingResult(
            header=Header(frame_id="world", stamp=self.get_clock().now().to_msg()), request_id=request.id,
            received_expression=request.text, expression=answer.expression, status=int(answer.status),
            message=answer.message, chosen_id=answer.chosen_id, chosen_position=point(answer.chosen_position),
            candidate_ids=answer.candidate_ids, probabilities=answer.probabilities,
            estimated_views=answer.estimated_views, num_views=len(answer.vantages),
            vantage_points=answer.vantages, perception_time=answer.perception_time,
            motion_time=answer.motion_time, model_time=answer.model_time, total_time=self.total_time,
            motion_sim_time=timings.motion_sim_s, arm_wait_time=timings.arm_wait,
            frame_wait_time=timings.frame_wait, render_time=timings.rendering, transport_time=timings.transport,
            segmentation_time=timings.segmentation, encoding_time=timings.encoding, head_time=timings.head)
        result.publication_time = time.monotonic() - decided
        status = answer.status.name.lower()
        try:
            self.result_pub.publish(result)
            self.get_logger().info(f"#{request.id} {answer.expression[:60]!r}: {status}: {answer.message}")
            if self.last_view is not None:
                self.publish_debug(answer, self.last_view, status)
        except Exception as err:  # a context shutting down under the worker
            print(f"grounder: could not publish the answer to #{request.id}: {err!r}", flush=True)
        with self.taking:
            self.unanswered -= 1
        return result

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
