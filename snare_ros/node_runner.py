"""Running nodes the same way in every executable: one-line parameter errors, clean shutdown on SIGINT/SIGTERM."""

from __future__ import annotations

import gc
import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node


class ParameterError(ValueError):
    """A parameter value the node cannot work with; reported as one line, not a traceback."""


SHUTDOWN_WAIT_S = 10.0  # the longest a callback still running at shutdown is waited for


class ClosingExecutor(MultiThreadedExecutor):
    """A MultiThreadedExecutor whose shutdown also ends its thread pool, as rclpy does since ros2/rclpy#1309
    (not in the Jazzy wheels on PyPI): an idle pool thread left behind kept the segmenter from exiting after
    SIGINT (seen on Python 3.12: the interpreter waited on it forever at exit)."""

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        finished = super().shutdown(timeout_sec)
        self._executor.shutdown(wait=finished)  # a callback still running is not waited for
        return finished


def run(make_nodes: Callable[[], Sequence[Node]], argv: list[str] | None = None, threads: int = 4) -> int:
    """Build nodes and spin them until SIGINT/SIGTERM; a ParameterError exits 2 with its message."""
    rclpy.init(args=argv if argv is not None else sys.argv)
    nodes: Sequence[Node] = ()
    executor = ClosingExecutor(num_threads=threads)
    try:
        nodes = make_nodes()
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
        if rclpy.ok():
            rclpy.shutdown()
    return 0
