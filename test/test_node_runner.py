"""The shared node runner: a signal that arrives while nodes are still being built is a clean shutdown."""

import subprocess
import sys

SCRIPT = """
import rclpy
from rclpy.node import Node
from std_msgs.msg import String
from snare_ros.node_runner import run

def make_nodes():
    node = Node("half_built")
    # What rclpy's SIGINT handler does when Ctrl-C lands while C code runs in a slow start-up (the grounder
    # loading its model): the context is shut down before Python sees a KeyboardInterrupt.
    rclpy.shutdown()
    node.create_subscription(String, "/snare/expression", lambda msg: None, 10)
    return [node]

raise SystemExit(run(make_nodes, []))
"""


def test_a_signal_during_start_up_exits_cleanly():
    done = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
