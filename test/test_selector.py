"""ReferentSelector against the real simulator, segmenter and shipped model, in one process."""

import pytest

from snare_ros.episodes import SimRobot
from snare_ros.launcher import config_dir
from snare_ros.models import load_grounding_model
from snare_ros.referent import ReferentSelector, SelectorConfig, Status
from snare_ros.sim.scene import Scene
from snare_ros.sim.world import DEFAULT_VANTAGES, SimWorld

AZIMUTHS = {n: v.azimuth_deg for n, v in DEFAULT_VANTAGES.items()}


@pytest.fixture(scope="module")
def robot():
    world = SimWorld()
    world.load_scene(Scene.load(config_dir() / "scenes" / "two_blocks.json"))
    yield SimRobot(world)
    world.close()


@pytest.fixture(scope="module")
def model():
    return load_grounding_model()


def red_box_id(robot: SimRobot) -> int:
    robot.move("initial")
    return min(robot.look(), key=lambda o: o.position[1]).id  # the red box stands at y = -0.08


def test_two_views_of_two_objects(robot, model):
    robot.new_scene()
    expected = red_box_id(robot)
    answer = ReferentSelector(model, SelectorConfig(azimuths=AZIMUTHS)).answer("the red box", robot)
    assert answer.status in (Status.OK, Status.UNSURE), answer.message
    assert answer.chosen_id == expected and answer.vantages == ["initial", "left_high"]
    assert len(answer.probabilities) == 2 and len(answer.estimated_views) == 4


def test_next_best_view_answers_without_moving_when_confident(robot, model):
    config = SelectorConfig(policy="next-best-view", second_vantages=("far_left", "left"), azimuths=AZIMUTHS,
                            stop_confidence=0.0)
    robot.new_scene()
    answer = ReferentSelector(model, config).answer("the red box", robot)
    assert answer.vantages == ["initial"] and "confident enough" in answer.message
    config = SelectorConfig(policy="next-best-view", second_vantages=("far_left", "left"), azimuths=AZIMUTHS,
                            stop_confidence=1.01)
    steps = {name: round((AZIMUTHS[name] - AZIMUTHS["initial"]) / 45) for name in ("far_left", "left")}
    best = max(steps, key=lambda name: model.view_gain(steps[name]))  # the checkpoint's second-view gains
    assert ReferentSelector(model, config).answer("the red box", robot).vantages == ["initial", best]


def test_an_unknown_vantage_answers_from_one_view(robot, model):
    robot.new_scene()
    config = SelectorConfig(fixed_vantage="nowhere", azimuths=AZIMUTHS)
    answer = ReferentSelector(model, config).answer("the blue can", robot)
    assert answer.status == Status.VANTAGE_UNREACHABLE and answer.vantages == ["initial"]
    assert "nowhere unreachable" in answer.message and robot.times.refused == ["nowhere"]


def test_status_numbers_match_the_message_constants():
    from snare_msgs.msg import GroundingResult

    for status in Status:
        assert getattr(GroundingResult, f"STATUS_{status.name}") == status.value


def test_an_answer_says_where_its_time_went(robot, model):
    """The in-process half of benchmarks/pipeline.py: robot stages in SimRobot, the model's in the Answer."""
    robot.new_scene()
    answer = ReferentSelector(model, SelectorConfig(azimuths=AZIMUTHS)).answer("the red box", robot)
    assert answer.timings.encoding > 0 and answer.timings.head > 0
    assert answer.timings.encoding + answer.timings.head == pytest.approx(answer.model_time)
    times = robot.times
    assert times.rendering > 0 and times.segmentation > 0 and times.motion_sim_s > 0
    assert times.frame_wait == times.transport == times.arm_wait == 0.0
