"""Goals sent from a thread other than the executor's all get their answers (ros2/rclpy#1123)."""

import threading

import rclpy
from rclpy.action import ActionServer
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.executors import MultiThreadedExecutor
from snare_msgs.action import MoveToVantage

from snare_ros.action_client import ThreadSafeActionClient

GOALS = 300


def succeed(goal_handle):
    goal_handle.succeed()
    return MoveToVantage.Result(success=True, message=goal_handle.request.vantage)


def test_every_goal_sent_from_a_worker_thread_gets_its_result(ros):
    node = rclpy.create_node("action_client_test")
    group = ReentrantCallbackGroup()
    server = ActionServer(node, MoveToVantage, "/action_client_test/move", succeed, callback_group=group)
    client = ThreadSafeActionClient(node, MoveToVantage, "/action_client_test/move", callback_group=group)
    executor = MultiThreadedExecutor(num_threads=4)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        assert client.wait_for_server(timeout_sec=10)
        answered = []
        for i in range(GOALS):
            accepted = threading.Event()
            future = client.send_goal_async(MoveToVantage.Goal(vantage=str(i)))
            future.add_done_callback(lambda _f, done=accepted: done.set())
            assert accepted.wait(5), f"goal {i} never acknowledged"
            done = threading.Event()
            result = future.result().get_result_async()
            result.add_done_callback(lambda _f, finished=done: finished.set())
            assert done.wait(5), f"the result of goal {i} never arrived"
            answered.append(result.result().result.message)
        assert answered == [str(i) for i in range(GOALS)]
    finally:
        executor.shutdown()
        server.destroy()
        client.destroy()
        node.destroy_node()
