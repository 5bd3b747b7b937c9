"""A node inside a script (tests, the demo, benchmarks) that subscribes, calls and waits, spinning itself."""

from __future__ import annotations

import time
from collections.abc import Callable

from rcl_interfaces.srv import SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter


class Probe:
    """A node in the test process that subscribes, calls services and actions, and spins while waiting."""

    def __init__(self, name: str = "probe") -> None:
        self.node = Node(name)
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

    def set_parameters(self, node: str, timeout: float = 30.0, **values) -> None:
        """Set parameters of another node through its set_parameters service; raise if it refuses."""
        if node not in self.parameter_clients:
            self.parameter_clients[node] = self.node.create_client(SetParameters, f"/{node}/set_parameters")
        client = self.parameter_clients[node]
        self.spin_until(client.service_is_ready, timeout, f"/{node}/set_parameters")
        request = SetParameters.Request(parameters=[Parameter(k, value=v).to_parameter_msg()
                                                    for k, v in values.items()])
        reply = self.wait_future(client.call_async(request), timeout, f"{node} to set {sorted(values)}")
        refused = [r.reason for r in reply.results if not r.successful]
        if refused:
            raise ValueError(f"{node} refused {sorted(values)}: {'; '.join(refused)}")

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
