"""benchmarks/probes.py: its scoring and sentence pairs, and end to end on a tiny SimSNARE built here."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from snare_ros.models.encoders import MiniLMCNNEncoder

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))
import probes  # noqa: E402

IMAGE_ENCODERS = {"colours full size", "colours 64px", "pixels 16px", "silhouette 64px", "cnn random", "cnn pre-proj",
                  "cnn"}
TEXT_ENCODERS = {"bag of words", "minilm", "minilm+proj"}
TEXT_TASKS = {"negation (with/without)", "counts (two/three...)", "synonyms: colour words",
              "synonyms: comparatives", "synonyms: category nouns",
              *(f"binding: {thing} colour, {where}" for thing in ("body", "part")
                for where in ("same templates", "new template"))}


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=600,
                          env={**os.environ, "HF_HUB_OFFLINE": "1"})


def test_balanced_accuracy_and_its_interval():
    rng = np.random.default_rng(0)
    truth = np.array([0] * 90 + [1] * 10)
    groups = np.arange(100) // 4  # four views per object
    assert probes.bootstrap_score(truth, truth, groups, rng) == (1.0, 1.0, 1.0)
    score, lo, hi = probes.bootstrap_score(truth, np.zeros(100, int), groups, rng)  # the majority class
    assert score == 0.5 and lo == hi == 0.5
    half_right = np.where(groups % 2 == 0, truth, 1 - truth)  # whole objects right or wrong
    score, lo, hi = probes.bootstrap_score(truth, half_right, groups, rng)
    assert 0 < lo < score < hi < 1


def test_text_pairs_differ_in_the_probed_fact_and_hold_out_words():
    rng = np.random.default_rng(0)
    tasks = {t.name: t for t in probes.text_tasks(rng, 20)}
    binding = tasks["binding: body colour, same templates"]
    for a, b, _ in binding.triples:
        assert sorted(binding.sentences[a].split()) == sorted(binding.sentences[b].split())
        assert binding.labels[a] == binding.other[b] and binding.other[a] == binding.labels[b]
    negation = tasks["negation (with/without)"]
    assert {negation.labels[b] - negation.labels[a] for a, b, _ in negation.triples} == {1}
    fitted = {w for s, r in zip(negation.sentences, negation.roles, strict=True) if r == "fit" for w in s.split()}
    nouns = probes.vocabulary()[0]
    assert not any(noun.split()[-1] in fitted for noun in nouns[True] if noun.split()[-1] not in
                   {w for n in nouns[False] for w in n.split()})
    colours = tasks["synonyms: colour words"]
    tested = {w for s, r in zip(colours.sentences, colours.roles, strict=True) if r == "test" for w in s.split()}
    assert {"grey", "wooden", "tan"} <= tested and not {"grey", "wooden", "tan"} & {
        w for s, r in zip(colours.sentences, colours.roles, strict=True) if r == "fit" for w in s.split()}


def test_an_encoder_with_a_part_map_is_probed_on_its_part_shares_alone():
    torch.manual_seed(0)
    images = np.random.default_rng(0).integers(0, 255, (5, 64, 64, 3), dtype=np.uint8)
    plain = probes.image_features(MiniLMCNNEncoder(64), images)
    with_map = probes.image_features(MiniLMCNNEncoder(64, part_roles=("handle", "lid")), images)
    assert set(plain) == IMAGE_ENCODERS - {"colours full size"} and "cnn part map" not in plain
    shares = with_map["cnn part map"]
    assert shares.shape == (5, 2) and ((shares > 0) & (shares < 1)).all()
    assert with_map["cnn random"].shape == with_map["cnn"].shape


@pytest.fixture(scope="module")
def report(tmp_path_factory) -> dict:
    dataset = tmp_path_factory.mktemp("probes") / "simsnare"
    built = run("-m", "snare_ros.dataset.simsnare", "--preset", "tiny", "--out", str(dataset))
    assert built.returncode == 0, built.stderr[-2000:]
    done = run("benchmarks/probes.py", "--dataset", str(dataset), "--min-objects", "2", "--text-combos", "40")
    assert done.returncode == 0, done.stderr[-2000:]
    assert "body colour" in done.stdout.splitlines()[1]  # the table comes before the JSON
    return json.loads(done.stdout.strip().splitlines()[-1])


@pytest.mark.integration  # builds a dataset and runs MiniLM: about 30 s on one core
def test_every_encoder_reports_the_probes(report):
    assert set(report["image"]) == IMAGE_ENCODERS
    for image in report["image"].values():
        assert {"body colour", "view (azimuth)", "proportion (h/w tertile)"} <= set(image)
    assert set(report["text"]) == TEXT_ENCODERS
    for name, text in report["text"].items():
        assert set(text) == TEXT_TASKS
        assert all(("cos_minimal" in p) == (name != "bag of words") for p in text.values())
    assert report["objects"]["train"] > 0 and report["objects"]["test"] > 0


@pytest.mark.integration
def test_scores_are_sane(report):
    results = [p for side in ("image", "text") for probes in report[side].values() for p in probes.values()]
    for result in results:
        assert 0 <= result["lo"] <= result["score"] <= result["hi"] <= 100
        assert 0 < result["chance"] < 100 and result["classes"] >= 2 and result["n_test"] > 0
    for text in report["text"].values():
        for p in text.values():
            if "cos_minimal" in p:
                assert -1 <= p["cos_unrelated"] <= p["cos_control"] <= 1 and 0 <= p["closer"] <= 1


@pytest.mark.integration
def test_the_shipped_encoders_beat_chance_where_the_facts_are_plain(report):
    """The view is in the CNN's features (pre-training captions name it) more than in a random CNN's, and the
    counting and negation words are in MiniLM's embedding: held out or not, these probes clear chance by a
    margin. (The tiny set has 64 test views for 8 azimuths: the view probe's interval reached down to chance,
    21.9 [12.5, 31.2], with Python 3.10's numpy and torch build, and 23.4 [15.6, 32.1] on 3.11.)"""
    view, untrained = (report["image"][cnn]["view (azimuth)"] for cnn in ("cnn", "cnn random"))
    assert view["score"] > max(view["chance"], untrained["score"]) + 5
    for task in ("negation (with/without)", "counts (two/three...)"):
        probe = report["text"]["minilm"][task]
        assert probe["lo"] > probe["chance"] + 20
