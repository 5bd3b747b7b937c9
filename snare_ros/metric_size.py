"""Whole-object size words read from measured size: "the taller one", "the smallest mug".

Beyond the paper: a render fills its crop, so no render-only model can see that one object is bigger than
another (SimSNARE's own size words compare proportions for that reason); the robot's depth camera measures
it. size_claims() finds the words, size_probabilities() turns the candidates' measured sizes into
probabilities that the selector multiplies with the model's. A size word about a part ("the mug with the
bigger handle", "whose legs are longer") is left to the model; one after "not" counts the other way ("not
the taller one"). The words are plain English size adjectives, not the dataset generator's templates.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

WORDS: dict[str, tuple[str, int]] = {}
for _dimension, _direction, _words in (
        ("height", 1, "tall taller tallest high higher highest"),
        ("height", -1, "short shorter shortest low lower lowest squat squatter squattest"),
        ("size", 1, "big bigger biggest large larger largest huge giant"),
        ("size", -1, "small smaller smallest little tiny tinier tiniest"),
        ("width", 1, "wide wider widest broad broader broadest fat fatter fattest"),
        ("width", -1, "narrow narrower narrowest thin thinner thinnest slim slimmer slimmest skinny skinnier")):
    WORDS.update({word: (_dimension, _direction) for word in _words.split()})
# After these words, up to the end of the clause, a size word describes a part: "with the bigger handle".
PART_OPENERS = frozenset({"with", "whose", "has", "have", "having", "its", "their", "without", "no", "lacks",
                          "lacking", "missing"})
NEGATIONS = frozenset({"not", "isn't", "isnt", "aren't", "never"})
CLAUSE_BREAKS = frozenset({",", ";", ".", "!", "?", "but"})
DEGREE_WORDS = frozenset({"little", "bit"})  # "a little bigger": "little" is a degree, not a size
# How strongly a measured difference decides: the larger of two objects 1.25x apart gets 0.90, 1.1x apart 0.72.
SHARPNESS = 10.0
TOKEN = re.compile(r"\w+(?:'\w+)?|[,;.!?]")


@dataclass(frozen=True)
class SizeClaim:
    """The referent is the larger (direction +1) or smaller (-1) in one dimension; word is what said so."""

    dimension: str  # height, width (the longer side of the footprint) or size (their geometric mean)
    direction: int
    word: str


def size_claims(text: str) -> list[SizeClaim]:
    """The whole-object size words of an expression, each once, in order."""
    words = [w.lower() for w in TOKEN.findall(text)]
    claims: list[SizeClaim] = []
    in_part = negated = False
    for i, word in enumerate(words):
        if word in CLAUSE_BREAKS:
            in_part = negated = False
        elif word in PART_OPENERS:
            in_part = True
        elif word in NEGATIONS:
            negated = True
        elif word in WORDS and not in_part and not (word in DEGREE_WORDS and i + 1 < len(words)
                                                    and (words[i + 1] in WORDS or words[i + 1] in DEGREE_WORDS)):
            dimension, direction = WORDS[word]
            claim = SizeClaim(dimension, -direction if negated else direction, word)
            if all((c.dimension, c.direction) != (claim.dimension, claim.direction) for c in claims):
                claims.append(claim)
    return claims


def measures(sizes: np.ndarray) -> dict[str, np.ndarray]:
    """sizes [M, 3] (x and y extent, height above the table; metres) -> each dimension's value per candidate."""
    footprint = sizes[:, :2].max(axis=1)
    return {"height": sizes[:, 2], "width": footprint, "size": np.cbrt(sizes[:, 0] * sizes[:, 1] * sizes[:, 2])}


def size_probabilities(claims: list[SizeClaim], sizes: np.ndarray) -> np.ndarray | None:
    """Probabilities [M] over the candidates from their measured sizes [M, 3]; None when there is no claim
    or a size is missing (not finite or not positive)."""
    sizes = np.asarray(sizes, float)
    if not claims or sizes.ndim != 2 or sizes.shape[1] != 3 or not (np.isfinite(sizes).all() and (sizes > 0).all()):
        return None
    values = measures(sizes)
    logits = sum(c.direction * SHARPNESS * np.log(values[c.dimension]) for c in claims)
    weights = np.exp(logits - np.max(logits))
    return weights / weights.sum()
