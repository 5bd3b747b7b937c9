"""Heads, training and statistics of the grounding models, on synthetic features."""

import numpy as np
import pytest
import torch
from fixtures.synthetic import synthetic_snare

from snare_ros.models.heads import (
    EnsembleHead,
    LagorHead,
    MatchHead,
    ScoreFusion,
    ViewFedLagorHead,
    ZeroShotHead,
    build_head,
    fused,
    normalise,
)
from snare_ros.models.training.loop import PRIOR_WEIGHTS, RunSpec, TrainConfig, evaluate, train_head
from snare_ros.models.training.phenomena import PHENOMENA
from snare_ros.models.training.report import summarise, welch_tests
from snare_ros.models.training.train import load_config, parse_seeds

torch.set_num_threads(1)  # the machine is shared; one thread is faster than two contended ones


@pytest.fixture(scope="module")
def folds(tmp_path_factory):
    data = synthetic_snare(tmp_path_factory.mktemp("snare"), objects=40,
                           records={"train": 600, "val": 100, "test": 50})
    return data.load()


def test_heads_score_any_number_of_candidates_and_views():
    text = normalise(torch.randn(2, 512))
    for head in (ZeroShotHead(), MatchHead(), LagorHead(), ViewFedLagorHead()):
        for m, n in ((1, 1), (3, 2), (2, 8)):
            assert head(text, normalise(torch.randn(2, m, n, 512))).shape == (2, m)
    assert LagorHead().view_logits(torch.randn(2, 3, 2, 512)).shape == (2, 3, 2, 8)
    with pytest.raises(ValueError, match="pool"):
        build_head("match", "median")


def test_score_fusion_averages_each_views_own_scores():
    torch.manual_seed(0)
    head = MatchHead().eval()
    text, views = normalise(torch.randn(2, 512)), normalise(torch.randn(2, 3, 4, 512))
    per_view = [head(text, views[:, :, i:i + 1]) for i in range(4)]
    with torch.no_grad():
        torch.testing.assert_close(ScoreFusion(head)(text, views), sum(per_view) / 4)
        torch.testing.assert_close(fused(head, "scores")(text, views[:, :, :1]), head(text, views[:, :, :1]))
    assert fused(head, "features") is head
    with pytest.raises(ValueError, match="fusion must be one of"):
        fused(head, "vote")


@torch.no_grad()
def test_the_prior_adds_its_weight_of_the_zero_shot_logits():
    torch.manual_seed(0)
    text, views = normalise(torch.randn(2, 512)), normalise(torch.randn(2, 3, 2, 512))
    zero_shot = ZeroShotHead("mean")(text, views)
    for head in (MatchHead(), LagorHead(), ViewFedLagorHead()):
        head.eval()
        paper = head(text, views)
        head.prior_weight = 0.5
        torch.testing.assert_close(head(text, views), paper + 0.5 * zero_shot)
    assert build_head("lagor", "max", prior_weight=0.25).prior_weight == 0.25
    with pytest.raises(ValueError, match="zero-shot head takes no prior_weight"):
        build_head("zero-shot", "mean", prior_weight=0.5)
    for bad in (-0.1, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="prior_weight must be finite"):
            build_head("match", "max", prior_weight=bad)


def test_a_prior_row_fits_only_its_weight_on_val(folds):
    match = train_head(RunSpec("MATCH two", "match", "two", "max"), folds, TrainConfig(epochs=1), seed=0,
                       progress=False)
    spec = RunSpec("MATCH two + prior", "match", "two", "max", init="MATCH two", prior=True)
    prior = train_head(spec, folds, TrainConfig(), seed=0, init=match.head, progress=False)
    on_val = {}
    for weight in PRIOR_WEIGHTS:
        match.head.prior_weight = weight
        on_val[weight] = evaluate(match.head, folds["val"], "two", seed=0).metrics["all"]
    match.head.prior_weight = 0.0
    assert prior.val.metrics["all"] == max(on_val.values())
    assert prior.head.prior_weight == min(w for w, a in on_val.items() if a == max(on_val.values()))
    for name, weights in match.head.state_dict().items():
        torch.testing.assert_close(prior.head.state_dict()[name], weights)  # nothing retrained
    with pytest.raises(ValueError, match="a prior row needs init"):
        train_head(spec, folds, TrainConfig(), seed=0, progress=False)
    zero_shot = RunSpec("zero-shot two + prior", "zero-shot", "two", "mean", init="zero-shot two", prior=True)
    with pytest.raises(ValueError, match="a prior is for a trained head"):
        train_head(zero_shot, folds, TrainConfig(), seed=0, init=ZeroShotHead(), progress=False)


def test_an_ensemble_row_averages_the_log_probabilities_of_heads_trained_from_its_seeds(folds):
    config = TrainConfig(epochs=1)
    single = train_head(RunSpec("MATCH two", "match", "two", "max"), folds, config, seed=3, progress=False)
    spec = RunSpec("MATCH two ensemble", "match", "two", "max", members=2)
    ensemble = train_head(spec, folds, config, seed=3, progress=False)
    assert isinstance(ensemble.head, EnsembleHead) and len(ensemble.head.members) == 2
    first, second = ensemble.head.members
    for name, weights in single.head.state_dict().items():  # member 0 is the row's own seed's head
        torch.testing.assert_close(first.state_dict()[name], weights)
        assert not torch.equal(second.state_dict()[name], weights)
    text, views = normalise(torch.randn(4, 512)), normalise(torch.randn(4, 2, 2, 512))
    with torch.no_grad():
        torch.testing.assert_close(ensemble.head(text, views),
                                   (first(text, views).log_softmax(-1) + second(text, views).log_softmax(-1)) / 2)
    assert ensemble.val.metrics["all"] > 60 and ensemble.test.probabilities.shape == (8, 50, 2)
    with pytest.raises(ValueError, match="an ensemble is of two or more MATCH heads trained from scratch"):
        train_head(RunSpec("LaGOR two ensemble", "lagor", "two", "max", members=2), folds, config, seed=0,
                   progress=False)
    with pytest.raises(ValueError, match="starts from an ensemble"):
        train_head(RunSpec("LaGOR two", "lagor", "two", "max", init="MATCH two ensemble"), folds, config, seed=0,
                   init=ensemble.head, progress=False)
    for kind, members, prior in (("zero-shot", 2, 0.0), ("match", 2, 0.5), ("match", 0, 0.0), ("match", 2.5, 0.0)):
        with pytest.raises(ValueError, match="an ensemble is of two or more MATCH heads without a prior"):
            build_head(kind, "max", members=members, prior_weight=prior)
    assert type(build_head("match", "max", members=1)) is MatchHead


def test_zero_shot_prefers_the_candidate_matching_the_text():
    text = normalise(torch.randn(1, 512))
    views = normalise(torch.randn(1, 2, 2, 512))
    views[0, 1] = text[0]
    assert ZeroShotHead()(text, views).argmax().item() == 1


def test_match_learns_beyond_chance_and_lagor_estimates_views(folds):
    config = TrainConfig(epochs=3)
    match = train_head(RunSpec("MATCH two", "match", "two", "max"), folds, config, seed=0, progress=False)
    assert match.val.metrics["all"] > 60
    splits = {"all", "visual", "blind"}
    assert splits <= set(match.val.metrics) and set(match.val.metrics) - splits <= {
        f"{p}{n}" for p in PHENOMENA for n in ("", " n")}
    lagor = train_head(RunSpec("LaGOR two", "lagor", "two", "max"), folds, TrainConfig(epochs=3, lr_lagor=1e-3),
                       seed=0, progress=False)
    assert lagor.val.metrics["view_exact"] > 30  # chance is 12.5
    assert lagor.val.metrics["view_within_one"] >= lagor.val.metrics["view_exact"]
    assert lagor.test.probabilities.shape == (8, 50, 2)
    assert not lagor.test.metrics.get("all")  # test labels are hidden, as in the real release


@torch.no_grad()
def test_only_the_view_fed_head_scores_through_its_view_estimate():
    torch.manual_seed(0)
    text, views = normalise(torch.randn(2, 512)), normalise(torch.randn(2, 3, 2, 512))
    for head, changes in ((LagorHead(), False), (ViewFedLagorHead(), True)):
        head.eval()
        before = head(text, views)
        head.view_estimator[-1].bias[3] += 20.0  # every view now looks like view 3 to the estimator
        assert torch.allclose(head(text, views), before) != changes


def test_the_view_fed_head_learns_referents_and_views(folds):
    trained = train_head(RunSpec("LaGOR view-fed two", "lagor-view", "two", "max"), folds,
                         TrainConfig(epochs=3, lr_view=1e-3), seed=0, progress=False)
    assert trained.val.metrics["all"] > 60 and trained.val.metrics["view_exact"] > 30  # chance: 50, 12.5


def test_evaluation_is_deterministic_per_seed(folds):
    head = MatchHead()
    a = evaluate(head, folds["val"], "two", seed=3).probabilities
    b = evaluate(head, folds["val"], "two", seed=3).probabilities
    np.testing.assert_array_equal(a, b)


def test_welch_tests_are_bonferroni_corrected():
    results = {"good": {str(s): {"val": {"all": 80 + 0.1 * s}} for s in range(10)},
               "bad": {str(s): {"val": {"all": 70 + 0.1 * s}} for s in range(10)},
               "same": {str(s): {"val": {"all": 70 + 0.1 * ((s + 3) % 10)}} for s in range(10)}}
    comparisons = [{"better": "good", "worse": "bad", "fold": "val"},
                   {"better": "same", "worse": "bad", "fold": "val"}]
    tests = welch_tests(results, comparisons)
    assert tests[0]["significant"] and tests[0]["difference"] == pytest.approx(10)
    assert tests[0]["p_bonferroni"] == pytest.approx(2 * tests[0]["p"])
    assert not tests[1]["significant"]
    assert summarise(results)["good"]["val"]["all"]["n"] == 10


def test_seed_ranges_and_config_overrides(tmp_path):
    assert parse_seeds("0-9") == list(range(10)) and parse_seeds("1,4-5") == [1, 4, 5]
    (tmp_path / "c.yaml").write_text("train: {epochs: 50}\n")
    config = load_config(tmp_path / "c.yaml", ["train.epochs=3", "ship.seed=2"])
    assert config == {"train": {"epochs": 3}, "ship": {"seed": 2}}
