"""A node inside a script (tests, the demo, benchmarks) that subscribes, calls and waits, spinning itself."""

from __future__ import annotations

import time
from collections.abc import Callable

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node


class Probe:
    """A node in the test process that subscribes, calls services and actions, and spins while waiting."""

    def __init__(self, name: str = "probe") -> None:
        self.node = Node(name)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.inbox: dict[str, list] = {}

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

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
