"""Node parameters declared from config dataclasses: one schema, with the defaults in one place.

A config field becomes a ROS parameter when it is made with described(): its description, range and whether it
may change while the node runs sit beside its default. declare_config() declares every such field of a config
dataclass (a field that is itself a config dataclass is flattened into the same names) and builds the config from
the values the node was started with. A change at run time is checked by building the new config in the on-set
callback (the dataclass's own __post_init__ checks, the ranges); the node hears of it in the post-set callback,
where side effects belong (as in ros2/demos). Fields that may not change are declared read-only, so ROS itself
refuses to set them after start-up.

    @dataclass(frozen=True)
    class CameraSettings:
        rate_hz: float = described(5.0, "Frames per second", 0.01, 120.0, runtime=True)

    settings = ConfigParameters(node, CameraSettings, on_change=lambda new, names: ...)
    settings.value.rate_hz
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from functools import cache
from typing import Any, Generic, TypeVar

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node

from snare_ros.node_runner import ParameterError

T = TypeVar("T")
SPEC_KEY = "snare_ros.parameter"


@dataclass(frozen=True)
class Spec:
    """What a config field says about itself as a parameter."""

    description: str
    minimum: float | None = None
    maximum: float | None = None
    runtime: bool = False  # may change while the node runs
    name: str | None = None  # the parameter's name, where it is not the field's
    shown: str | None = None  # how documentation names a default that depends on the machine (a path)


def described(default: Any, description: str, minimum: float | None = None, maximum: float | None = None, *,
              runtime: bool = False, name: str | None = None, shown: str | None = None) -> Any:
    """A dataclass field that is also a node parameter (lists as tuples: a dataclass default must not be mutable)."""
    if isinstance(default, list):
        raise TypeError("a parameter's default list must be a tuple")
    spec = Spec(description, minimum, maximum, runtime, name, shown)
    return dataclasses.field(default=default, metadata={SPEC_KEY: spec})


@dataclass(frozen=True)
class Entry:
    """One parameter of a config: its name, where it lives in the config, its default and spec."""

    name: str
    path: tuple[str, ...]
    default: Any
    spec: Spec


@cache
def schema(config_type: type) -> tuple[Entry, ...]:
    """Every parameter of a config dataclass, nested configs flattened; a name used twice is a TypeError."""
    entries = tuple(_entries(config_type, ()))
    names = [e.name for e in entries]
    doubled = sorted({n for n in names if names.count(n) > 1})
    if doubled:
        raise TypeError(f"{config_type.__name__}: parameter names used twice: {', '.join(doubled)}")
    return entries


def _entries(config_type: type, path: tuple[str, ...]) -> Iterable[Entry]:
    hints = typing.get_type_hints(config_type)
    for f in dataclasses.fields(config_type):
        if dataclasses.is_dataclass(hints[f.name]):
            yield from _entries(hints[f.name], (*path, f.name))
        elif SPEC_KEY in f.metadata:
            spec: Spec = f.metadata[SPEC_KEY]
            yield Entry(spec.name or f.name, (*path, f.name), f.default, spec)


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


def ros_value(value: Any) -> Any:
    """The value as a ROS parameter takes it (tuples as lists)."""
    return list(value) if isinstance(value, tuple) else value


def build(config_type: type[T], values: Mapping[str, Any], base: T | None = None) -> T:
    """The config with the given parameter values (by parameter name) over base (default: the defaults).

    ValueError when a value is out of its range or the dataclass refuses the combination.
    """
    by_name = {e.name: e for e in schema(config_type)}
    unknown = sorted(set(values) - set(by_name))
    if unknown:
        raise ValueError(f"{config_type.__name__} has no parameter {', '.join(unknown)}")
    updates: dict[tuple[str, ...], Any] = {}
    for name, value in values.items():
        entry = by_name[name]
        updates[entry.path] = _checked(entry, value)
    return _replace(base if base is not None else config_type(), updates, ())


def _checked(entry: Entry, value: Any) -> Any:
    default, spec = entry.default, entry.spec
    if isinstance(default, tuple):
        value = tuple(value)
    elif isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if type(value) is not type(default):
        raise ValueError(f"{entry.name} must be a {type(default).__name__}, got {value!r}")
    if spec.minimum is not None and not spec.minimum <= value <= spec.maximum:
        raise ValueError(f"{entry.name} must be in [{spec.minimum:g}, {spec.maximum:g}], got {value!r}")
    return value


def _replace(config: Any, updates: Mapping[tuple[str, ...], Any], prefix: tuple[str, ...]) -> Any:
    changes = {}
    for f in dataclasses.fields(config):
        path = (*prefix, f.name)
        if path in updates:
            changes[f.name] = updates[path]
        elif any(p[:len(path)] == path for p in updates) and dataclasses.is_dataclass(getattr(config, f.name)):
            changes[f.name] = _replace(getattr(config, f.name), updates, path)
    return dataclasses.replace(config, **changes) if changes else config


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


def check_values(config_types: Iterable[type], values: Mapping[str, Any]) -> list[str]:
    """What is wrong with a parameter file's values for a node with these configs (empty: nothing)."""
    names = {e.name: t for t in config_types for e in schema(t)}
    problems = [f"{name}: not a parameter of this node" for name in sorted(set(values) - set(names))]
    by_type: dict[type, dict[str, Any]] = {}
    for name, value in values.items():
        if name in names:
            by_type.setdefault(names[name], {})[name] = value
    for config_type, ours in by_type.items():
        try:
            build(config_type, ours)
        except ValueError as err:
            problems.append(str(err))
    return problems
