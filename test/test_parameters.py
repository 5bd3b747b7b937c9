"""The parameter schema: declared from dataclasses, checked on set, applied after set, read-only where fixed."""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter

from snare_ros.node_runner import ParameterError
from snare_ros.parameters import build, check_values, described, schema
from snare_ros.ros_parameters import ConfigParameters, declare_config

NODE_NAMES = (f"schema_test_{i}" for i in itertools.count())


@dataclass(frozen=True)
class Inner:
    ratio: float = described(0.5, "A share", 0.0, 1.0, runtime=True)
    pixels: int = described(80, "Smallest size", 1, 1000, name="min_pixels")


@dataclass(frozen=True)
class Outer:
    mode: str = described("fixed", "How to choose", runtime=True)
    names: tuple[str, ...] = described(("a", "b"), "Options", runtime=True)
    inner: Inner = field(default_factory=Inner)
    cache: dict = field(default_factory=dict)  # not a parameter

    def __post_init__(self) -> None:
        if self.mode not in ("fixed", "random"):
            raise ValueError(f"mode must be fixed or random, got {self.mode!r}")


@pytest.fixture
def node(ros):
    made = Node(next(NODE_NAMES))
    yield made
    made.destroy_node()


def node_with(**overrides) -> Node:
    return Node(next(NODE_NAMES), parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()])


def test_schema_flattens_nested_configs_and_skips_plain_fields():
    assert [(e.name, e.path) for e in schema(Outer)] == [
        ("mode", ("mode",)), ("names", ("names",)), ("ratio", ("inner", "ratio")),
        ("min_pixels", ("inner", "pixels"))]


def test_a_name_used_twice_is_refused():
    @dataclass(frozen=True)
    class Twice:
        a: int = described(1, "first", name="x")
        b: int = described(2, "second", name="x")

    with pytest.raises(TypeError, match="used twice: x"):
        schema(Twice)


def test_build_applies_values_by_parameter_name_and_checks_them():
    config = build(Outer, {"min_pixels": 5, "names": ["c"], "ratio": 1})
    assert (config.inner.pixels, config.names, config.inner.ratio) == (5, ("c",), 1.0)
    assert build(Outer, {}) == Outer()
    with pytest.raises(ValueError, match=r"ratio must be in \[0, 1\]"):
        build(Outer, {"ratio": 2.0})
    with pytest.raises(ValueError, match="mode must be fixed or random"):
        build(Outer, {"mode": "other"})
    with pytest.raises(ValueError, match="min_pixels must be a int"):
        build(Outer, {"min_pixels": "many"})
    with pytest.raises(ValueError, match="no parameter nope"):
        build(Outer, {"nope": 1})


def test_declare_config_reads_overrides_and_reports_bad_ones_as_parameter_errors(ros):
    made = node_with(min_pixels=7, mode="random")
    try:
        config = declare_config(made, Outer)
        assert (config.inner.pixels, config.mode) == (7, "random")
        described_ = made.describe_parameter("min_pixels")
        assert described_.description == "Smallest size" and described_.read_only
        assert described_.integer_range[0].to_value == 1000
    finally:
        made.destroy_node()
    for bad in ({"mode": "other"}, {"min_pixels": 0}, {"ratio": "high"}):
        made = node_with(**bad)
        try:
            with pytest.raises(ParameterError, match=next(iter(bad))):
                declare_config(made, Outer)
        finally:
            made.destroy_node()


def test_run_time_changes_are_checked_then_applied_and_fixed_ones_refused(node):
    heard = []
    settings = ConfigParameters(node, Outer, on_change=lambda config, names: heard.append((config.mode, names)))
    assert node.set_parameters([Parameter("mode", value="random")])[0].successful
    assert settings.value.mode == "random" and heard == [("random", {"mode"})]
    refused = node.set_parameters([Parameter("mode", value="other")])[0]
    assert not refused.successful and "mode must be fixed or random" in refused.reason
    assert settings.value.mode == "random" and len(heard) == 1
    assert not node.set_parameters([Parameter("min_pixels", value=9)])[0].successful  # read-only
    assert settings.value.inner.pixels == 80
    node.declare_parameter("other_config_value", 1)
    assert node.set_parameters([Parameter("other_config_value", value=2)])[0].successful
    assert len(heard) == 1


def test_check_values_lists_every_problem_of_a_parameter_file():
    assert check_values([Outer], {"mode": "fixed", "ratio": 0.2}) == []
    problems = check_values([Outer], {"mode": "fixed", "ratio": 3.0, "typo": 1})
    assert problems == ["typo: not a parameter of this node", "ratio must be in [0, 1], got 3.0"]
