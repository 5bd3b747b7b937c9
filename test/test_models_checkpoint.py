"""Checkpoints: the shipped default loads; broken, truncated and mismatched files fail clearly."""

import numpy as np
import pytest
import torch

from snare_ros.models import DEFAULT_CHECKPOINT, CheckpointError, load_grounding_model
from snare_ros.models.checkpoint import read_checkpoint, save_checkpoint
from snare_ros.models.encoders import MiniLMCNNEncoder
from snare_ros.models.heads import LagorHead, MatchHead

torch.set_num_threads(1)  # the machine is shared; one thread is faster than two contended ones


def heads_meta(dim=512):
    return {kind: {"kind": kind, "pool": pool, "views": "two", "dim": dim}
            for kind, pool in (("zero-shot", "mean"), ("match", "max"), ("lagor", "max"))}


@pytest.fixture
def checkpoint(tmp_path):
    path = tmp_path / "model.pt"
    save_checkpoint(path, {"encoder": {"kind": "minilm-cnn", "resolution": 32}, "heads": heads_meta()},
                    {"encoder": MiniLMCNNEncoder(32), "heads.match": MatchHead(), "heads.lagor": LagorHead()})
    return path


def test_shipped_default_loads_every_head():
    assert DEFAULT_CHECKPOINT.is_file()
    meta, _ = read_checkpoint(DEFAULT_CHECKPOINT)
    for head in ("zero-shot", "match", "lagor"):
        model = load_grounding_model(head=head)
        assert model.head_kind == head and model.meta == meta
    decision = model.decide(np.ones(512), np.random.default_rng(0).normal(size=(2, 2, 512)))
    assert decision.probabilities.shape == (2,) and decision.estimated_views.min() >= 0
    assert model.tokenizer.tokenize("the red mug") == ["the", "red", "mug"]  # MiniLM's word pieces


def test_a_checkpoint_round_trips_its_weights(checkpoint):
    model = load_grounding_model(checkpoint, head="lagor")
    text, views = np.ones(512), np.random.default_rng(1).normal(size=(3, 1, 512))
    again = load_grounding_model(checkpoint, head="lagor")
    np.testing.assert_allclose(model.decide(text, views).probabilities, again.decide(text, views).probabilities)


def test_missing_file(tmp_path):
    with pytest.raises(CheckpointError, match="nothere.pt.*not found"):
        load_grounding_model(tmp_path / "nothere.pt")


def test_corrupt_and_truncated_files(checkpoint, tmp_path):
    data = checkpoint.read_bytes()
    (tmp_path / "truncated.pt").write_bytes(data[: len(data) // 2])
    (tmp_path / "corrupt.pt").write_bytes(bytes(np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8)))
    for name in ("truncated.pt", "corrupt.pt"):
        with pytest.raises(CheckpointError, match=name):
            load_grounding_model(tmp_path / name)


def test_a_file_that_is_not_ours(tmp_path):
    torch.save({"state_dict": {}}, tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match="other.pt.*format"):
        load_grounding_model(tmp_path / "other.pt")


def test_weights_that_do_not_match_the_configuration(tmp_path):
    path = tmp_path / "mismatch.pt"
    save_checkpoint(path, {"encoder": {"kind": "minilm-cnn", "resolution": 64}, "heads": heads_meta()},
                    {"encoder": MiniLMCNNEncoder(32), "heads.lagor": LagorHead()})
    with pytest.raises(CheckpointError, match=r"mismatch.pt.*encoder\.image_net.*shape"):
        load_grounding_model(path, head="lagor")
    save_checkpoint(path, {"encoder": {"kind": "minilm-cnn", "resolution": 32}, "heads": heads_meta()},
                    {"encoder": MiniLMCNNEncoder(32), "heads.match": LagorHead()})
    with pytest.raises(CheckpointError, match="mismatch.pt.*weights of 'heads.match'.*unexpected"):
        load_grounding_model(path, head="match")


def test_absent_head_and_unknown_encoder(checkpoint, tmp_path):
    path = tmp_path / "partial.pt"
    save_checkpoint(path, {"encoder": {"kind": "resnet"}, "heads": {"match": heads_meta()["match"]}},
                    {"heads.match": MatchHead()})
    with pytest.raises(CheckpointError, match="partial.pt.*no 'lagor' head"):
        load_grounding_model(path, head="lagor")
    with pytest.raises(CheckpointError, match="partial.pt.*unknown encoder kind 'resnet'"):
        load_grounding_model(path, head="match")
    with pytest.raises(ValueError, match="head must be one of"):
        load_grounding_model(checkpoint, head="rotator")
