"""The shared node runner with the slowest start-up: a grounder stopped while it loads its model exits cleanly."""

import signal
import subprocess
import sys
import time

import pytest

from snare_ros.launcher import node_env

pytestmark = pytest.mark.integration


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_the_grounder_configures_exits_cleanly(tmp_path, sig):
    log = tmp_path / "grounder.log"
    with log.open("w") as out:
        process = subprocess.Popen([sys.executable, "-m", "snare_ros.grounder_node"], env=node_env(), stdout=out,
                                   stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 60
        while "configuring: loading" not in log.read_text():
            assert time.monotonic() < deadline and process.poll() is None, log.read_text()
            time.sleep(0.05)
        process.send_signal(sig)
        assert process.wait(60) == 0, log.read_text()
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert "Traceback" not in log.read_text() and "ready:" not in log.read_text()


LIVE_NODES_AFTER_MAIN = """
import gc, sys
from importlib import import_module
from rclpy.node import Node
module, function = sys.argv[1].split(":")
code = getattr(import_module(module), function)(["node", "--ros-args", "-p", sys.argv[2]])
gc.collect()
live = 0
for obj in gc.get_objects():
    if isinstance(obj, Node):
        try:
            obj.get_name()
            live += 1
        except Exception:  # InvalidHandle: destroyed
            pass
print(code, live)
"""


@pytest.mark.parametrize("main,parameter", [
    ("snare_ros.grounder_node:main", "model:=transformer"),  # made, then fails to configure
    ("snare_ros.bringup:sim_main", "use_sim_time:=true"),  # made, then refused by the executable
    ("snare_ros.bringup:sim_main", "scene_file:=/nonexistent.yaml"),  # refused in its constructor
])
def test_a_node_that_fails_to_start_is_destroyed_before_the_process_exits(main, parameter):
    """A grounder left alive for the interpreter's exit (its DDS participant with it) died of SIGSEGV in CI."""
    done = subprocess.run([sys.executable, "-c", LIVE_NODES_AFTER_MAIN, main, parameter], env=node_env(),
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split()[-2:] == ["2", "0"], done.stdout + done.stderr[-2000:]


def test_the_executor_shutdown_ends_its_thread_pool():
    """An idle pool thread left running once kept an executable from exiting after SIGINT (Python 3.12)."""
    import threading

    import rclpy
    from rclpy.context import Context

    from snare_ros.node_runner import NodeExecutor

    def pool_threads() -> set[threading.Thread]:
        return {t for t in threading.enumerate() if t.name.startswith("ThreadPoolExecutor")}

    context = Context()
    rclpy.init(context=context)
    before = pool_threads()
    try:
        node = rclpy.create_node("pool_test", context=context)
        node.create_timer(0.01, lambda: None)
        executor = NodeExecutor(num_threads=2, context=context)
        executor.add_node(node)
        for _ in range(10):
            executor.spin_once(timeout_sec=0.1)
        assert pool_threads() - before, "the timer's callbacks ran on no pool thread"
        assert executor.shutdown(timeout_sec=5.0)
        assert not pool_threads() - before
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_the_executor_queues_each_ready_callback_once():
    """rclpy's MultiThreadedExecutor offers a queued callback again at every wait until a pool thread starts it:
    the spinning thread queued copies while it held the GIL, and frames waited behind them (ros2/rclpy#1547)."""
    import rclpy
    from rclpy.context import Context

    from snare_ros.node_runner import NodeExecutor

    context = Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("queue_test", context=context)
        ran = []
        node.create_timer(0.005, lambda: ran.append(time.sleep(0.002)))
        executor = NodeExecutor(num_threads=2, context=context)
        submitted = []
        submit = executor._executor.submit
        executor._executor.submit = lambda *args: submitted.append(args) or submit(*args)
        executor.add_node(node)
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        assert executor.shutdown(timeout_sec=5.0)
        assert len(ran) > 50, "the timer hardly ran"
        # the last one queued may meet the shutdown instead of its callback
        assert len(submitted) <= len(ran) + 1, f"{len(submitted)} submissions for {len(ran)} callbacks"
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
