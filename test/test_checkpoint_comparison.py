"""benchmarks/checkpoints.py: the paired comparison of two checkpoints record by record."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
import checkpoints  # noqa: E402


def test_a_paired_difference_counts_records_and_flips_each_way():
    baseline = np.array([1.0, 1.0, 0.5, 0.0, 0.0, 0.25])
    candidate = np.array([1.0, 0.5, 1.0, 1.0, 0.0, 0.75])
    result = checkpoints.paired(baseline, candidate)
    assert result["n"] == 6 and result["flips"] == [1, 3]
    assert result["difference"] == pytest.approx(100.0 * np.mean(candidate - baseline), abs=0.01)
    low, high = result["interval"]
    assert low < result["difference"] < high and 0 < result["p"] < 1


def test_the_same_scores_differ_by_nothing():
    scores = np.array([1.0, 0.0, 0.5])
    result = checkpoints.paired(scores, scores)
    assert result["difference"] == 0 and result["p"] == 1.0 and result["flips"] == [0, 0]
