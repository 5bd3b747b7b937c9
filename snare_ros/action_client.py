"""An ActionClient whose requests can be sent from any thread.

rclpy 7.1 (Jazzy, as on PyPI) registers a request's future only after sending it, so an executor thread
that takes the response in between drops it ("Ignoring unexpected goal response") and the future never
completes (ros2/rclpy#1123; fixed upstream by ros2/rclpy#1308 and its backports). The grounder sends its
arm goals from its worker thread, so a lost response would leave a request waiting out move_timeout.
Sending and taking under one lock closes the gap.
"""

from __future__ import annotations

import threading

from rclpy.action import ActionClient


class ThreadSafeActionClient(ActionClient):
    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._request_lock = threading.Lock()

    def send_goal_async(self, *args, **kwargs):
        with self._request_lock:
            return super().send_goal_async(*args, **kwargs)

    def _cancel_goal_async(self, goal_handle):
        with self._request_lock:
            return super()._cancel_goal_async(goal_handle)

    def _get_result_async(self, goal_handle):
        with self._request_lock:
            return super()._get_result_async(goal_handle)

    def take_data(self):
        with self._request_lock:
            return super().take_data()
