"""The grounder's library decisions: expression cleaning, the view policies, the debug image."""

import random

import numpy as np
import pytest

from snare_ros.debug_image import debug_image
from snare_ros.policies import FixedPolicy, NextBestView, RandomPolicy, Situation, predicted_views
from snare_ros.referent import ExpressionError, SelectorConfig, clean_expression

OPTIONS = {"left_high": 100.0, "right_high": -100.0, "left": 120.0, "right": -120.0}
NO_ESTIMATES = np.full((2, 1), -1)


def situation(visited=("initial",), here=180.0, views=NO_ESTIMATES, confidence=0.5) -> Situation:
    return Situation(OPTIONS, tuple(visited), here, np.asarray(views), confidence)


@pytest.mark.parametrize("text,expected", [
    ("  the   red mug ", "the red mug"),
    ("the\tred\nmug\x00\x07", "the red mug"),
    ("the mug \u200b with\u200d handle", "the mug with handle"),
    ("the 🍺 mug", "the 🍺 mug"),
    ("красная кружка", "красная кружка"),
    ("杯子", "杯子"),
])
def test_clean_expression_keeps_words_and_drops_control_characters(text, expected):
    assert clean_expression(text, 1000) == expected


@pytest.mark.parametrize("text", ["", "   ", "\n\t", "\x00\x01", "!!! ???", "🍺🍺"])
def test_expressions_without_letters_are_refused(text):
    with pytest.raises(ExpressionError):
        clean_expression(text, 1000)


def test_long_expressions_are_cut():
    assert len(clean_expression("mug " * 2500, 1000)) <= 1000


def test_predicted_views_turn_with_the_camera():
    np.testing.assert_array_equal(predicted_views(np.array([0, 3, 7]), 180.0, 270.0), [2, 5, 1])


def test_the_fixed_policy_takes_its_vantage_once():
    policy = FixedPolicy("left_high")
    assert policy.choose(situation()).name == "left_high"
    assert policy.choose(situation(("initial", "left_high"))).name is None
    assert policy.choose(situation(("initial",))).name == "left_high"  # the fixed vantage need not be an option


def test_the_random_policy_picks_every_unvisited_option_and_stops_when_none_is_left():
    policy = RandomPolicy(random.Random(0))
    assert {policy.choose(situation()).name for _ in range(40)} == set(OPTIONS)
    assert {policy.choose(situation(("initial", "left", "right"))).name for _ in range(20)} == {"left_high",
                                                                                             "right_high"}
    done = policy.choose(situation(("initial", *OPTIONS)))
    assert done.name is None and "every vantage point visited" in done.reason


def test_next_best_view_stops_when_confident_and_otherwise_takes_the_most_gain():
    views = np.array([[2], [5]])
    farthest = NextBestView(0.9, lambda steps: float(min(steps % 8, 8 - steps % 8)))
    stop = farthest.choose(situation(views=views, confidence=0.95))
    assert stop.name is None and "confident enough after 1 view(s) (0.95)" in stop.reason
    assert farthest.choose(situation(views=views, confidence=0.55)).name in ("left_high", "right_high")  # 2 steps
    one_step = NextBestView(0.9, lambda steps: 1.0 if steps % 8 in (1, 7) else 0.0)
    assert one_step.choose(situation(views=views, confidence=0.55)).name in ("left", "right")  # 60 degrees
    assert one_step.choose(situation(views=views, confidence=0.55)).reason == "next-best-view (expected gain 1.00)"


def test_next_best_view_breaks_ties_by_the_shorter_move_and_stops_when_all_are_visited():
    flat = NextBestView(0.9, lambda steps: 0.0)
    assert flat.choose(situation(here=100.0)).name == "left_high"  # no turn at all
    assert flat.choose(situation(("initial", "left_high"), here=100.0)).name == "left"  # 20 degrees
    assert flat.choose(situation(("initial", *OPTIONS))).name is None


def test_an_unknown_policy_is_refused_by_the_config():
    with pytest.raises(ValueError, match="view_policy must be one of fixed, random, next-best-view"):
        SelectorConfig(policy="greedy")


def test_debug_image_marks_the_chosen_box():
    rgb = np.full((120, 160, 3), 128, np.uint8)
    out = debug_image(rgb, {1: (10, 40, 30, 30), 2: (100, 40, 30, 30)}, {1: 0.8, 2: 0.2}, 1, "the mug", "ok")
    assert out.shape == rgb.shape and (rgb == 128).all()
    assert (out[40:70, 10] == (0, 200, 0)).all(axis=-1).any()
    assert (out[40:70, 100] == (230, 160, 0)).all(axis=-1).any()
