"""The grounder's library decisions: expression cleaning, vantage choice, the debug image."""

import random

import numpy as np
import pytest

from snare_ros.referent import (
    ExpressionError,
    choose_vantage,
    clean_expression,
    debug_image,
    predicted_views,
    view_steps_apart,
)

OPTIONS = {"left_high": 100.0, "right_high": -100.0, "left": 120.0, "right": -120.0}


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
    assert [view_steps_apart(k) for k in (0, 1, 4, 7, -1, 9)] == [0, 1, 4, 1, 1, 1]


def test_fixed_and_random_policies():
    rng = random.Random(0)
    fixed = choose_vantage("fixed", OPTIONS, ["initial"], 180.0, None, 0.5, 0.9, rng, "left_high")
    assert fixed.name == "left_high"
    assert choose_vantage("fixed", OPTIONS, ["initial", "left_high"], 100.0, None, 0.5, 0.9, rng,
                          "left_high").name is None
    picks = {choose_vantage("random", OPTIONS, ["initial"], 180.0, None, 0.5, 0.9, rng, "left").name
             for _ in range(40)}
    assert picks == set(OPTIONS)


def test_next_best_view_stops_when_confident_and_otherwise_turns_farthest():
    rng = random.Random(0)
    views = np.array([[2], [5]])
    stop = choose_vantage("next-best-view", OPTIONS, ["initial"], 180.0, views, 0.95, 0.9, rng, "left")
    assert stop.name is None and "confident" in stop.reason
    go = choose_vantage("next-best-view", OPTIONS, ["initial"], 180.0, views, 0.55, 0.9, rng, "left")
    assert go.name in ("left_high", "right_high")  # without a gain table, the largest turn: 80 degrees
    one_step = choose_vantage("next-best-view", OPTIONS, ["initial"], 180.0, views, 0.55, 0.9, rng, "left",
                              view_gain=lambda steps: 1.0 if steps % 8 in (1, 7) else 0.0)
    assert one_step.name in ("left", "right")  # 60 degrees: the one-step view the gain table prefers
    with pytest.raises(ValueError, match="view policy"):
        choose_vantage("greedy", OPTIONS, [], 180.0, None, 0.5, 0.9, rng, "left")


def test_debug_image_marks_the_chosen_box():
    rgb = np.full((120, 160, 3), 128, np.uint8)
    out = debug_image(rgb, {1: (10, 40, 30, 30), 2: (100, 40, 30, 30)}, {1: 0.8, 2: 0.2}, 1, "the mug", "ok")
    assert out.shape == rgb.shape and (rgb == 128).all()
    assert (out[40:70, 10] == (0, 200, 0)).all(axis=-1).any()
    assert (out[40:70, 100] == (230, 160, 0)).all(axis=-1).any()
