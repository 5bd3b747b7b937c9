"""Grounder node: a referring expression in, the chosen object out, after a second look.

Requests come as snare/ground goals (snare_msgs/action/Ground) and snare/expression messages; both
join one queue, in the order the grounder takes them, and a worker thread answers them one at a time,
each with exactly one GroundingResult (published on snare/referent; a goal also gets it as its result).
The ROS callbacks only hand requests over; the worker runs the library's ReferentSelector against the
RosRobot adapter (the arm's action and vantage table, the segmenter's views). A lifecycle node: the model
loads on configure (by itself at start unless autostart is false). On SIGINT/SIGTERM whatever is still
queued is answered SHUTDOWN before the node stops.
"""

from __future__ import annotations

import os
import queue
import signal
import threading
import time
import traceback
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from sensor_msgs.msg import Image
from snare_msgs.action import Ground
from snare_msgs.msg import GroundingResult, SegmentedView
from std_msgs.msg import Header, String

from snare_ros import qos
from snare_ros.crops import DEFAULT_CROP_SIZE
from snare_ros.debug_image import debug_image
from snare_ros.node_runner import ParameterError, run
from snare_ros.parameters import build, described
from snare_ros.referent import Answer, Progress, ReferentSelector, RequestError, SelectorConfig, Status
from snare_ros.requests import SequenceGaps, request_ids
from snare_ros.robots.ros_robot import RosRobot
from snare_ros.ros_io import image_to_numpy, numpy_to_image, point
from snare_ros.ros_parameters import ConfigParameters


@dataclass(frozen=True)
class GrounderConfig:
    """The grounder node's own parameters (the selector's are SelectorConfig's)."""

    checkpoint: str = described("", "Grounding checkpoint; empty: the shipped offline model "
                                "(models/checkpoints/default.pt). A checkpoint names its encoder")
    model: str = described("lagor", "Grounding head: zero-shot, match or lagor")
    view_fusion: str = described("features", "How a candidate's views combine: features (pooled before the head "
                                 "scores, the paper's) or scores (the head scores each view, the scores averaged)")
    view_timeout: float = described(10.0, "Longest wait for a segmented view, s", 0.1, 300.0, runtime=True)
    move_timeout: float = described(60.0, "Longest wait for an arm move, s", 1.0, 600.0, runtime=True)
    seed: int = described(0, "Seed of the random view policy", 0, 2**31 - 1)
    autostart: bool = described(True, "Configure (load the model) and activate at start; false: wait for a "
                                "lifecycle manager")


@dataclass
class Request:
    """One expression to answer: from the topic (goal None) or a goal of the Ground action."""

    id: int
    text: str
    settings: dict = field(default_factory=dict)  # this request's own num_views / view_policy
    goal: ServerGoalHandle | None = None
    answered: threading.Event = field(default_factory=threading.Event)


class GrounderNode(LifecycleNode):
    """Parameters at construction; the model, the robot and the request interfaces on configure; answers while
    active. Inactive, it rejects goals and answers topic requests ERROR."""

    NAME = "grounder"
    CONFIGS = (GrounderConfig, SelectorConfig)

    def __init__(self) -> None:
        super().__init__(self.NAME)
        self.selectors: dict[tuple, ReferentSelector] = {}
        self.config = ConfigParameters(self, GrounderConfig, self.on_grounder_change)
        self.selector_config = ConfigParameters(self, SelectorConfig, lambda _config, _names: self.selectors.clear())
        self.ids = request_ids(time.time_ns())
        self.taking = threading.RLock()  # one id order = one queue order, whichever callback takes a request
        self.unanswered = 0
        self.requests: queue.Queue[Request | None] = queue.Queue()
        self.stopping = threading.Event()
        self.active = threading.Event()
        self.model = None
        self.robot: RosRobot | None = None
        self.colours: deque[Image] = deque(maxlen=8)  # for the debug image
        self.lost = SequenceGaps()
        self.worker: threading.Thread | None = None
        self.current: Request | None = None  # the goal the worker has started
        self.total_time = 0.0
        self.failure = ""  # why the last configure failed
        # Held while the model loads: a signal then shuts rclpy down only once the transition is over (the state
        # machine publishes it, and fails to on a context shut down under it).
        self.transition = threading.RLock()

    def started(self) -> GrounderNode:
        """Configure and activate now when the autostart parameter says so (ros2 run, the launcher)."""
        if not self.config.value.autostart:
            self.get_logger().info("unconfigured: waiting for a lifecycle manager (autostart is false)")
            return self
        with self.transition:
            if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
                if self.stopping.is_set():  # SIGINT/SIGTERM while the model loaded
                    return self
                raise ParameterError(self.failure)
            self.trigger_activate()
        return self

    def on_grounder_change(self, config: GrounderConfig, _names: set[str]) -> None:
        if self.robot is not None:
            self.robot.view_timeout, self.robot.move_timeout = config.view_timeout, config.move_timeout

    # Lifecycle transitions.
    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        config = self.config.value
        self.get_logger().info(f"configuring: loading the {config.model} model")
        try:
            with self.transition:
                self.model = self.load_model(config.checkpoint, config.model, config.view_fusion)
            if self.stopping.is_set():
                return TransitionCallbackReturn.FAILURE
            self.open_interfaces(config)
        except Exception as err:  # rclpy's lifecycle would swallow it silently
            self.failure = str(err) if isinstance(err, ParameterError) else f"cannot configure: {err!r}"
            if not config.autostart or not isinstance(err, ParameterError):
                self.get_logger().error(f"configure failed: {traceback.format_exc()}")
            return TransitionCallbackReturn.FAILURE
        return TransitionCallbackReturn.SUCCESS

    def open_interfaces(self, config: GrounderConfig) -> None:
        """The robot adapter, the publishers and the request interfaces, and the worker that answers."""
        group = ReentrantCallbackGroup()
        self.robot = RosRobot(self, group, self.check_running, config.view_timeout, config.move_timeout)
        self.result_pub = self.create_publisher(GroundingResult, "snare/referent", qos.RESULTS)
        self.debug_pub = self.create_publisher(Image, "snare/debug_image", qos.SENSOR)
        self.colour_sub = self.create_subscription(Image, "wrist_camera/color/image_raw",
                                                   lambda msg: self.colours.append(msg), qos.SENSOR,
                                                   callback_group=group)
        # Its own mutually exclusive group: expressions are queued one at a time, in arrival order.
        self.expression_sub = self.create_subscription(String, "snare/expression", self.on_expression,
                                                       qos.KEEP_EVERY, callback_group=MutuallyExclusiveCallbackGroup())
        self.ground_server = ActionServer(self, Ground, "snare/ground", execute_callback=self.execute_goal,
                                          handle_accepted_callback=self.on_goal, goal_callback=self.on_new_goal,
                                          cancel_callback=lambda _goal: CancelResponse.ACCEPT,
                                          # Goals are taken one at a time, in arrival order (execute_goal runs
                                          # as an executor task outside this group).
                                          callback_group=MutuallyExclusiveCallbackGroup(), result_timeout=60,
                                          **qos.ACTION_KEEP_EVERY)
        self.stopping.clear()
        self.worker = threading.Thread(target=self.serve, name="grounder-worker", daemon=True)
        self.worker.start()

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active.set()
        selector = self.selector_config.value
        self.get_logger().info(f"ready: {self.config.value.model} head, {selector.num_views} view(s), "
                               f"{selector.policy} vantage")
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active.clear()
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Back to unconfigured: answer what is queued, then drop the model and the request interfaces."""
        self.close()
        self.destroy_subscription(self.colour_sub)
        self.destroy_subscription(self.expression_sub)
        self.ground_server.destroy()
        self.destroy_publisher(self.result_pub)
        self.destroy_publisher(self.debug_pub)
        self.robot.destroy()
        self.robot = self.model = None
        self.selectors.clear()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.close()
        return TransitionCallbackReturn.SUCCESS

    def load_model(self, checkpoint: str, head: str, fusion: str):
        from snare_ros.models import load_grounding_model

        try:
            model = load_grounding_model(checkpoint or None, head=head, fusion=fusion)
        except (OSError, ValueError) as err:
            raise ParameterError(f"cannot load the grounding model: {err}") from err
        model.encode_text(["warm up"])  # encoders load lazily: pay for it now, not in the first answer
        model.encode_images([np.full((DEFAULT_CROP_SIZE, DEFAULT_CROP_SIZE, 3), 128, np.uint8)])
        return model

    # Callbacks only hand over.
    def on_new_goal(self, _goal) -> GoalResponse:
        return GoalResponse.ACCEPT if self.active.is_set() and not self.stopping.is_set() else GoalResponse.REJECT

    def on_expression(self, msg: String, info: dict) -> None:
        missed = self.lost.missed(info.get("publication_sequence_number"))
        if missed:
            self.get_logger().warning(f"{missed} expression(s) on {self.expression_sub.topic_name} were lost before "
                                      f"{msg.data[:40]!r}: a publisher outran its history (use the Ground action, "
                                      "or publish with a deeper history)")
        self.take(msg.data)

    def on_goal(self, goal: ServerGoalHandle) -> None:
        """Queue an accepted goal; it starts executing when its turn comes (the worker calls execute())."""
        settings = {k: v for k, v in (("num_views", goal.request.num_views),
                                      ("view_policy", goal.request.view_policy)) if v}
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
        if not self.active.is_set():
            raise RequestError(Status.ERROR, f"the grounder is inactive: it answers once activated ({stage})")

    def answer(self, request: Request, progress: Progress | None = None) -> Answer:
        """The request's Answer, whatever goes wrong (a failure is an ERROR answer, never the worker's end)."""
        start = time.monotonic()
        self.robot.start_request()
        try:
            if request.goal is not None and request.goal.is_cancel_requested:
                raise RequestError(Status.CANCELED, "the client cancelled the goal while it was queued")
            self.check_running("queued")
            answer = self.selector(request.settings).answer(request.text, self.robot,
                                                            progress or self.topic_progress)
        except RequestError as failure:
            answer = Answer(expression=request.text, status=failure.status, message=str(failure))
        except Exception as err:  # every request must get its answer
            self.get_logger().error(f"request #{request.id}: {err!r}")
            answer = Answer(expression=request.text, status=Status.ERROR, message=f"internal error: {err!r}")
        self.total_time = time.monotonic() - start
        return answer

    def selector(self, overrides: dict) -> ReferentSelector:
        """The selector for the current settings plus a goal's own (kept: the random policy's draws go on)."""
        key = tuple(sorted(overrides.items()))
        selector = self.selectors.get(key)
        if selector is None:
            try:
                config = build(SelectorConfig, overrides, self.selector_config.value)
            except ValueError as err:
                raise RequestError(Status.ERROR, f"the goal's settings: {err}") from err
            selector = self.selectors[key] = ReferentSelector(self.model, config, self.config.value.seed)
        return selector

    def close(self) -> None:
        """Stop: the worker answers whatever is still queued SHUTDOWN (at once, while the node can publish)."""
        self.stopping.set()
        if self.worker is not None:
            self.requests.put(None)
            self.worker.join(timeout=30)
            self.worker = None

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
            with self.transition:
                time.sleep(0.5)  # let the last answers leave before the context goes
                self.context.try_shutdown()

        threading.Thread(target=on_signal, name="grounder-signals", daemon=True).start()

    # Results.
    def deliver(self, request: Request, answer: Answer) -> GroundingResult:
        """Publish the answer (and its debug image); a failure to publish is logged, never raised."""
        decided = time.monotonic()
        timings = self.robot.timings.plus(answer.timings)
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
            if self.robot.last_view is not None:
                self.publish_debug(answer, self.robot.last_view, status)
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
    def make_nodes() -> Iterator[GrounderNode]:
        node = GrounderNode()
        yield node  # run() destroys it even if it fails to start
        node.watch_signals()  # before the model loads: a signal then still gets its clean stop
        node.started()
    return run(make_nodes, argv)


if __name__ == "__main__":
    raise SystemExit(main())
