"""Feature files, folds and view sampling of the grounding models."""

import gzip

import numpy as np
import pytest
import torch
from fixtures.synthetic import synthetic_snare

from snare_ros.dataset.snare_format import Record, load_records, view_key
from snare_ros.models.training.features import (
    FeatureData,
    build_fold,
    read_feature_file,
    with_distractor,
    write_feature_file,
)
from snare_ros.models.training.loop import circular_view_error, sample_views


def test_feature_file_round_trip(tmp_path):
    features = {"a-6": np.arange(4, dtype=np.float32), "a-7": np.ones(4, np.float32)}
    write_feature_file(tmp_path / "f.json.gz", features)
    back = read_feature_file(tmp_path / "f.json.gz")
    assert back.keys() == features.keys()
    np.testing.assert_allclose(back["a-6"], features["a-6"])


def test_broken_feature_files_name_the_file(tmp_path):
    (tmp_path / "plain.json.gz").write_text("{}")
    with pytest.raises(ValueError, match="plain.json.gz"):
        read_feature_file(tmp_path / "plain.json.gz")
    with gzip.open(tmp_path / "ragged.json.gz", "wt") as f:
        f.write('{"a": [1, 2], "b": [1]}')
    with pytest.raises(ValueError, match="differing shapes"):
        read_feature_file(tmp_path / "ragged.json.gz")


def test_one_object_record_gets_a_deterministic_distractor():
    record = Record("a red mug", ("m0",), 0, True)
    pool = [f"m{i}" for i in range(10)]
    first, second = with_distractor(record, pool), with_distractor(record, list(reversed(pool)))
    assert first == second
    assert len(first.objects) == 2 and first.objects[first.ans] == "m0"
    assert len(set(first.objects)) == 2


def test_synthetic_release_loads_like_the_real_one(tmp_path):
    data = synthetic_snare(tmp_path, records={"train": 30, "val": 20, "test": 10})
    assert load_records(data.folds["test"])[0].ans is None
    folds = FeatureData(data.folds, data.image_features, data.text_features).load()
    assert folds["val"].object_index.shape == (20, 2)
    assert not folds["test"].labelled and folds["val"].labelled
    assert torch.allclose(folds["train"].object_views.norm(dim=-1), torch.ones(1))
    text, views = folds["train"].batch(torch.arange(3), torch.zeros(3, 2, 2, dtype=torch.long))
    assert text.shape == (3, 512) and views.shape == (3, 2, 2, 512)


def test_missing_feature_keys_are_reported():
    records = [Record("x", ("a", "b"), 0, True)]
    image = {view_key("a", v): np.ones(4) for v in range(8)}
    with pytest.raises(ValueError, match="b-6"):
        build_fold(records, image, {"x": np.ones(4)}, "fold.json")


def test_two_view_sets_start_at_the_given_view_and_differ():
    views = sample_views(500, 3, "two", torch.Generator().manual_seed(0), start=5)
    assert views.shape == (500, 3, 2)
    assert (views[..., 0] == 5).all() and (views[..., 1] != 5).all()
    assert sample_views(4, 2, "all", torch.Generator()).shape == (4, 2, 8)


def test_circular_view_error_wraps_around():
    error = circular_view_error(torch.tensor([0, 7, 3, 4]), torch.tensor([7, 0, 3, 0]))
    assert error.tolist() == [1, 1, 0, 4]
