"""Running nodes the same way in every executable: one-line parameter errors, clean shutdown on SIGINT/SIGTERM."""

from __future__ import annotations

import gc
import sys
from collections.abc import Callable, Iterable

import rclpy
from rclpy.executors import (
    ConditionReachedException,
    ExternalShutdownException,
    MultiThreadedExecutor,
    ShutdownException,
    TimeoutException,
)
from rclpy.node import Node
from rclpy.task import Task


class ParameterError(ValueError):
    """A parameter value the node cannot work with; reported as one line, not a traceback."""


SHUTDOWN_WAIT_S = 10.0  # the longest a callback still running at shutdown is waited for


class NodeExecutor(MultiThreadedExecutor):
    """The MultiThreadedExecutor every executable spins, with two fixes the Jazzy wheels on PyPI lack.

    A ready callback is queued on the pool once (as rclpy does since ros2/rclpy#1547): rclpy offers a queued
    task again at every wait until a pool thread starts it, so the spinning thread looped without waiting,
    holding the GIL, and queued the same task again and again (a probe: 1,159 submissions for some 350
    callbacks), the real callbacks waiting behind the copies. Shutdown also ends the pool, as rclpy does
    since ros2/rclpy#1309: an idle pool thread left behind kept the segmenter from exiting after SIGINT
    (seen on Python 3.12: the interpreter waited on it forever at exit). Both reach into rclpy 7.1's task and
    pool internals, which constraints.txt pins."""

    def _spin_once_impl(self, timeout_sec: float | None = None,
                        wait_condition: Callable[[], bool] = lambda: False) -> None:
        try:
            task, _, _ = self.wait_for_ready_callbacks(timeout_sec, None, wait_condition)
        except (ExternalShutdownException, ShutdownException, TimeoutException, ConditionReachedException):
            return
        task._executing = True  # what rclpy's wait skips: hidden from the next wait until a pool thread starts it
        self._executor.submit(self._start, task)
        self._futures.append(task)
        for done in [t for t in self._futures if t.done()]:
            self._futures.remove(done)
            done.result()  # a callback's exception ends the spin, as in rclpy

    @staticmethod
    def _start(task: Task) -> None:
        task._executing = False
        task()

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        finished = super().shutdown(timeout_sec)
        self._executor.shutdown(wait=finished)  # a callback still running is not waited for
        return finished


def run(make_nodes: Callable[[], Iterable[Node]], argv: list[str] | None = None, threads: int = 4) -> int:
    """Build nodes and spin them until SIGINT/SIGTERM; a ParameterError exits 2 with its message.

    make_nodes may be a generator yielding each node as soon as it exists: one that fails to start after
    it is made is still destroyed here. A node left for the interpreter's exit kept its DDS participant to
    the last, and the process then died of SIGSEGV now and then (seen once in CI, the grounder refusing a
    model name, with other nodes in the domain)."""
    rclpy.init(args=argv if argv is not None else sys.argv)
    nodes: list[Node] = []
    executor = NodeExecutor(num_threads=threads)
    try:
        for node in make_nodes():
            nodes.append(node)
        for node in nodes:
            executor.add_node(node)
        # What starting made (modules, the model, the world) lives as long as the process. Left to the
        # collector, every full collection scanned it: 0.5 s in the grounder (450,000 objects), 0.06-0.12 s
        # in the segmenter, stalling every thread of the process while a request waited.
        gc.collect()
        gc.freeze()
        executor.spin()
    except ParameterError as err:
        print(f"error: {err}", file=sys.stderr, flush=True)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        # rclpy raises RCLError, not ExternalShutdownException, where another thread shut the context down
        # between the executor's check and its wait set (the grounder's signal thread did, in a CI run).
        if executor.context.ok():
            raise
    finally:
        executor.shutdown(timeout_sec=SHUTDOWN_WAIT_S)
        for node in nodes:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        gc.collect()  # a node whose constructor failed is garbage in a cycle: it goes now, not at exit
        if rclpy.ok():
            rclpy.shutdown()
    return 0
