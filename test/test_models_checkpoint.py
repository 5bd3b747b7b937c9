"""Checkpoints: the shipped default loads; broken, truncated and mismatched files fail clearly."""

import numpy as np
import pytest
import torch

from snare_ros.dataset.simsnare.generate import DATASET_VERSION
from snare_ros.models import DEFAULT_CHECKPOINT, CheckpointError, load_grounding_model
from snare_ros.models.checkpoint import read_checkpoint, save_checkpoint
from snare_ros.models.encoders import MiniLMCNNEncoder
from snare_ros.models.heads import EnsembleHead, LagorHead, MatchHead, build_head, normalise

torch.set_num_threads(1)  # the machine is shared; one thread is faster than two contended ones


def heads_meta(dim=512):
    return {kind: {"kind": kind, "pool": pool, "views": "two", "dim": dim}
            for kind, pool in (("zero-shot", "mean"), ("match", "max"), ("lagor", "max"))}


def saved_modules() -> dict[str, torch.nn.Module]:
    """Modules whose weights and batch-norm statistics differ from a freshly built one's."""
    torch.manual_seed(0)
    encoder = MiniLMCNNEncoder(32)
    encoder.train()
    encoder.image_net(torch.randint(0, 255, (4, 32, 32, 3), dtype=torch.uint8))  # moves the running statistics
    return {"encoder": encoder, "heads.match": MatchHead(), "heads.lagor": LagorHead()}


@pytest.fixture
def saved(tmp_path):
    path = tmp_path / "model.pt"
    modules = saved_modules()
    save_checkpoint(path, {"encoder": modules["encoder"].spec(), "heads": heads_meta()}, modules)
    return path, modules


@pytest.fixture
def checkpoint(saved):
    return saved[0]


def test_shipped_default_loads_every_head():
    assert DEFAULT_CHECKPOINT.is_file()
    meta, _ = read_checkpoint(DEFAULT_CHECKPOINT)
    assert meta["dataset_version"] == DATASET_VERSION and meta["heads"]["match"]["views"] == "two"
    for head in ("zero-shot", "match", "lagor"):
        model = load_grounding_model(head=head)
        assert model.head_kind == head and model.meta == meta
    decision = model.decide(np.ones(512), np.random.default_rng(0).normal(size=(2, 2, 512)))
    assert decision.probabilities.shape == (2,) and decision.estimated_views.min() >= 0
    assert model.tokenizer.tokenize("the red mug") == ["the", "red", "mug"]  # MiniLM's word pieces


def test_score_fusion_averages_what_the_head_says_of_each_view(checkpoint):
    features = load_grounding_model(checkpoint, head="match")
    scores = load_grounding_model(checkpoint, head="match", fusion="scores")
    rng = np.random.default_rng(1)
    text, views = rng.normal(size=512), rng.normal(size=(3, 2, 512))
    logits = [np.log(features.decide(text, views[:, i:i + 1]).probabilities) for i in range(2)]
    expected = np.exp(np.mean(logits, axis=0))
    np.testing.assert_allclose(scores.decide(text, views).probabilities, expected / expected.sum(), rtol=1e-4)
    np.testing.assert_allclose(scores.decide(text, views[:, :1]).probabilities,
                               features.decide(text, views[:, :1]).probabilities, rtol=1e-6)
    with pytest.raises(ValueError, match="fusion must be one of"):
        load_grounding_model(checkpoint, fusion="vote")


def assert_same_state(loaded: torch.nn.Module, saved: torch.nn.Module) -> None:
    """Every tensor as saved, to float16's precision (the file stores weights as float16)."""
    loaded_state, saved_state = loaded.state_dict(), saved.state_dict()
    assert loaded_state.keys() == saved_state.keys()
    for key, value in saved_state.items():
        expected = value.to(torch.float16).float() if value.is_floating_point() else value
        assert loaded_state[key].dtype == value.dtype and torch.equal(loaded_state[key], expected), key


@pytest.mark.parametrize("head", ["match", "lagor"])
def test_a_checkpoint_round_trips_the_saved_modules(saved, head):
    path, modules = saved
    model = load_grounding_model(path, head=head)
    assert model.encoder.spec() == modules["encoder"].spec() and model.head_kind == head
    assert (model.head.pool, model.head.dim) == (modules[f"heads.{head}"].pool, modules[f"heads.{head}"].dim)
    assert_same_state(model.encoder, modules["encoder"])
    assert_same_state(model.head, modules[f"heads.{head}"])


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


def test_a_heads_prior_weight_travels_in_its_description(saved, tmp_path):
    _, modules = saved
    path = tmp_path / "prior.pt"
    meta = heads_meta()
    meta["lagor"]["prior_weight"] = 0.25
    save_checkpoint(path, {"encoder": modules["encoder"].spec(), "heads": meta}, modules)
    assert load_grounding_model(path, head="lagor").head.prior_weight == 0.25
    assert load_grounding_model(path, head="match").head.prior_weight == 0.0  # not described: the paper's head
    for bad in (-1.0, "heavy", None):
        meta["lagor"]["prior_weight"] = bad
        save_checkpoint(path, {"encoder": modules["encoder"].spec(), "heads": meta}, modules)
        with pytest.raises(CheckpointError, match="prior.pt.*head 'lagor' is invalid"):
            load_grounding_model(path, head="lagor")


def test_an_ensemble_head_travels_with_its_member_count(saved, tmp_path):
    _, modules = saved
    torch.manual_seed(1)
    ensemble = build_head("match", "max", members=3).eval()
    path = tmp_path / "ensemble.pt"
    meta = heads_meta()
    meta["match"]["members"] = 3
    save_checkpoint(path, {"encoder": modules["encoder"].spec(), "heads": meta},
                    {**modules, "heads.match": ensemble})
    model = load_grounding_model(path, head="match")
    assert isinstance(model.head, EnsembleHead) and len(model.head.members) == 3 and model.head_kind == "match"
    assert_same_state(model.head, ensemble)
    text, views = np.ones(512), np.random.default_rng(0).normal(size=(2, 2, 512))
    with torch.no_grad():
        expected = ensemble(normalise(torch.ones(1, 512)), normalise(torch.as_tensor(views, dtype=torch.float32))[None])
    np.testing.assert_allclose(model.decide(text, views).probabilities, expected.softmax(-1)[0].numpy(), atol=1e-3)
    meta["match"]["members"] = 2  # the description does not match the weights stored
    save_checkpoint(path, {"encoder": modules["encoder"].spec(), "heads": meta},
                    {**modules, "heads.match": ensemble})
    with pytest.raises(CheckpointError, match="ensemble.pt"):
        load_grounding_model(path, head="match")
    meta["match"]["members"] = 3
    meta["lagor"]["members"] = 3
    save_checkpoint(path, {"encoder": modules["encoder"].spec(), "heads": meta},
                    {**modules, "heads.match": ensemble})
    with pytest.raises(CheckpointError, match="head 'lagor' is invalid.*ensemble is of two or more MATCH heads"):
        load_grounding_model(path, head="lagor")
