"""Config dataclasses as node parameters: declared from the schema (snare_ros.parameters), kept current at run time.

declare_config() declares every parameter of a config on a node and builds the config from the values the node
was started with. A change at run time is checked by building the new config in the on-set callback; the node
hears of it in the post-set callback, where side effects belong (as in ros2/demos). Fields that may not change
are declared read-only, so ROS itself refuses to set them after start-up.

    settings = ConfigParameters(node, CameraSettings, on_change=lambda new, names: ...)
    settings.value.rate_hz
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Generic, TypeVar

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node

from snare_ros.node_runner import ParameterError
from snare_ros.parameters import Entry, build, ros_value, schema

T = TypeVar("T")


def descriptor(entry: Entry) -> ParameterDescriptor:
    spec = entry.spec
    result = ParameterDescriptor(description=spec.description, read_only=not spec.runtime)
    if spec.minimum is not None:
        if isinstance(entry.default, int) and not isinstance(entry.default, bool):
            result.integer_range = [IntegerRange(from_value=int(spec.minimum), to_value=int(spec.maximum), step=1)]
        else:
            result.floating_point_range = [FloatingPointRange(from_value=float(spec.minimum),
                                                              to_value=float(spec.maximum))]
    return result


def declare_config(node: Node, config_type: type[T]) -> T:
    """Declare every parameter of config_type on node; the config built from the values it was started with.

    A value the node cannot work with (wrong type, out of range, refused by the dataclass) is a ParameterError:
    the node runner prints it as one line and exits 2.
    """
    values = {}
    for entry in schema(config_type):
        try:
            values[entry.name] = node.declare_parameter(entry.name, ros_value(entry.default), descriptor(entry)).value
        except Exception as err:  # rclpy raises several types for out-of-range or mistyped overrides
            raise ParameterError(f"parameter {entry.name!r}: {err}") from err
    try:
        return build(config_type, values)
    except ValueError as err:
        raise ParameterError(str(err)) from err


class ConfigParameters(Generic[T]):
    """A config dataclass as a node's parameters, kept current as they change at run time.

    on_change(new config, names of the changed parameters) runs after a change was set; it is where a node
    acts on it (reloads a scene, resets a timer). Parameters of other configs on the same node pass untouched.
    """

    def __init__(self, node: Node, config_type: type[T],
                 on_change: Callable[[T, set[str]], None] | None = None) -> None:
        self.config_type, self.on_change = config_type, on_change
        self.names = {e.name for e in schema(config_type)}
        self.value: T = declare_config(node, config_type)
        node.add_on_set_parameters_callback(self._check)
        node.add_post_set_parameters_callback(self._apply)

    def _ours(self, params) -> dict[str, Any]:
        return {p.name: p.value for p in params if p.name in self.names}

    def _check(self, params) -> SetParametersResult:
        try:
            build(self.config_type, self._ours(params), self.value)
        except ValueError as err:
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    def _apply(self, params) -> None:
        changed = self._ours(params)
        if changed:
            self.value = build(self.config_type, changed, self.value)
            if self.on_change is not None:
                self.on_change(self.value, set(changed))
