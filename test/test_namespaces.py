"""Two pipelines under two namespaces on one ROS domain (two robots, one network): each answers from its own
table, and nothing one publishes reaches the other."""

import math
from contextlib import ExitStack
from dataclasses import replace

import pytest
from snare_msgs.msg import GroundingResult as Result

from snare_ros.launcher import config_dir
from snare_ros.probe import nearest_object
from snare_ros.sim.scene import Scene, read_scene_file

pytestmark = pytest.mark.integration

TWO_BLOCKS = str(config_dir() / "scenes" / "two_blocks.json")


@pytest.fixture(scope="module")
def robots(ros, tmp_path_factory, start_pipeline):
    """/robot1 with the two blocks, /robot2 with the same blocks swapped left for right."""
    scenes = tmp_path_factory.mktemp("scenes")
    blocks = read_scene_file(TWO_BLOCKS, [str(config_dir() / "scenes")])
    swapped = scenes / "swapped.json"
    swapped.write_text(Scene(tuple(replace(o, y=-o.y) for o in blocks.objects)).to_json())
    logs = tmp_path_factory.mktemp("logs")
    with ExitStack() as stack:
        first = stack.enter_context(start_pipeline(logs / "robot1", "user1", namespace="/robot1"))
        second = stack.enter_context(start_pipeline(logs / "robot2", "user2", namespace="/robot2", sim={
            "scene_file": str(swapped), "scene_dirs": [str(config_dir() / "scenes"), str(scenes)]}))
        yield first.client, second.client


def test_each_robot_answers_from_its_own_table_and_hears_only_its_own_answers(robots):
    for client in robots:
        client.reset_segmenter()
    truths = [client.objects() for client in robots]
    assert truths[0]["red_box"]["position"][1] == pytest.approx(-truths[1]["red_box"]["position"][1], abs=0.01)
    answers = [client.ask("the red box")[0] for client in robots]
    for client, answer, truth in zip(robots, answers, truths, strict=True):
        assert answer.status in (Result.STATUS_OK, Result.STATUS_UNSURE), answer.message
        assert nearest_object(truth, answer.chosen_position) == "red_box", answer.message
        client.spin_until(lambda c=client, a=answer: a.request_id in [r.request_id for r in c.results], 10,
                          "the answer on the namespace's referent topic")
        assert [r.request_id for r in client.results] == [answer.request_id]  # nothing of the other robot's
        # Within the box's own size of its centre: the position is of the surface the camera sees, and the
        # two robots' cameras are not mirrored as their tables are.
        seen, placed = (answer.chosen_position.x, answer.chosen_position.y), truth["red_box"]["position"][:2]
        assert math.dist(seen, placed) < 0.04, (seen, placed)
