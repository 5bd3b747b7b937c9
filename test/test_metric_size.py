"""Whole-object size words read from measured sizes: which words count, what they say, and the selector's use."""

import numpy as np
import pytest
from test_selector import FakeModel, FakeRobot, ask

from snare_ros.metric_size import SizeClaim, size_claims, size_probabilities
from snare_ros.robots import SeenObject


def said(text: str) -> list[tuple[str, int]]:
    return [(c.dimension, c.direction) for c in size_claims(text)]


@pytest.mark.parametrize("text,claims", [
    ("the taller mug", [("height", 1)]),
    ("THE BIGGER ONE!", [("size", 1)]),
    ("the tall thin vase", [("height", 1), ("width", -1)]),
    ("the smallest, narrowest one", [("size", -1), ("width", -1)]),
    ("a little bigger than the other", [("size", 1)]),
    ("the little one", [("size", -1)]),
    ("big, big, bigger", [("size", 1)]),
    ("not the taller one", [("height", -1)]),
    ("the one that isn't tall", [("height", -1)]),
    ("the taller one with a handle", [("height", 1)]),
    ("the mug with the bigger handle", []),
    ("the chair whose legs are longer", []),
    ("the chest without big drawers", []),
    ("the mug with a handle, the shorter one", [("height", -1)]),
    ("the red mug", []),
    ("", []),
])
def test_size_words_about_the_whole_object_count_and_part_words_do_not(text, claims):
    assert said(text) == claims


def test_a_measured_difference_decides_by_its_ratio():
    taller = [SizeClaim("height", 1, "taller")]
    p = size_probabilities(taller, np.array([[0.1, 0.1, 0.10], [0.1, 0.1, 0.125]]))
    assert p[1] == pytest.approx(0.90, abs=0.01)
    same = size_probabilities(taller, np.array([[0.1, 0.1, 0.1], [0.1, 0.1, 0.1]]))
    assert same == pytest.approx([0.5, 0.5])
    smallest = size_probabilities([SizeClaim("size", -1, "smallest")],
                                  np.array([[0.1, 0.1, 0.1], [0.05, 0.06, 0.07], [0.2, 0.1, 0.1]]))
    assert int(np.argmax(smallest)) == 1 and smallest.sum() == pytest.approx(1.0)
    wider = size_probabilities([SizeClaim("width", 1, "wider")], np.array([[0.05, 0.2, 0.1], [0.15, 0.15, 0.3]]))
    assert int(np.argmax(wider)) == 0  # the longer side of the footprint


@pytest.mark.parametrize("sizes", [np.array([[0.1, 0.1, 0.1], [0.1, 0.0, 0.1]]),
                                   np.array([[0.1, 0.1, np.nan], [0.1, 0.1, 0.1]]), np.zeros((2, 2))])
def test_no_claim_or_an_unusable_size_says_nothing(sizes):
    assert size_probabilities([SizeClaim("height", 1, "taller")], sizes) is None
    assert size_probabilities([], np.ones((2, 3))) is None


class SizedRobot(FakeRobot):
    """FakeRobot whose object i is i x 10 cm tall (object 2 the taller), or unmeasured."""

    measured: bool = True

    def look(self, leave_for: str | None = None) -> list[SeenObject]:
        return [SeenObject(o.id, o.crop, o.position, o.box, (0.1, 0.1, 0.1 * o.id) if self.measured else None)
                for o in super().look()]


def test_the_selector_weighs_the_measured_size_with_the_views():
    model = FakeModel(scores={1: 1.5, 2: 1.0})  # the views favour object 1
    answer, _ = ask("the taller box", robot=SizedRobot(), model=model)
    assert answer.chosen_id == 2 and "taller: measured sizes taken into account" in answer.message
    off, _ = ask("the taller box", robot=SizedRobot(), model=model, metric_size=False)
    assert off.chosen_id == 1 and "measured" not in off.message
    plain, _ = ask("the red box", robot=SizedRobot(), model=model)
    assert plain.chosen_id == 1 and plain.probabilities == pytest.approx([0.6, 0.4])
    unmeasured = SizedRobot()
    unmeasured.measured = False
    blind, _ = ask("the taller box", robot=unmeasured, model=model)
    assert blind.chosen_id == 1 and "measured" not in blind.message


def test_on_the_simulated_robot_taller_and_shorter_follow_the_measured_heights():
    """Two boxes alike but for height: the segmenter measures them, the shipped model alone cannot tell."""
    from snare_ros.models import load_grounding_model
    from snare_ros.referent import ReferentSelector, SelectorConfig
    from snare_ros.robots.sim_robot import SimRobot
    from snare_ros.sim.scene import Scene, SceneObject
    from snare_ros.sim.world import SimWorld

    grey = (0.6, 0.6, 0.6)
    world = SimWorld()
    try:
        world.load_scene(Scene((SceneObject("short_box", 0.5, -0.085, size=(0.06, 0.06, 0.06), color=grey),
                                SceneObject("tall_box", 0.5, 0.085, size=(0.06, 0.06, 0.15), color=grey))))
        robot, model = SimRobot(world), load_grounding_model()
        for text, expected_y in (("the taller box", 0.085), ("the shorter box", -0.085)):
            robot.new_scene()
            answer = ReferentSelector(model, SelectorConfig()).answer(text, robot)
            assert answer.chosen_position[1] == pytest.approx(expected_y, abs=0.03), answer.message
            assert max(answer.probabilities) > 0.9 and "measured sizes" in answer.message
    finally:
        world.close()
