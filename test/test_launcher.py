"""The launcher's command line: the README starts the whole pipeline with no node names."""

import pytest

from snare_ros.launcher import PIPELINE, parse_args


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
