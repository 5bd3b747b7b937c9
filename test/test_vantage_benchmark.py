"""benchmarks/vantages.py: what a second vantage adds, and the most a fusion of two views could."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
import vantages  # noqa: E402

from snare_ros.models import load_grounding_model  # noqa: E402
from snare_ros.referent import SECOND_VANTAGES  # noqa: E402


def test_the_ceiling_counts_episodes_either_single_view_got_right():
    one = [True, True, False, False]
    right = {"one view": one}
    for vantage in SECOND_VANTAGES:
        right[vantage] = [True, False, True, False]
        right[f"{vantage} alone"] = [False, True, True, False]
        right[f"{vantage}, scores fused"] = [True, True, True, False]
    figures = vantages.summary(right, visual=[True, False, True, False])
    first = figures[SECOND_VANTAGES[0]]
    assert figures["one view"]["accuracy"] == 0.5
    assert figures["one view"]["by_split"] == {"visual": 0.5, "blind": 0.5}
    assert first["by_split"]["either"] == {"visual": 1.0, "blind": 0.5}
    assert first["either_view_right"] == 0.75 and first["alone"] == 0.5
    assert first["single_views_agree"] == 0.5
    assert first["two_views_vs_one"]["right_only_first"] == 1 and first["two_views_vs_one"]["right_only_second"] == 1
    assert first["two_views_vs_one"]["difference"] == pytest.approx(0.0)
    assert first["scores_fused"] == 0.75 and first["scores_fused_vs_one"]["difference"] == pytest.approx(0.25)
    assert first["scores_fused_vs_features"]["right_only_first"] == 1


def test_each_second_vantage_is_asked_alone_and_after_the_initial_view_with_each_fusion():
    chosen = vantages.selectors(load_grounding_model(), head_seed=0)
    assert chosen["one view"].config.num_views == 1
    for vantage in SECOND_VANTAGES:
        assert chosen[vantage].config.fixed_vantage == vantage and chosen[vantage].config.num_views == 2
        assert chosen[vantage].model.fusion == "features"
        assert chosen[f"{vantage}, scores fused"].model.fusion == "scores"
        assert chosen[f"{vantage}, scores fused"].config == chosen[vantage].config
        assert chosen[f"{vantage} alone"].config.initial_vantage == vantage
        assert chosen[f"{vantage} alone"].config.num_views == 1
