"""Negation scope and the text features built from it: what is negated is subtracted, not averaged in."""

import numpy as np
import pytest
import torch

from snare_ros.models.encoders import MiniLMCNNEncoder, PhraseTable
from snare_ros.models.heads import normalise
from snare_ros.models.negation import split_negation


@pytest.mark.parametrize(("text", "kept", "negated"), [
    ("the chest without legs", "the chest", ["legs"]),
    ("frying pan with no lid", "frying pan", ["lid"]),
    ("not the one with knobs", "the object", ["the one with knobs"]),
    ("the mug that doesn't have a handle", "the mug", ["handle"]),
    ("the one that isn't red", "the one", ["red"]),
    ("the pot without a lid that is black", "the pot that is black", ["lid"]),
    ("the one with legs but no arms", "the one with legs", ["arms"]),
    ("without a lid and with two handles", "with two handles", ["lid"]),
    ("not red and not blue", "the object", ["red", "blue"]),
    ("the lamp, not the red one", "the lamp", ["the red one"]),
    ("a chair without arms or legs", "a chair", ["arms or legs"]),
])
def test_negated_phrases_are_split_off_at_clause_boundaries(text, kept, negated):
    assert split_negation(text) == (kept, negated)


@pytest.mark.parametrize("text", ["the red mug", "the knotted one", "Nothing to see", "no", "", "notebook"])
def test_text_without_a_negated_phrase_is_kept_whole(text):
    assert split_negation(text) == (text, [])


def test_a_table_shares_phrases_and_signs_them():
    table = PhraseTable(["the chest without legs", "the chest", "legs"])
    assert table.phrases == ["the chest", "legs"]
    signs, used = table.signs([0, 2])
    assert used.tolist() == [0, 1]
    assert signs.tolist() == [[1.0, -1.0], [0.0, 1.0]]


def test_a_negated_expression_is_its_kept_phrase_minus_what_it_negates():
    torch.manual_seed(0)
    encoder = MiniLMCNNEncoder()
    chest, legs, without = encoder.encode_text(["the chest", "legs", "the chest without legs"])
    unit = normalise(torch.from_numpy(np.stack([chest, legs]))).numpy()
    np.testing.assert_allclose(without, unit[0] - unit[1], atol=1e-5)
    plain = encoder.encode_text(["the chest with legs"])[0]
    assert float(normalise(torch.from_numpy(plain)) @ normalise(torch.from_numpy(without))) < 0.9


def test_hostile_text_is_split_without_error():
    kept, negated = split_negation("no " * 5000)
    assert kept == "the object" and len(negated) == 2500
    kept, negated = split_negation("émoji 😀 \x07 without a lid " + "long " * 2000)
    assert kept == "émoji" and negated == ["lid" + " long" * 2000]
