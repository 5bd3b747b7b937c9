"""The grounder node's parameters, in this process and before it configures (no model): declared from
GrounderConfig and SelectorConfig, checked when set, applied to the selectors and the robot adapter after."""

import pytest
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.parameter import Parameter

from snare_ros.grounder_node import GrounderConfig, GrounderNode
from snare_ros.node_runner import ParameterError
from snare_ros.parameters import schema
from snare_ros.referent import SECOND_VANTAGES, SelectorConfig
from snare_ros.robots.ros_robot import RosRobot


@pytest.fixture
def node(ros):
    made = GrounderNode()
    yield made
    made.destroy_node()


def test_every_parameter_is_declared_from_the_configs_with_their_defaults(node):
    assert GrounderNode.CONFIGS == (GrounderConfig, SelectorConfig)
    declared = {name: node.get_parameter(name).value for name in
                (e.name for config in GrounderNode.CONFIGS for e in schema(config))}
    assert declared["second_vantages"] == list(SECOND_VANTAGES) and declared["view_policy"] == "fixed"
    assert declared["autostart"] is True and declared["view_timeout"] == 10.0
    assert node.describe_parameter("checkpoint").read_only and not node.describe_parameter("num_views").read_only
    assert node.describe_parameter("num_views").integer_range[0].to_value == 8
    assert node.selector_config.value == SelectorConfig() and node.config.value == GrounderConfig()


def test_a_selector_change_is_checked_then_drops_the_cached_selectors(node):
    node.selectors[()] = "a selector built for the old settings"
    refused = node.set_parameters([Parameter("view_policy", value="greedy")])[0]
    assert not refused.successful and "view_policy must be one of" in refused.reason
    assert node.selectors and node.selector_config.value.policy == "fixed"
    assert node.set_parameters([Parameter("num_views", value=1)])[0].successful
    assert node.selector_config.value.num_views == 1 and node.selectors == {}


def test_timeouts_reach_the_robot_adapter_and_start_up_settings_stay(node):
    node.robot = RosRobot(node, ReentrantCallbackGroup(), node.check_running, 10.0, 60.0)
    try:
        assert node.set_parameters([Parameter("view_timeout", value=3.0), Parameter("move_timeout", value=5.0)])[0] \
            .successful
        assert (node.robot.view_timeout, node.robot.move_timeout) == (3.0, 5.0)
        for name, value in (("seed", 3), ("checkpoint", "/etc/passwd"), ("model", "match"), ("view_fusion", "scores"),
                            ("autostart", False)):
            assert not node.set_parameters([Parameter(name, value=value)])[0].successful, name
        assert node.config.value.seed == 0
    finally:
        node.robot.destroy()


def test_a_view_fusion_it_does_not_know_is_a_one_line_parameter_error(node):
    with pytest.raises(ParameterError, match="cannot load the grounding model: fusion must be one of"):
        node.load_model("", "lagor", "vote")
