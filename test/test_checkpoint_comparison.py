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


WRITTEN = Path(__file__).resolve().parent.parent / "benchmarks" / "written_expressions.json"


def test_a_fold_is_a_dataset_fold_or_a_records_file_whose_objects_have_views(tmp_path):
    import json

    from snare_ros.constants import NUM_VIEWS
    from snare_ros.dataset.snare_format import view_key

    (tmp_path / "views").mkdir()
    for view in range(NUM_VIEWS):
        (tmp_path / "views" / f"{view_key('pan_00001', view)}.png").touch()
    (tmp_path / "views" / f"{view_key('pan_00002', 0)}.png").touch()  # one view of eight: not usable
    records = tmp_path / "written.json"
    records.write_text(json.dumps([{"annotation": "the red pan", "objects": ["pan_00001", "pan_00002"], "ans": 0}]))
    assert checkpoints.fold_path(tmp_path, "test") == tmp_path / "test.json"
    with pytest.raises(SystemExit, match="has no views of pan_00002"):
        checkpoints.fold_path(tmp_path, str(records))
    (tmp_path / "views" / f"{view_key('pan_00002', 0)}.png").unlink()
    for view in range(NUM_VIEWS):
        (tmp_path / "views" / f"{view_key('pan_00002', view)}.png").touch()
    assert checkpoints.fold_path(tmp_path, str(records)) == records


def test_the_written_expressions_are_labelled_records_of_held_out_test_categories():
    from snare_ros.dataset.simsnare.generate import fold_of
    from snare_ros.dataset.snare_format import load_records

    records = load_records(WRITTEN)
    assert len(records) == 61 and sum(r.visual for r in records) == 38
    assert all(len(r.objects) == 2 and r.ans in (0, 1) and isinstance(r.visual, bool) for r in records)
    assert {fold_of(o.rsplit("_", 1)[0]) for r in records for o in r.objects} == {"test"}
    assert len({(r.annotation, r.objects) for r in records}) == len(records)
