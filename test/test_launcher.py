"""The launcher's command line and the parameter files it passes: the README starts the whole pipeline with no
node names; a namespace moves a pipeline, and its parameter files still apply."""

import pytest
import yaml
from rclpy.node import Node

from snare_ros.executables import ENTRY_POINTS, NODES
from snare_ros.launcher import PIPELINE, config_dir, parse_args


def test_no_node_names_start_the_whole_pipeline():
    args = parse_args(["--log-dir", "outputs/logs"])
    assert args.nodes == list(PIPELINE)
    assert str(args.log_dir) == "outputs/logs"


def test_named_nodes_start_in_the_order_given():
    assert parse_args(["segmenter", "sim"]).nodes == ["segmenter", "sim"]


def test_an_unknown_node_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exit_info:
        parse_args(["sim", "planner"])
    assert exit_info.value.code == 2
    assert "unknown node planner" in capsys.readouterr().err



def test_a_namespace_must_be_absolute(capsys):
    assert parse_args(["--namespace", "/robot1"]).namespace == "/robot1"
    with pytest.raises(SystemExit):
        parse_args(["--namespace", "robot1"])
    assert "absolute namespace" in capsys.readouterr().err


@pytest.mark.parametrize("file,node", [("sim.yaml", "sim"), ("sim.yaml", "camera"), ("sim.yaml", "arm"),
                                       ("segmenter.yaml", "segmenter")])
@pytest.mark.parametrize("namespace", ["/", "/robot1"])
def test_parameter_files_apply_in_any_namespace(ros, file, node, namespace):
    path = config_dir() / file
    made = Node(node, namespace=namespace, cli_args=["--ros-args", "--params-file", str(path)],
                automatically_declare_parameters_from_overrides=True)
    try:
        keyed = next(v for k, v in yaml.safe_load(path.read_text()).items() if k.rsplit("/", 1)[-1] == node)
        assert [name for name in keyed["ros__parameters"] if not made.has_parameter(name)] == []
    finally:
        made.destroy_node()


def test_every_node_executable_is_a_console_script_the_launcher_can_start():
    assert set(PIPELINE) <= set(NODES) and set(NODES) < set(ENTRY_POINTS)
