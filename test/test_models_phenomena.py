"""The report's break-down of accuracy by what an expression does with language."""

import torch

from snare_ros.models.training.loop import phenomenon_accuracy
from snare_ros.models.training.phenomena import phenomena
from snare_ros.models.training.report import phenomenon_table


def test_expressions_are_sorted_by_what_they_do_with_language():
    assert phenomena("the pan with a black handle") == {"part colour"}
    assert phenomena("black pan") == {"plain"}
    assert phenomena("not the one with a lid") == {"negation"}
    assert phenomena("the cup that isn't red") == {"negation"}
    assert phenomena("the taller chest of drawers with 5 knobs") == {"comparative", "count"}
    assert phenomena("has only one knob.") == {"count"}
    assert phenomena("the thing you'd put your socks in") == {"function"}
    assert phenomena("the one with a handle") == {"plain"}


def test_accuracy_by_phenomenon_counts_only_the_records_showing_it():
    correct = torch.tensor([[True, False, True], [True, True, True]])
    got = phenomenon_accuracy(correct, ["no lid", "the black handle one", "the lid with no handle"])
    assert got["negation"] == 100.0 and got["negation n"] == 2
    assert got["part colour"] == 50.0 and got["part colour n"] == 1
    assert "plain" not in got
    rows = [{"name": "MATCH two", "views": "two"}]
    summary = {"MATCH two": {"test": {k: {"mean": v, "std": 0.0, "n": 1} for k, v in got.items()}}}
    table = "\n".join(phenomenon_table(rows, summary))
    assert "negation (2)" in table and "| MATCH two | two | 100.0 ± 0.0 | 50.0 ± 0.0 |" in table
