"""What an expression does with language, read from its words: the phenomena the report breaks accuracy
down by, so that a model that only reads body colour shows where it fails (negation, part colour, ...).

From the text alone, so that real SNARE's and independently written expressions are sorted as
SimSNARE's are.
"""

from __future__ import annotations

import re

from snare_ros.dataset.simsnare.language import COLOR_WORDS, COMPARATIVES, NUMBER_WORDS, PART_COMPARATIVES, PARTS

PHENOMENA = ("negation", "comparative", "part colour", "count", "function", "plain")
# Its own cue list, not models.negation's: the report must not find negation with the parser it evaluates
# (any word ending in "n't" counts here, whether or not the negation scope knows it).
NEGATIONS = frozenset({"not", "no", "without", "isn't", "aren't", "doesn't", "none", "never", "lacking", "nothing"})
COMPARATIVE_WORDS = frozenset(w for words in (*COMPARATIVES.values(), *PART_COMPARATIVES.values()) for w in words) | {
    "thicker", "fatter", "skinnier", "heavier", "lighter", "rounder", "deeper", "shallower", "bulkier", "bigger",
    "larger", "smaller", "longer", "shorter", "taller", "wider", "narrower", "higher", "lower"}
PART_WORDS = frozenset(w for singular, plural, _ in PARTS.values() for w in (*singular, *plural) if " " not in w)
COUNT_WORDS = frozenset(NUMBER_WORDS[1:]) | {"single", "pair", "both", "several", "many", "multiple"}
FUNCTION_WORDS = frozenset({"you", "you'd", "used", "use", "for", "put", "hold", "holds", "store", "keep", "sit",
                            "drink", "pour", "cook", "carry", "serve", "could", "would"})


def words(text: str) -> list[str]:
    return re.findall(r"[a-z0-9']+", text.lower())


def phenomena(text: str) -> frozenset[str]:
    """The phenomena of PHENOMENA an expression shows; "plain" when none."""
    tokens = words(text)
    found = set()
    if any(t in NEGATIONS or t.endswith("n't") for t in tokens):
        found.add("negation")
    if any(t in COMPARATIVE_WORDS for t in tokens):
        found.add("comparative")
    pairs = list(zip(tokens, tokens[1:], strict=False))
    if any(a in COLOR_WORDS and b in PART_WORDS for a, b in pairs):
        found.add("part colour")
    if any((a in COUNT_WORDS or a.isdigit()) and b in PART_WORDS for a, b in pairs):
        found.add("count")
    if any(t in FUNCTION_WORDS for t in tokens):
        found.add("function")
    return frozenset(found or {"plain"})
