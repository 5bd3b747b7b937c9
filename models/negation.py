"""Negation scope: "the chest without legs" -> ("the chest", ["legs"]).

A pooled sentence embedding barely moves when a phrase is negated (benchmarks/probes.py: "with legs" and
"without legs" land closer than two part words do), so a model reading it picks the object that has
what the expression rules out. Splitting off what is negated lets the text encoder say "like this, unlike
that" (encoders.MiniLMCNNEncoder subtracts the negated phrases' features), for zero-shot and trained heads
alike. The rules are plain English cue words and clause boundaries, not the dataset generator's templates.
"""

from __future__ import annotations

import re

# Cue phrases, longest first, that open a negated scope; "not the one with X" negates "the one with X".
CUES = tuple(sorted((
    "without", "with no", "no", "not", "never", "lacks", "lacking", "lacks any", "missing", "minus", "none of",
    "isn't", "is not", "aren't", "are not", "isnt", "doesn't have", "does not have", "doesnt have", "don't have",
    "do not have", "has no", "have no", "that has no", "that isn't", "that is not", "that doesn't have",
    "that does not have", "that lacks", "which isn't", "which is not", "which has no", "which lacks",
    "without any", "with not", "not any", "not a single"), key=lambda cue: -len(cue.split())))
# A scope ends at punctuation, "but", a new cue, or "and"/"or"/"that"/"which" opening a new predicate.
HARD_BREAKS = frozenset({",", ";", ".", "!", "?", "but", "though", "although"})
CLAUSE_OPENERS = frozenset({"that", "which", "with", "has", "have", "having", "is", "it's", "its", "whose", "only",
                            "single", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten"})
JOINERS = frozenset({"and", "or", "but", ",", ";"})
DETERMINERS = frozenset({"any", "a", "an"})
GENERIC_REMAINDER = "the object"

TOKEN = re.compile(r"\w+(?:'\w+)?|[,;.!?]")


CUE_WORDS = tuple(cue.split() for cue in CUES)


def _cue_at(words: list[str], i: int) -> int:
    """Length in words of the cue phrase starting at words[i] (lower-cased words), 0 where none does."""
    for parts in CUE_WORDS:
        if words[i:i + len(parts)] == parts:
            return len(parts)
    return 0


def _scope_end(words: list[str], start: int) -> int:
    """Index one past the negated scope that begins at words[start] (lower-cased words)."""
    i = start
    while i < len(words):
        word = words[i]
        if word in HARD_BREAKS or (i > start and _cue_at(words, i)):
            return i
        if word in ("and", "or") and i + 1 < len(words) and \
                (words[i + 1] in CLAUSE_OPENERS or words[i + 1].isdigit() or _cue_at(words, i + 1)):
            return i
        if i > start and word in ("that", "which", "whose"):
            return i
        i += 1
    return i


def split_negation(text: str) -> tuple[str, list[str]]:
    """(what the expression says is there, [each phrase it says is not]); no negation -> (text, [])."""
    words = TOKEN.findall(text)
    lowered = [w.lower() for w in words]
    kept: list[str] = []
    negated: list[str] = []
    i = 0
    while i < len(words):
        cue = _cue_at(lowered, i)
        if not cue:
            kept.append(words[i])
            i += 1
            continue
        end = _scope_end(lowered, i + cue)
        scope = words[i + cue:end]
        while scope and scope[0].lower() in DETERMINERS:
            scope = scope[1:]
        if scope:
            negated.append(" ".join(scope))
        while end < len(words) and lowered[end] in JOINERS:
            end += 1
        i = end
        while kept and kept[-1].lower() in JOINERS | {"with", "that", "which"}:
            kept.pop()
    if not negated:
        return text, []
    remainder = " ".join(w for w in kept if w not in (",", ";", ".", "!", "?")).strip()
    return remainder or GENERIC_REMAINDER, negated
