"""The parameter schema: config dataclasses whose fields say what they are as node parameters. Imports no ROS.

A config field becomes a node parameter when it is made with described(): its description, range and whether it
may change while the node runs sit beside its default, the one place the default lives. A field that is itself a
config dataclass is flattened into the same names. build() makes a config from parameter values, checking types,
ranges and the dataclass's own __post_init__; snare_ros.ros_parameters declares a config on a node with it.

    @dataclass(frozen=True)
    class CameraSettings:
        rate_hz: float = described(5.0, "Frames per second", 0.01, 120.0, runtime=True)
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import cache
from typing import Any, TypeVar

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
