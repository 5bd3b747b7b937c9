"""Running nodes the same way in every executable: declared parameters, clean shutdown on SIGINT/SIGTERM."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node


class ParameterError(ValueError):
    """A parameter value the node cannot work with; reported as one line, not a traceback."""


def declare(node: Node, name: str, default, description: str, minimum=None, maximum=None,
            read_only: bool = False):
    """Declare a parameter with a description (and range) and return its value."""
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if minimum is not None:
        if isinstance(default, int) and not isinstance(default, bool):
            descriptor.integer_range = [IntegerRange(from_value=int(minimum), to_value=int(maximum), step=1)]
        else:
            descriptor.floating_point_range = [FloatingPointRange(from_value=float(minimum),
                                                                  to_value=float(maximum))]
    try:
        value = node.declare_parameter(name, default, descriptor).value
    except Exception as err:  # rclpy raises several types for out-of-range or mistyped overrides
        raise ParameterError(f"parameter {name!r}: {err}") from err
    return value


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
