"""Running nodes the same way in every executable: one-line parameter errors, clean shutdown on SIGINT/SIGTERM."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node


class ParameterError(ValueError):
    """A parameter value the node cannot work with; reported as one line, not a traceback."""


def run(make_nodes: Callable[[], Sequence[Node]], argv: list[str] | None = None, threads: int = 4) -> int:
    """Build nodes and spin them until SIGINT/SIGTERM; a ParameterError exits 2 with its message."""
    rclpy.init(args=argv if argv is not None else sys.argv)
    nodes: Sequence[Node] = ()
    try:
        nodes = make_nodes()
        executor = MultiThreadedExecutor(num_threads=threads)
        for node in nodes:
            executor.add_node(node)
        executor.spin()
    except ParameterError as err:
        print(f"error: {err}", file=sys.stderr, flush=True)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for node in nodes:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0
