"""A node inside a script (tests, the demo, benchmarks) that subscribes, calls and waits, spinning itself."""

from __future__ import annotations

import json
import time
from collections.abc import Callable

import numpy as np
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.srv import SetParameters
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Image
from snare_msgs.action import Ground
from snare_msgs.msg import GroundingResult
from std_msgs.msg import String
from std_srvs.srv import Trigger

from snare_ros import qos

# A service's response to a client it has not matched yet is dropped ("failed to send response (timeout)"
# in the server's log), so an idempotent request is sent again after this long without a reply.
RESEND_S = 5.0


class Probe:
    """A node in the test process that subscribes, calls services and actions, and spins while waiting."""

    def __init__(self, name: str = "probe", namespace: str = "") -> None:
        self.node = Node(name, namespace=namespace)  # relative names below resolve under namespace
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.inbox: dict[str, list] = {}
        self.parameter_clients: dict = {}

    def subscribe(self, msg_type, topic: str, qos) -> list:
        box = self.inbox.setdefault(topic, [])
        self.node.create_subscription(msg_type, topic, box.append, qos)
        return box

    def spin_until(self, condition: Callable[[], bool], timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while not condition():
            if time.monotonic() > deadline:
                raise TimeoutError(f"timed out after {timeout:.0f} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.05)

    def wait_future(self, future, timeout: float, what: str):
        self.spin_until(future.done, timeout, what)
        return future.result()

    def call_idempotent(self, client, request, timeout: float, what: str):
        """The reply to a request that may be sent twice, sent again every RESEND_S until one comes."""
        deadline = time.monotonic() + timeout
        while True:
            future = client.call_async(request)
            try:
                return self.wait_future(future, min(RESEND_S, deadline - time.monotonic()), what)
            except TimeoutError:
                client.remove_pending_request(future)
                if time.monotonic() >= deadline:
                    raise TimeoutError(f"timed out after {timeout:.0f} s waiting for {what}") from None

    def set_parameters(self, node: str, timeout: float = 30.0, **values) -> None:
        """Set parameters of another node through its set_parameters service; raise if it refuses."""
        if node not in self.parameter_clients:
            self.parameter_clients[node] = self.node.create_client(SetParameters, f"{node}/set_parameters")
        client = self.parameter_clients[node]
        self.spin_until(client.service_is_ready, timeout, f"{node}/set_parameters")
        request = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg()
                                                    for k, v in values.items()])
        reply = self.call_idempotent(client, request, timeout, f"{node} to set {sorted(values)}")
        refused = [r.reason for r in reply.results if not r.successful]
        if refused:
            raise ValueError(f"{node} refused {sorted(values)}: {'; '.join(refused)}")

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


class PipelineClient(Probe):
    """A user of the running pipeline: swaps scenes, asks for referents (the /snare/ground action), watches the
    results and the arm, under the pipeline's namespace (e.g. /robot1; the root one by default)."""

    def __init__(self, name: str = "pipeline_client", namespace: str = "") -> None:
        super().__init__(name, namespace)
        self.results = self.subscribe(GroundingResult, "snare/referent", qos.KEEP_EVERY)
        self.debug = self.subscribe(Image, "snare/debug_image", qos.SENSOR)
        self.hand = self.subscribe(PoseStamped, "arm/hand_pose", qos.SENSOR)
        self.truth = self.subscribe(String, "sim/ground_truth", qos.LATCHED)
        self.expressions = self.node.create_publisher(String, "snare/expression", qos.KEEP_EVERY)
        self.segmenter_reset = self.node.create_client(Trigger, "segmenter/reset")
        self.ground = ActionClient(self.node, Ground, "snare/ground", **qos.ACTION_KEEP_EVERY)
        self.feedback: list[Ground.Feedback] = []

    def wait_ready(self, timeout: float = 120.0) -> None:
        self.spin_until(lambda: self.expressions.get_subscription_count() > 0 and self.truth
                        and self.ground.server_is_ready() and self.segmenter_reset.service_is_ready(), timeout,
                        "the grounder and the segmenter")

    def load_scene(self, scene_file: str) -> dict[str, dict]:
        """Swap the scene on the table and let the segmenter forget its ids; name -> ground truth."""
        count = len(self.truth)
        self.set_parameters("sim", scene_file=scene_file)
        self.spin_until(lambda: len(self.truth) > count, 30, "the new scene's ground truth")
        self.reset_segmenter()
        return self.objects()

    def objects(self) -> dict[str, dict]:
        """Name -> ground truth of the objects on the table, from the sim's latest (latched) ground truth."""
        self.spin_until(lambda: self.truth, 30, "the sim's ground truth")
        return {o["name"]: o for o in json.loads(self.truth[-1].data)["objects"]}

    def reset_segmenter(self, timeout: float = 60.0) -> None:
        """Make the segmenter forget its ids (asked again until it answers: discovery may be catching up
        with a restarted node)."""
        self.call_idempotent(self.segmenter_reset, Trigger.Request(), timeout, "the segmenter's reset")

    def send(self, *expressions: str, num_views: int = 0, view_policy: str = "") -> list:
        """Send a goal per expression at once (settings 0 / "": the grounder's); their goal handles, accepted."""
        sent = [self.ground.send_goal_async(Ground.Goal(expression=text, num_views=num_views, view_policy=view_policy),
                                            feedback_callback=lambda msg: self.feedback.append(msg.feedback))
                for text in expressions]
        self.spin_until(lambda: all(f.done() for f in sent), 60, f"the grounder to take {len(sent)} goal(s)")
        handles = [f.result() for f in sent]
        if not all(h.accepted for h in handles):
            raise RuntimeError("the grounder rejected a goal")
        return handles

    def results_of(self, handles: list, timeout: float = 120.0) -> list[GroundingResult]:
        """The answers to sent goals, in the order sent."""
        pending = [h.get_result_async() for h in handles]
        self.spin_until(lambda: all(f.done() for f in pending), timeout, f"{len(pending)} answer(s)")
        return [f.result().result.result for f in pending]

    def ask(self, *expressions: str, timeout: float = 120.0, **settings) -> list[GroundingResult]:
        """Ask through the action, all at once; their answers, one each, in order."""
        return self.results_of(self.send(*expressions, **settings), timeout)

    def ask_topic(self, *expressions: str, timeout: float = 120.0) -> list[GroundingResult]:
        """Publish expressions on /snare/expression at once; the next results that echo them, one each."""
        first = len(self.results)
        for text in expressions:
            self.expressions.publish(String(data=text))
        wanted = set(expressions)
        self.spin_until(lambda: len([r for r in self.results[first:] if r.received_expression in wanted])
                        >= len(expressions), timeout, f"{len(expressions)} result(s)")
        return [r for r in self.results[first:] if r.received_expression in wanted][:len(expressions)]


def nearest_object(truth: dict[str, dict], position) -> str:
    """Name of the ground-truth object nearest (in x, y) to a result's chosen_position."""
    return min(truth, key=lambda n: float(np.hypot(truth[n]["position"][0] - position.x,
                                                   truth[n]["position"][1] - position.y)))
