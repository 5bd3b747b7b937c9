"""Per-view captions: what one view of an object shows, as alt-text a web image might carry.

The offline image encoder is pre-trained on these captions, not on the referring expressions, so
that it plays CLIP's part: aligned with language about what is in an image, but never shown the
SimSNARE task (two objects, comparisons, negation). A caption only names parts its view shows and
sometimes says where the camera is, so the features it teaches are view-dependent, as CLIP's are.

A caption comes with its facts ("noun:mug", "part:handle", "lacks:lid", "view:2", ...); a caption is true of an
image when its facts are a subset of the image's (view_facts), which is how pre-training tells true
pairs from false ones within a batch. A counterfactual caption is false of its view by one fact (a part the
object lacks said to be there, one it shows said to be missing, a colour or a count changed): the hard
negatives of NegCLIP (Yuksekgonul et al., 2023), so that an image must tell "a mug with a lid" from "a mug
without a lid", not only a mug from a pan.
"""

from __future__ import annotations

import numpy as np

from snare_ros.constants import NUM_VIEWS
from snare_ros.sim.objects import COLOR_SYNONYMS

from .expressions import article, pick
from .language import COUNTABLE, NOUNS, NUMBER_WORDS, PARTS, SHAPE_PHRASES

VIEW_PHRASES = ("from the front", "from the front left", "from the left", "from the back left", "from behind",
                "from the back right", "from the right", "from the front right")
PREFIXES = ("", "", "a photo of", "a picture of", "a render of", "an image of")
COLOR_RATE, SHAPE_RATE, PART_RATE, PART_COLOR_RATE, COUNT_RATE, VIEW_RATE = 0.8, 0.35, 0.5, 0.4, 0.5, 0.3
# Captions that say which part an object lacks ("a mug without a lid"), as alt-text sometimes does: the
# encoder learns what "without" does to a phrase from language about images, not from the task.
LACKS_RATE = 0.25


def view_facts(obj: dict, view: int) -> frozenset[str]:
    """Everything a caption may say of this view of obj (an objects.json entry)."""
    attributes = obj["attributes"]
    facts = {f"noun:{obj['category']}", f"color:{attributes['color']}", f"view:{view}"}
    facts |= {f"shape:{word}" for word in attributes["shape"]}
    facts |= {f"lacks:{role}" for role in PARTS if role not in attributes["parts"]}
    for role, count in attributes["parts"].items():
        if view not in obj["visible"].get(role, ()):
            continue
        facts |= {f"part:{role}", f"part_color:{role}:{attributes['part_colors'][role]}"}
        if role in COUNTABLE and view in obj["countable"].get(role, ()):
            facts.add(f"count:{role}:{count}")
    return frozenset(facts)


def part_phrase(role: str, count: int, color: str | None, counted: bool, rng: np.random.Generator) -> str:
    singular, plurals, _ = PARTS[role]
    word = pick(plurals if count > 1 else singular, rng)
    color_word = f"{pick(COLOR_SYNONYMS[color], rng)} " if color else ""
    if counted:
        number = "one" if count == 1 else (NUMBER_WORDS[count] if count < len(NUMBER_WORDS) else str(count))
        return f"{number} {color_word}{word}"
    if count > 1:
        return f"{color_word}{word}"
    return f"{article(color_word or word)} {color_word}{word}"


def lacks_phrase(role: str, rng: np.random.Generator) -> str:
    word = pick(PARTS[role][0], rng)
    return pick((f"without {article(word)} {word}", f"with no {word}"), rng)


def opening(noun_phrase: str, rng: np.random.Generator) -> str:
    """The noun phrase with its article, after an alt-text prefix ("a render of") or none."""
    return " ".join(filter(None, [pick(PREFIXES, rng), article(noun_phrase), noun_phrase]))


def caption(obj: dict, view: int, rng: np.random.Generator, absent: tuple[str, ...] = ()) -> tuple[str, frozenset[str]]:
    """One caption of this view and the facts it states (always a subset of view_facts); absent are
    parts that other objects of its category have and it lacks, which the caption may say it lacks."""
    attributes = obj["attributes"]
    facts = {f"noun:{obj['category']}"}
    words: list[str] = []
    if rng.random() < SHAPE_RATE and attributes["shape"]:
        shape = pick(sorted(attributes["shape"]), rng)
        facts.add(f"shape:{shape}")
    else:
        shape = ""
    if shape and shape not in SHAPE_PHRASES:
        words.append(shape)
    if rng.random() < COLOR_RATE:
        words.append(pick(COLOR_SYNONYMS[attributes["color"]], rng))
        facts.add(f"color:{attributes['color']}")
    words.append(pick(NOUNS[obj["category"]], rng))
    withs = [SHAPE_PHRASES[shape].removeprefix("with ")] if shape in SHAPE_PHRASES else []
    for role, count in sorted(attributes["parts"].items()):
        if view not in obj["visible"].get(role, ()) or rng.random() >= PART_RATE:
            continue
        color = attributes["part_colors"][role] if rng.random() < PART_COLOR_RATE else None
        counted = role in COUNTABLE and view in obj["countable"].get(role, ()) and rng.random() < COUNT_RATE
        withs.append(part_phrase(role, count, color, counted, rng))
        facts.add(f"part:{role}")
        if color:
            facts.add(f"part_color:{role}:{color}")
        if counted:
            facts.add(f"count:{role}:{count}")
    text = opening(" ".join(words), rng)
    if withs:
        text += " with " + " and ".join(withs)
    if absent and rng.random() < LACKS_RATE:
        role = pick(absent, rng)
        text += f"{' and' if withs else ''} {lacks_phrase(role, rng)}"
        facts.add(f"lacks:{role}")
    if rng.random() < VIEW_RATE:
        text += f", seen {VIEW_PHRASES[view]}"
        facts.add(f"view:{view}")
    return text, frozenset(facts)


def counterfactual(obj: dict, view: int, rng: np.random.Generator,
                   absent: tuple[str, ...] = ()) -> tuple[str, frozenset[str]]:
    """A caption of this view false of it by exactly one fact, with its facts (the false one among them, so it
    stays true of any image that has them); the body's colour can always be changed."""
    attributes = obj["attributes"]
    shown = [role for role in sorted(attributes["parts"]) if view in obj["visible"].get(role, ())]
    counted = [role for role in shown if role in COUNTABLE and view in obj["countable"].get(role, ())]
    changes = [("has", role) for role in absent] + [("lacks", role) for role in shown]
    changes += [("part colour", role) for role in shown] + [("count", role) for role in counted]
    changes.append(("colour", ""))
    kind, role = changes[int(rng.integers(len(changes)))]
    facts = {f"noun:{obj['category']}"}
    color = attributes["color"]
    if kind == "colour":
        color = pick(sorted(set(COLOR_SYNONYMS) - {color}), rng)
    words = [pick(COLOR_SYNONYMS[color], rng)] if kind == "colour" or rng.random() < COLOR_RATE else []
    if words:
        facts.add(f"color:{color}")
    text = opening(" ".join([*words, pick(NOUNS[obj["category"]], rng)]), rng)
    if kind == "lacks":
        facts.add(f"lacks:{role}")
        return f"{text} {lacks_phrase(role, rng)}", frozenset(facts)
    if kind == "colour":
        return text, frozenset(facts)
    count = attributes["parts"].get(role, 1)
    part_color = None
    if kind == "part colour":
        part_color = pick(sorted(set(COLOR_SYNONYMS) - {attributes["part_colors"][role]}), rng)
        facts.add(f"part_color:{role}:{part_color}")
    if kind == "count":
        count = count + 1 if count == 1 or rng.random() < 0.5 else count - 1
        facts.add(f"count:{role}:{count}")
    facts.add(f"part:{role}")
    return f"{text} with {part_phrase(role, count, part_color, kind == 'count', rng)}", frozenset(facts)


def object_captions(obj: dict, rng: np.random.Generator, per_view: int,
                    absent: tuple[str, ...] = ()) -> list[list[tuple[str, frozenset[str]]]]:
    """[view][k] -> (caption, facts): per_view different captions of each of the 8 views where possible."""
    out = []
    for view in range(NUM_VIEWS):
        captions: dict[str, frozenset[str]] = {}
        for _ in range(per_view * 4):
            text, facts = caption(obj, view, rng, absent)
            captions.setdefault(text, facts)
            if len(captions) == per_view:
                break
        out.append(list(captions.items()))
    return out
