"""Referring expressions built from claims that are checked against what the views show of both objects.

An expression is a few claims about the referent (its colour, a part, a count, a shape word, a
comparison with the other object) put into words. Each claim's verdict on an object is true, false
or undecided, from what its rendered views show (visibility.Look: parts that can be made out,
colour shares, proportions) and, for comparisons, by a margin a person can see. Every claim is true of
the referent and at least one is false of the distractor, so the expression is discriminative by
construction.

facts (generate.object_facts): an object's attributes, with the colours the views show, plus
"category", "role_colors" and the Look's fields ("visible" = the views showing each part role).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from snare_ros.constants import NUM_VIEWS
from snare_ros.sim.objects import COLOR_SYNONYMS

from .language import (
    COMPARATIVES,
    COUNTABLE,
    GENERIC_NOUNS,
    NOUNS,
    NUMBER_WORDS,
    PART_COMPARATIVES,
    PARTS,
    SHAPE_MEASURES,
    SHAPE_OPPOSITES,
    SHAPE_PHRASES,
)
from .visibility import MIN_VIEWS_SHOWN

# Margins a person can see in the views: proportions (the object's height/width) and a part's share
# of its object's pixels.
PROPORTION_RATIO = 1.25
# ... and the views' silhouettes must show it too, by the margin benchmarks/simsnare_audit.py judges them by.
SHOWN_PROPORTION_RATIO = 1.1
# Objects lying flat (a hammer, a spatula) have no height one would compare: "the taller hammer".
MIN_STANDING_RATIO = 0.35
PART_SHARE_RATIO = 1.5
# Colour shares of an object's pixels: a main colour covers at least MAIN_SHARE of them; a colour
# under TRACE_SHARE is not there to the eye; an accent covers at least ACCENT_SHARE.
# under TRACE_SHARE is not there to the eye; an accent covers ACCENT_SHARE to MAX_ACCENT_SHARE; an
# object of one colour has less than 1 - MONO_SHARE of any other.
MAIN_SHARE, TRACE_SHARE, ACCENT_SHARE, MAX_ACCENT_SHARE, MONO_SHARE = 0.5, 0.02, 0.08, 0.3, 0.985
WEIGHTS = {
    True: {"color": 5.0, "part_color": 1.2, "also_color": 1.5, "mono": 0.6, "not_color": 0.5, "has": 0.8,
           "count": 0.6, "lacks": 0.3, "shape": 0.8, "bigger": 0.5, "part_bigger": 0.2, "noun": 1.0},
    False: {"has": 2.0, "count": 2.0, "lacks": 0.8, "shape": 2.0, "bigger": 1.5, "part_bigger": 0.8, "noun": 1.0},
}
MISSPELLING_RATE = 0.03
# Claims about a part that some views hide are favoured, so that one view is often not enough.
VIEW_DEPENDENT_BOOST = 2.5
SIZE_WORDS = frozenset({"tall", "short", "low", "narrow", "wide", "flat", "thin", "squat"})


@dataclass(frozen=True)
class Claim:
    """kind is one of noun, color, not_color, mono, also_color, part_color, has, lacks, count, shape,
    bigger (value = dimension), part_bigger; direction +1/-1 for comparisons."""

    kind: str
    value: str = ""
    role: str = ""
    number: int = 0
    direction: int = 0

    def holds(self, obj: dict, other: dict) -> bool:
        """Do the views show the claim true of obj, told apart from other?"""
        return self.verdict(obj, other) is True

    def fails(self, obj: dict, other: dict) -> bool:
        """Do the views show the claim false of obj?"""
        return self.verdict(obj, other) is False

    def verdict(self, obj: dict, other: dict) -> bool | None:
        """True or False where the views show it, None where a person looking could not tell."""
        if self.kind == "noun":
            return self.value in NOUNS[obj["category"]]
        if self.kind in COLOR_VERDICTS:
            return COLOR_VERDICTS[self.kind](obj["color_share"].get(self.value, 0.0), obj["color"] == self.value)
        if self.kind in ("has", "lacks"):
            has = part_verdict(obj, self.role)
            return has if has is None or self.kind == "has" else not has
        if self.kind == "part_color":
            return part_color_verdict(obj, self.role, self.value)
        if self.kind == "count":
            return count_verdict(obj, self.role, self.number)
        if self.kind == "shape":
            return shape_verdict(obj, other, self.value)
        if self.kind == "bigger":
            if min(real_proportion(o) for o in (obj, other)) < MIN_STANDING_RATIO:
                return None
            return proportion_verdict(obj, other, self.direction if self.value == "height" else -self.direction)
        if self.kind == "part_bigger":
            if not (part_verdict(obj, self.role) and part_verdict(other, self.role)):
                return None
            mine, theirs = obj["part_share"][self.role], other["part_share"][self.role]
            return compare(mine, theirs, self.direction, PART_SHARE_RATIO)
        raise ValueError(f"unknown claim kind {self.kind!r}")

    def to_json(self, telling: bool) -> dict:
        return {"kind": self.kind, "value": self.value, "role": self.role, "number": self.number,
                "direction": self.direction, "telling": telling}


def three_way(true: bool, false: bool) -> bool | None:
    return True if true else False if false else None


COLOR_VERDICTS = {
    "color": lambda share, main: three_way(main and share >= MAIN_SHARE, share < 0.2),
    "not_color": lambda share, main: three_way(share < TRACE_SHARE, main and share >= MAIN_SHARE),
    "mono": lambda share, main: three_way(share >= MONO_SHARE, share < MONO_SHARE - 0.1),
    "also_color": lambda share, main: three_way(not main and ACCENT_SHARE <= share <= MAX_ACCENT_SHARE,
                                                share < TRACE_SHARE / 2),
}


def part_verdict(obj: dict, role: str) -> bool | None:
    """Has obj the part? True where enough views show it, False where it has none, else None."""
    if obj["parts"].get(role, 0) == 0:
        return False
    return True if len(obj["visible"].get(role, ())) >= MIN_VIEWS_SHOWN else None


def part_color_verdict(obj: dict, role: str, color: str) -> bool | None:
    has = part_verdict(obj, role)
    if has is not True:
        return has
    colors = obj["role_colors"][role]
    return True if colors == [color] else False if color not in colors else None


def count_verdict(obj: dict, role: str, number: int) -> bool | None:
    """True where one view shows exactly that many apart; False where it has none or more are seen."""
    count, seen = obj["parts"].get(role, 0), obj["seen_count"].get(role, 0)
    if count == 0 or seen > number:
        return False
    if count == number and obj["countable"].get(role):
        return True
    return False if obj["countable"].get(role) else None


def shape_verdict(obj: dict, other: dict, word: str) -> bool | None:
    """A shape word is true of obj where its recipe says so and the views measure it (by a margin
    against the other object) where they can; false where obj has an opposite word that they show."""
    measured = SHAPE_MEASURES.get(word)
    if measured is None:
        margin = True
    else:
        quantity, sign = measured
        margin = margin_verdict(obj, other, quantity, sign) is True
    if word in obj["shape"]:
        return True if margin else None
    opposite = any(w in obj["shape"] for w in SHAPE_OPPOSITES.get(word, ()))
    if measured is None:
        return False if opposite else None
    reverse = margin_verdict(obj, other, quantity, -sign) is True
    return False if opposite and reverse else None


def margin_verdict(obj: dict, other: dict, quantity: str, sign: int) -> bool | None:
    """Does obj exceed other in the quantity (proportions or a part's share of the pixels) by its margin?"""
    if quantity == "proportion":
        return proportion_verdict(obj, other, sign)
    return compare(obj["part_share"].get(quantity, 0.0), other["part_share"].get(quantity, 0.0), sign,
                   PART_SHARE_RATIO)


def real_proportion(obj: dict) -> float:
    return obj["height"] / obj["width"]


def proportion_verdict(obj: dict, other: dict, sign: int) -> bool | None:
    """The objects' own height/width ratios compared by PROPORTION_RATIO, where the views' silhouettes show the
    same by SHOWN_PROPORTION_RATIO. The silhouettes alone would not do: how tall an object looks depends as much
    on how high the camera stood as on the object, so a claim judged on them holds of one camera and not of the
    object; the object's ratios alone would claim what its views may not show."""
    real = compare(real_proportion(obj), real_proportion(other), sign, PROPORTION_RATIO)
    shown = compare(obj["proportion"], other["proportion"], sign, SHOWN_PROPORTION_RATIO)
    return real if real is not None and shown is real else None


def compare(mine: float, theirs: float, sign: int, ratio: float) -> bool | None:
    """True where mine exceeds theirs by the ratio (in the sign's direction), False where the reverse
    holds, else None."""
    if sign < 0:
        mine, theirs = theirs, mine
    return three_way(mine > theirs * ratio, mine * ratio < theirs) if mine > 0 and theirs > 0 else None


@dataclass(frozen=True)
class Expression:
    text: str
    visual: bool
    claims: tuple[Claim, ...]


def view_dependent(claim: Claim, referent: dict, distractor: dict) -> bool:
    """Is the claim about a part that some view of its owner (the distractor, for "lacks") hides?"""
    owner = distractor if claim.kind == "lacks" else referent
    return bool(claim.role) and len(owner["visible"].get(claim.role, ())) < NUM_VIEWS


def discriminative(claims: tuple[Claim, ...], referent: dict, distractor: dict) -> bool:
    """Every claim shown true of the referent, and at least one shown false of the distractor."""
    return all(c.holds(referent, distractor) for c in claims) and any(c.fails(distractor, referent) for c in claims)


def proposed_claims(referent: dict, distractor: dict, visual: bool) -> list[Claim]:
    """What the recipes make true of the referent and a person could check by looking (or, for
    blind expressions, by shape alone), before the views are consulted."""
    claims = [Claim("noun", w) for w in NOUNS[referent["category"]]]
    for role, n in referent["parts"].items():
        if not (visual or PARTS[role][2]):
            continue
        claims.append(Claim("has", role=role))
        if role in COUNTABLE:
            claims.append(Claim("count", role=role, number=n))
        if visual and len(referent["role_colors"][role]) == 1:
            claims.append(Claim("part_color", referent["role_colors"][role][0], role))
        claims += [Claim("part_bigger", role=role, direction=d) for d in (1, -1)]
    claims += [Claim("lacks", role=role, number=n) for role, n in distractor["parts"].items()
               if role not in referent["parts"] and (visual or PARTS[role][2])]
    claims += [Claim("shape", w) for w in referent["shape"] if w in SHAPE_MEASURES or w in SHAPE_OPPOSITES]
    claims += [Claim("bigger", dim, direction=d) for dim in ("height", "width") for d in (1, -1)]
    if visual:
        claims += [Claim("color", referent["color"]), Claim("not_color", distractor["color"]),
                   Claim("mono", referent["color"])]
        claims += [Claim("also_color", c) for c in referent["colors"]]
    return claims


def candidate_claims(referent: dict, distractor: dict, visual: bool, rejected: Counter | None = None) -> list[Claim]:
    """The proposed claims the views show true of the referent; rejected counts, by kind, those the
    views leave undecided (those they show false are simply false)."""
    kept = []
    for claim in proposed_claims(referent, distractor, visual):
        verdict = claim.verdict(referent, distractor)
        if verdict:
            kept.append(claim)
        elif verdict is None and rejected is not None:
            rejected[f"{claim.kind}: not shown true of the referent"] += 1
    return kept


def describe(referent: dict, distractor: dict, visual: bool, rng: np.random.Generator,
             count: int = 3, rejected: Counter | None = None) -> list[Expression]:
    """Up to count different expressions for the referent against the distractor; rejected counts, by
    kind, the claims the views could not show true of the referent or false of the distractor."""
    claims = candidate_claims(referent, distractor, visual, rejected)
    telling = [c for c in claims if c.fails(distractor, referent)]
    if rejected is not None:
        for claim in claims:
            if claim not in telling and claim.verdict(distractor, referent) is None:
                rejected[f"{claim.kind}: not shown false of the distractor"] += 1
    if not telling:
        return []
    boosted = {c for c in telling if view_dependent(c, referent, distractor)}
    out: dict[str, Expression] = {}
    for _ in range(count * 10):
        chosen = compose(telling, claims, visual, boosted, rng)
        text = realise(chosen, referent, rng)
        out.setdefault(text, Expression(text, visual, chosen))
        if len(out) == count:
            break
    return list(out.values())


def weighted_pick(claims: list[Claim], visual: bool, boosted: set[Claim], rng: np.random.Generator) -> Claim:
    weights = np.array([WEIGHTS[visual].get(c.kind, 0.1) * (VIEW_DEPENDENT_BOOST if c in boosted else 1.0)
                        for c in claims])
    return claims[int(rng.choice(len(claims), p=weights / weights.sum()))]


def compose(telling: list[Claim], claims: list[Claim], visual: bool, boosted: set[Claim],
            rng: np.random.Generator) -> tuple[Claim, ...]:
    """One telling claim, sometimes a second, often the noun, sometimes a common detail for length."""
    chosen = [weighted_pick(telling, visual, boosted, rng)]
    others = [c for c in telling if compatible(c, chosen)]
    if others and rng.random() < (0.1 if visual else 0.45):
        chosen.append(weighted_pick(others, visual, boosted, rng))
    nouns = [c for c in claims if c.kind == "noun"]
    if not any(c.kind == "noun" for c in chosen) and rng.random() < (0.7 if visual else 0.4):
        chosen.append(nouns[int(rng.integers(len(nouns)))])
    details = [c for c in claims if c.kind in ("shape", "has") and compatible(c, chosen)]
    if details and rng.random() < (0.05 if visual else 0.35):
        chosen.append(details[int(rng.integers(len(details)))])
    return tuple(chosen)


def compatible(claim: Claim, chosen: list[Claim]) -> bool:
    """Not a second claim of the same kind or about the same part, nor an absolute size word next to
    a comparison ("wider and narrow")."""
    for other in chosen:
        if claim.kind == other.kind or (claim.role and claim.role == other.role):
            return False
        if (claim.role and claim.role in other.value.split()) or (other.role and other.role in claim.value.split()):
            return False
        if {claim.kind, other.kind} == {"shape", "bigger"} and (claim.value in SIZE_WORDS or other.value in SIZE_WORDS):
            return False
    return True


def pick(options, rng: np.random.Generator):
    return options[int(rng.integers(len(options)))]


def part_words(role: str, plural: bool, rng: np.random.Generator) -> str:
    singular, plurals, _ = PARTS[role]
    return pick(plurals if plural else singular, rng)


def article(word: str) -> str:
    return "an" if word[0] in "aeiou" else "a"


def number_word(n: int, rng: np.random.Generator) -> str:
    return str(n) if rng.random() < 0.15 or n >= len(NUMBER_WORDS) else NUMBER_WORDS[n]


@dataclass
class Phrases:
    """Slots of an expression: the noun, pre-noun modifiers, and what follows the noun."""

    noun: str = ""
    comparatives: list[str] = field(default_factory=list)
    adjectives: list[str] = field(default_factory=list)
    colors: list[str] = field(default_factory=list)
    after: list[str] = field(default_factory=list)
    withs: list[str] = field(default_factory=list)
    negations: list[str] = field(default_factory=list)
    lacking: list[str] = field(default_factory=list)


def realise(claims: tuple[Claim, ...], referent: dict, rng: np.random.Generator) -> str:
    """Words for the claims, in one of several orders, with optional words and rare misspellings."""
    ph = Phrases()
    for claim in claims:
        add_phrase(ph, claim, claims, referent["parts"], rng)
    text = arrange(ph, rng)
    if rng.random() < MISSPELLING_RATE:
        text = misspell(text, rng)
    if rng.random() < 0.15:
        text = text[0].upper() + text[1:]
    if rng.random() < 0.08:
        text += "."
    return text


def add_phrase(ph: Phrases, claim: Claim, claims: tuple[Claim, ...], counts: dict[str, int],
               rng: np.random.Generator) -> None:
    color_word = pick(COLOR_SYNONYMS[claim.value], rng) if claim.value in COLOR_SYNONYMS else ""
    kind = claim.kind
    if kind == "noun":
        ph.noun = claim.value
    elif kind == "color":
        ph.colors.insert(0, color_word)
    elif kind == "mono":
        ph.colors.insert(0, f"{pick(('solid', 'all'), rng)} {color_word}")
    elif kind == "also_color":
        if any(c.kind in ("color", "mono") for c in claims):
            ph.colors.append(color_word)
        else:
            ph.withs.append(pick((f"some {color_word}", f"{color_word} parts", f"{color_word} accents"), rng))
    elif kind == "not_color":
        ph.negations.append(pick((f"not {color_word}", f"that isn't {color_word}", f"that is not {color_word}"), rng))
    elif kind == "part_color":
        plural = counts[claim.role] > 1
        words = f"{color_word} {part_words(claim.role, plural, rng)}"
        ph.withs.append(words if plural else f"{article(color_word)} {words}")
    elif kind == "has":
        plural = counts[claim.role] > 1
        word = part_words(claim.role, plural, rng)
        ph.withs.append(word if plural else f"{article(word)} {word}")
    elif kind == "count":
        word = part_words(claim.role, claim.number != 1, rng)
        one = pick(("one", "a single", "only one"), rng)
        ph.withs.append(f"{one if claim.number == 1 else number_word(claim.number, rng)} {word}")
    elif kind == "lacks":
        word = part_words(claim.role, claim.number > 1, rng)
        some = word if claim.number > 1 else f"{article(word)} {word}"
        ph.negations.append(pick((f"without {some}", f"with no {word}", f"no {word}"), rng))
        ph.lacking.append(some)
    elif kind == "shape":
        phrase = SHAPE_PHRASES.get(claim.value)
        if phrase is None:
            ph.adjectives.append(claim.value)
        elif phrase.startswith("with "):
            ph.withs.append(phrase[len("with "):])
        else:
            ph.after.append(phrase)
    elif kind == "bigger":
        ph.comparatives.append(pick(COMPARATIVES[(claim.value, claim.direction)], rng))
    elif kind == "part_bigger":
        plural = counts[claim.role] > 1
        ph.withs.append(f"{pick(('the ', ''), rng)}{pick(PART_COMPARATIVES[claim.direction], rng)} "
                        f"{part_words(claim.role, plural, rng)}")


def arrange(ph: Phrases, rng: np.random.Generator) -> str:
    """Put the phrases in one of several word orders."""
    noun = ph.noun
    modifiers = ph.comparatives + ph.adjectives + ([" and ".join(ph.colors)] if ph.colors else [])
    withs = " and ".join(ph.withs)
    tail = " ".join(filter(None, [" ".join(ph.after), f"with {withs}" if withs else "", ", ".join(ph.negations)]))
    if not noun and not modifiers and ph.withs and not ph.after and rng.random() < 0.5:
        return " ".join(filter(None, [f"has {withs}", ", ".join(ph.negations)]))
    if not noun and not modifiers and not ph.withs and len(ph.lacking) == 1 and rng.random() < 0.5:
        return f"not the one with {ph.lacking[0]}"
    if noun and modifiers and not ph.comparatives and rng.random() < 0.15:
        return " ".join(filter(None, [f"{noun} that is {' and '.join(modifiers)}", tail]))
    if not noun and modifiers and not tail and rng.random() < 0.3:
        return " and ".join(modifiers) if len(modifiers) > 1 else modifiers[0]
    noun = noun or pick(GENERIC_NOUNS, rng)
    if ph.comparatives or noun in GENERIC_NOUNS:
        det = "the" if rng.random() < 0.8 else ""
    else:
        det = pick(("", "", "", "", "a", "the"), rng)
    if det == "a":
        det = article(" ".join(modifiers + [noun]))
    return " ".join(filter(None, [det, " ".join(modifiers), noun, tail]))


def misspell(text: str, rng: np.random.Generator) -> str:
    """Swap, drop or double one letter of one longer word, as hurried typists do."""
    words = text.split(" ")
    long_words = [i for i, w in enumerate(words) if len(w) >= 5 and w.isalpha()]
    if not long_words:
        return text
    i = pick(long_words, rng)
    w = words[i]
    k = int(rng.integers(1, len(w) - 1))
    words[i] = pick((w[:k] + w[k + 1] + w[k] + w[k + 2:], w[:k] + w[k + 1:], w[:k] + w[k] + w[k:]), rng)
    return " ".join(words)
