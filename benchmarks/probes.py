"""Linear probes on frozen features: where the shipped model loses what SimSNARE's expressions talk about.

    .venv/bin/python benchmarks/probes.py [--dataset data/simsnare] [--checkpoint PATH] [--split fold|objects]
        [--objects N] [--text-combos N]

Image side: a logistic-regression probe per fact, fitted on the probe-train objects' views and scored on
the probe-test objects' views (balanced accuracy, 95% interval from a bootstrap over test objects, since
the views of one object are not independent). The encoder never saw a probe-test object: --split fold
(default) fits on the train fold and scores on the test fold, whose categories are unseen, as the
grounding heads are scored; --split objects scores on 30% of the val and test folds' objects and fits on
all the others, so the probe has seen their categories: is the fact in the features at all? Encoders:
the checkpoint's CNN at its projection output and before it; floors: the same CNN with random weights,
the 64 px crops downsampled to 16 px as raw pixels, colour histograms of the crops at 64 px and at
the stored size (which colours a view shows, wherever they are: does the resolution keep a part's colour),
and the crops' silhouette profiles (the outline alone, measured the same way for every category).

Text side: sentences from templates over the generator's vocabulary (language.py), each task holding
out words and templates: negation ("with a handle" / "without a handle"), part-colour binding ("a red
pan with a black handle" / "a black pan with a red handle", probed for the body's and the part's colour:
which of the two colours named the probe puts there), colour, noun and comparative synonyms (fitted on
one word, scored on its synonyms), counts. Encoders: bag of words (the floor: the words alone), frozen
MiniLM's pooled sentence embedding, and the checkpoint's projection of it. For each task also the
cosine similarity of minimal pairs (a, b) against a control (a, c) that changes one other word instead
("closer": the share of triples where b is nearer a than c is) and against unrelated sentences.

The last line of stdout is one JSON object with every probe.
"""

from __future__ import annotations

import argparse
import functools
import json
import time
import warnings
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import torch
from sklearn.exceptions import ConvergenceWarning
from sklearn.feature_extraction.text import CountVectorizer
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from threadpoolctl import threadpool_limits

from snare_ros.constants import NUM_VIEWS
from snare_ros.dataset.simsnare.expressions import article
from snare_ros.dataset.simsnare.language import COMPARATIVES, COUNTABLE, NOUNS, NUMBER_WORDS, PARTS
from snare_ros.dataset.snare_format import view_key
from snare_ros.models import load_grounding_model
from snare_ros.models.encoders import (
    HISTOGRAM_DIM,
    MiniLMCNNEncoder,
    SmallImageNet,
    colour_histograms,
    minilm_embeddings,
    object_pixels,
    silhouette_log_aspect,
)
from snare_ros.models.training.contrastive import load_view_images
from snare_ros.sim.objects import COLOR_SYNONYMS

HELD_OUT_PERCENT = 30
BOOTSTRAP = 300
PIXEL_SIDE = 16
SILHOUETTE_BANDS = 16  # horizontal and vertical bands of the crop: 4 px each at 64 px
BATCH = 256
PROBE_C = 1.0
PROBE_ITERATIONS = 300
COUNTS = (2, 3, 4, 5)
COLORS = sorted(COLOR_SYNONYMS)
Features = np.ndarray


def held_out(name: str) -> bool:
    """A fixed 30% of objects or words, the same on every run and every machine."""
    return zlib.crc32(name.encode()) % 100 < HELD_OUT_PERCENT


# ----------------------------------------------------------------------------------------------- probes

def bootstrap_score(truth: np.ndarray, predicted: np.ndarray, groups: np.ndarray,
                    rng: np.random.Generator) -> tuple[float, float, float]:
    """Balanced accuracy (mean recall over the true classes) and a 95% interval: each class's recall is
    resampled over the groups (objects) holding that class, so that no resample loses a class."""
    classes, y = np.unique(truth, return_inverse=True)
    _, g = np.unique(groups, return_inverse=True)
    correct = np.zeros((g.max() + 1, len(classes)))
    total = np.zeros_like(correct)
    np.add.at(total, (g, y), 1)
    np.add.at(correct, (g, y), truth == predicted)
    recalls = np.empty((BOOTSTRAP, len(classes)))
    for k in range(len(classes)):
        held = total[:, k] > 0
        weights = rng.multinomial(held.sum(), np.full(held.sum(), 1 / held.sum()), size=BOOTSTRAP)
        recalls[:, k] = (weights @ correct[held, k]) / (weights @ total[held, k])
    lo, hi = np.percentile(recalls.mean(1), [2.5, 97.5])
    return float(np.mean(correct.sum(0) / total.sum(0))), float(lo), float(hi)


def fit_probe(train_x: Features, train_y: np.ndarray):
    model = make_pipeline(StandardScaler(), LogisticRegression(C=PROBE_C, max_iter=PROBE_ITERATIONS,
                                                               class_weight="balanced"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return model.fit(train_x, train_y)


def summary(score: tuple[float, float, float], chance: float, n: int, classes: int) -> dict:
    value, lo, hi = score
    return {"score": round(100 * value, 1), "lo": round(100 * lo, 1), "hi": round(100 * hi, 1),
            "chance": round(100 * chance, 1), "kappa": round((value - chance) / (1 - chance), 3),
            "classes": classes, "n_test": n}


def probe(train_x: Features, train_y: np.ndarray, test_x: Features, test_y: np.ndarray, groups: np.ndarray,
          rng: np.random.Generator) -> tuple[dict, np.ndarray, np.ndarray] | None:
    """(summary, kept test rows, predictions); None where train or test lacks two classes."""
    keep = np.isin(test_y, train_y)
    if len(np.unique(train_y)) < 2 or len(np.unique(test_y[keep])) < 2:
        return None
    predicted = fit_probe(train_x, train_y).predict(test_x[keep])
    classes = len(np.unique(test_y[keep]))
    return (summary(bootstrap_score(test_y[keep], predicted, groups[keep], rng), 1 / classes, int(keep.sum()),
                    classes), keep, predicted)


# ----------------------------------------------------------------------------------------------- image side

@dataclass(frozen=True)
class ViewTask:
    """A fact per view of the probed objects: label -1 where it does not apply (e.g. the part is hidden)."""

    name: str
    family: str
    labels: np.ndarray  # [O * 8] int


def split_objects(objects: dict[str, dict], split: str, limit: int | None) -> tuple[list[str], list[str]]:
    """(probe-train ids, probe-test ids), at most `limit` each, chosen by a fixed hash of the id. Probe-test
    objects are never the encoder's pre-training (train fold) objects: "fold" scores on the test fold's
    unseen categories, "objects" on a held-out 30% of the val and test folds' objects, fitting on the rest
    (so the probe, not the encoder, has seen their categories)."""
    if split == "fold":
        train = [o for o, v in objects.items() if v["fold"] == "train"]
        test = [o for o, v in objects.items() if v["fold"] == "test"]
    else:
        test = [o for o, v in objects.items() if v["fold"] != "train" and held_out(o)]
        train = [o for o in objects if o not in set(test)]

    def capped(ids: list[str]) -> list[str]:
        return sorted(sorted(ids, key=lambda o: zlib.crc32(o.encode()))[:limit])
    return capped(train), capped(test)


def frequent(counts_train: dict[str, int], counts_test: dict[str, int], minimum: int) -> list[str]:
    return sorted(k for k in counts_train if counts_train[k] >= minimum and counts_test.get(k, 0) >= minimum)


def object_counts(objects: list[dict], key: Callable[[dict], list[str]]) -> dict[str, int]:
    counts: dict[str, int] = {}
    for obj in objects:
        for name in set(key(obj)):
            counts[name] = counts.get(name, 0) + 1
    return counts


def per_view(objects: list[dict], label: Callable[[dict, int], int]) -> np.ndarray:
    return np.array([label(obj, v) for obj in objects for v in range(NUM_VIEWS)])


def shown(obj: dict, role: str, view: int) -> bool:
    return obj["attributes"]["parts"].get(role, 0) > 0 and view in obj["visible"].get(role, ())


def part_roles(obj: dict) -> list[str]:
    return [r for r, n in obj["attributes"]["parts"].items() if n > 0 and obj["visible"].get(r)]


def coloured_roles(obj: dict) -> list[str]:
    """Roles whose colour is not the body's: a probe can only name them by looking at the part."""
    attributes = obj["attributes"]
    return [r for r in part_roles(obj) if attributes["part_colors"].get(r) not in (None, attributes["color"])]


def counted_roles(obj: dict) -> list[str]:
    return [r for r in part_roles(obj) if r in COUNTABLE and obj.get("countable", {}).get(r)]


def part_tasks(train: list[dict], test: list[dict], minimum: int) -> list[ViewTask]:
    """Presence in the view, colour where it is not the body's, count where a view shows every one."""
    objects = train + test

    def common(key: Callable[[dict], list[str]]) -> list[str]:
        return frequent(object_counts(train, key), object_counts(test, key), minimum)
    return ([ViewTask(f"part {r}", "part present in view", per_view(objects, lambda o, v, r=r: int(shown(o, r, v))))
             for r in common(part_roles)]
            + [ViewTask(f"part colour {r}", "part colour (not body's)", per_view(
                objects, lambda o, v, r=r: COLORS.index(o["attributes"]["part_colors"][r])
                if shown(o, r, v) and r in coloured_roles(o) else -1)) for r in common(coloured_roles)]
            + [ViewTask(f"count {r}", "part count", per_view(
                objects, lambda o, v, r=r: o["attributes"]["parts"][r] if v in o["countable"].get(r, ()) else -1))
               for r in common(counted_roles)])


def view_tasks(train: list[dict], test: list[dict], minimum: int) -> list[ViewTask]:
    """The facts probed, over train + test objects in that order; roles and words frequent on both sides."""
    objects = train + test
    def ratio(o: dict) -> float:
        return o["attributes"]["height"] / o["attributes"]["width"]
    edges = np.quantile([ratio(o) for o in train], [1 / 3, 2 / 3])

    def shapes(o: dict) -> list[str]:
        return list(o["attributes"]["shape"])
    having = object_counts(objects, shapes)
    words = [w for w in frequent(object_counts(train, shapes), object_counts(test, shapes), minimum)
             if len(objects) - having[w] >= minimum]
    return [ViewTask("body colour", "body colour",
                     per_view(objects, lambda o, v: COLORS.index(o["attributes"]["color"]))),
            ViewTask("view (azimuth)", "view (azimuth)", per_view(objects, lambda o, v: v)),
            ViewTask("proportion (h/w tertile)", "proportion (h/w tertile)",
                     per_view(objects, lambda o, v: int(np.searchsorted(edges, ratio(o))))),
            *part_tasks(train, test, minimum),
            *[ViewTask(f"shape {w}", "shape word", per_view(objects, lambda o, v, w=w: int(w in shapes(o))))
              for w in words]]


def cnn_features(net: SmallImageNet, images: torch.Tensor) -> tuple[Features, Features]:
    """(the read-out's input: conv features, channel maxima if pooled, part shares with part_roles and colour
    histograms, its output [N, 512]) in one pass."""
    captured: list[torch.Tensor] = []
    hook = net.readout.register_forward_hook(lambda module, inputs, output: captured.append(inputs[0]))
    try:
        with torch.no_grad():
            projected = torch.cat([net(b) for b in images.split(BATCH)])
    finally:
        hook.remove()
    return torch.cat(captured).numpy(), projected.numpy()


def colour_histogram(image: np.ndarray) -> Features:
    """Square roots of the encoder's colour histograms (encoders.colour_histograms) of one crop: which
    colours it shows and in which quadrant, so a probe on it bounds what this resolution keeps of colour."""
    return np.sqrt(colour_histograms(torch.from_numpy(np.ascontiguousarray(image))[None])[0].numpy())


def full_size_histograms(views_dir: Path, ids: list[str]) -> Features:
    """[O * 8, bins] colour histograms of the views as stored (224 px), read one at a time."""
    rows = []
    for path in (views_dir / f"{view_key(o, v)}.png" for o in ids for v in range(NUM_VIEWS)):
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise FileNotFoundError(f"{path}: view image missing or unreadable")
        rows.append(colour_histogram(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)))
    return np.stack(rows)


def runs(on: torch.Tensor, dim: int) -> torch.Tensor:
    """bool [B, H, W] -> [B, W or H]: how many separate stretches of object each row (dim=2) or column
    (dim=1) crosses."""
    on = on.long()
    starts = (on.narrow(dim, 1, on.shape[dim] - 1) > on.narrow(dim, 0, on.shape[dim] - 1)).sum(dim)
    return (starts + on.narrow(dim, 0, 1).squeeze(dim)).float()


def silhouette_profile(images: torch.Tensor) -> torch.Tensor:
    """uint8 [B, H, W, 3] -> [B, 4 * SILHOUETTE_BANDS + 4]: the object's outline measured in bands of the crop: its
    width at each height and height at each width (tapering, flaring, a wide top), how many stretches of
    object each band crosses (legs side by side, a handle's loop, a gap between parts), its extent, aspect
    and fill. The probes found shapes and parts carry poorly to unseen categories in the CNN's features;
    these are measured the same way whatever the category: a floor for what the outline alone says."""
    on = object_pixels(images)
    bands = functools.partial(torch.nn.functional.adaptive_avg_pool1d, output_size=SILHOUETTE_BANDS)
    profiles = torch.stack([on.float().mean(dim=2), on.float().mean(dim=1), runs(on, 2) / 4, runs(on, 1) / 4], 1)
    height, width = on.any(dim=2).float().mean(dim=1), on.any(dim=1).float().mean(dim=1)
    fill = on.float().mean(dim=(1, 2)) / (height * width).clamp_min(1e-6)
    return torch.cat([bands(profiles).flatten(1), torch.stack([height, width, fill, silhouette_log_aspect(on)], 1)],
                     dim=1)


def image_features(encoder: MiniLMCNNEncoder, images: np.ndarray) -> dict[str, Features]:
    """Per encoder, [N, D] features of [N, r, r, 3] uint8 views (the encoder's resolution)."""
    flat = torch.from_numpy(images)
    side = images.shape[1] // PIXEL_SIDE
    pixels = images.reshape(len(images), PIXEL_SIDE, side, PIXEL_SIDE, side, 3).mean((2, 4)) / 255.0
    net = encoder.image_net.eval()
    torch.manual_seed(0)
    _, random_cnn = cnn_features(SmallImageNet(encoder.resolution, pooled=net.pooled, part_roles=net.part_roles).eval(),
                                 flat)
    before, projected = cnn_features(net, flat)
    features = {f"colours {encoder.resolution}px": np.stack([colour_histogram(image) for image in images]),
                f"pixels {PIXEL_SIDE}px": pixels.reshape(len(images), -1).astype(np.float32),
                f"silhouette {encoder.resolution}px": silhouette_profile(flat).numpy(),
                "cnn random": random_cnn, "cnn pre-proj": before, "cnn": projected}
    if net.part_roles:  # each role's highest probability: the read-out's last inputs before the colour histograms
        features["cnn part map"] = before[:, -HISTOGRAM_DIM - len(net.part_roles):-HISTOGRAM_DIM]
    return features


def image_probes(dataset: Path, encoder: MiniLMCNNEncoder, split: str, limit: int | None, minimum: int,
                 rng: np.random.Generator) -> tuple[dict, dict]:
    """({encoder: {task: summary}}, what was probed)."""
    objects = json.loads((dataset / "objects.json").read_text())
    train_ids, test_ids = split_objects(objects, split, limit)
    ids = train_ids + test_ids
    images = load_view_images(dataset / "views", ids, encoder.resolution)
    features = {"colours full size": full_size_histograms(dataset / "views", ids),
                **image_features(encoder, images.reshape(-1, *images.shape[2:]))}
    tasks = view_tasks([objects[o] for o in train_ids], [objects[o] for o in test_ids], minimum)
    side = np.repeat(np.arange(len(ids)) >= len(train_ids), NUM_VIEWS)
    groups = np.repeat(np.arange(len(ids)), NUM_VIEWS)
    body = tasks[0].labels
    results: dict[str, dict] = {name: {} for name in features}
    for task in tasks:
        train_rows, test_rows = (task.labels >= 0) & ~side, (task.labels >= 0) & side
        for name, x in features.items():
            out = probe(x[train_rows], task.labels[train_rows], x[test_rows], task.labels[test_rows],
                        groups[test_rows], rng)
            if out is None:
                continue
            result, keep, predicted = out
            result["family"] = task.family
            if task.family.startswith("part colour"):
                result["says_body_colour"] = round(100 * float(np.mean(predicted == body[test_rows][keep])), 1)
            results[name][task.name] = result
    info = {"split": split, "objects": {"train": len(train_ids), "test": len(test_ids)},
            "views": {"train": int((~side).sum()), "test": int(side.sum())}, "min_objects": minimum}
    return results, info


# ----------------------------------------------------------------------------------------------- text side

@dataclass
class TextTask:
    """Sentences with a label, each in a role: "fit" (the probe's rows), "test" (held-out words, and
    templates where the task has a held-out one) or "pair" (only in triples, not scored).
    Triples (a, b, c): b differs from a in the probed fact only, c in one other word instead. For binding,
    other[i] is the colour the sentence gives the other thing (the probe must rank labels[i] above it)."""

    name: str
    sentences: list[str] = field(default_factory=list)
    labels: list[int] = field(default_factory=list)
    groups: list[str] = field(default_factory=list)
    roles: list[str] = field(default_factory=list)
    triples: list[tuple[int, int, int]] = field(default_factory=list)
    other: list[int] | None = None
    index: dict[str, int] = field(default_factory=dict)

    def add(self, sentence: str, label: int, group: str, role: str, other: int | None = None) -> int:
        """The row of the sentence, added unless it is there already."""
        if sentence in self.index:
            return self.index[sentence]
        self.index[sentence] = len(self.sentences)
        self.sentences.append(sentence)
        self.labels.append(label)
        self.groups.append(group)
        self.roles.append(role)
        if other is not None:
            self.other = self.other if self.other is not None else []
            self.other.append(other)
        return len(self.sentences) - 1


def canonical_nouns() -> dict[str, str]:
    """category -> its first noun word, for categories whose first word names no other category."""
    firsts = [words[0] for words in NOUNS.values()]
    return {c: words[0] for c, words in NOUNS.items() if firsts.count(words[0]) == 1}


def with_article(word: str) -> str:
    return f"{article(word)} {word}"


def combos(rng: np.random.Generator, limit: int, *pools: list) -> list[tuple]:
    """Up to `limit` distinct random combinations, one item from each pool."""
    total = int(np.prod([len(p) for p in pools]))
    picks = rng.choice(total, size=min(limit, total), replace=False)
    out = []
    for k in picks:
        item = []
        for pool in pools:
            k, i = divmod(int(k), len(pool))
            item.append(pool[i])
        out.append(tuple(item))
    return out


def vocabulary() -> tuple[dict[bool, list[str]], dict[bool, list[str]], dict[bool, list[str]]]:
    """Nouns, part roles and countable roles, each split {False: fitted, True: held out}."""
    nouns = list(canonical_nouns().values())
    roles = sorted(PARTS)
    return ({h: [n for n in nouns if held_out(n) == h] for h in (False, True)},
            {h: [r for r in roles if held_out(r) == h] for h in (False, True)},
            {h: [r for r in COUNTABLE if held_out(r) == h] for h in (False, True)})


SIDE = {False: "fit", True: "test"}
NEGATION_TEMPLATES = {False: [("the {noun} with {a_part}", "the {noun} without {a_part}"),
                              ("{a_noun} that has {a_part}", "{a_noun} that has no {part}")],
                      True: [("the {noun} with {a_part}", "the {noun} with no {part}")]}
BINDING_TEMPLATES = {False: ["the {body} {noun} with the {part_color} {part}",
                             "{a_body} {body} {noun} that has {a_part} {part_color} {part}"],
                     True: ["the {part_color} {part} on the {body} {noun}"]}
COUNT_TEMPLATES = {False: ["the {noun} with {n} {parts}", "{a_noun} that has {n} {parts}"],
                   True: ["the {noun} with exactly {n} {parts}"]}
SYNONYM_TEMPLATES = ["the {word} {noun}", "{a_noun} that is {word}", "the {noun} that looks {word}"]
NOUN_TEMPLATES = ["the {color} {noun}", "{a_noun} that is {color}", "the {noun} that looks {color}"]


def negation_task(rng: np.random.Generator, limit: int) -> TextTask:
    nouns, roles, _ = vocabulary()
    task = TextTask("negation (with/without)")
    for held in (False, True):
        for noun, role, other_role in combos(rng, limit, nouns[held], roles[held], roles[held]):
            if role == other_role:
                continue
            for with_form, without_form in NEGATION_TEMPLATES[held]:
                def say(form: str, r: str, n: str = noun) -> str:
                    part = PARTS[r][0][0]
                    return form.format(noun=n, a_noun=with_article(n), part=part, a_part=with_article(part))
                a = task.add(say(with_form, role), 0, noun, SIDE[held])
                b = task.add(say(without_form, role), 1, noun, SIDE[held])
                c = task.add(say(with_form, other_role), 0, noun, SIDE[held])
                task.triples.append((a, b, c))
    return task


def binding_tasks(rng: np.random.Generator, limit: int, new_template: bool) -> list[TextTask]:
    """Body colour and part colour probes on the same sentences, each naming two colours; the control
    changes the probed thing's colour to a third one. Scored on held-out words in the fitted templates
    (same word order: position alone can tell) or in a new template (the order flips: only binding can)."""
    nouns, roles, _ = vocabulary()
    where = "new template" if new_template else "same templates"
    body, part = TextTask(f"binding: body colour, {where}"), TextTask(f"binding: part colour, {where}")
    for held in (False, True):
        templates = BINDING_TEMPLATES[held and new_template]
        for noun, role, c1, c2, c3 in combos(rng, limit, nouns[held], roles[held], COLORS, COLORS, COLORS):
            if len({c1, c2, c3}) < 3:
                continue
            for template in templates:
                def say(b: str, p: str, t: str = template, r: str = role, n: str = noun) -> str:
                    return t.format(body=b, part_color=p, noun=n, part=PARTS[r][0][0], a_body=article(b),
                                    a_part=article(p))
                a, b, c, d = say(c1, c2), say(c2, c1), say(c3, c2), say(c1, c3)
                body.triples.append((body.add(a, COLORS.index(c1), noun, SIDE[held], COLORS.index(c2)),
                                     body.add(b, COLORS.index(c2), noun, SIDE[held], COLORS.index(c1)),
                                     body.add(c, COLORS.index(c3), noun, SIDE[held], COLORS.index(c2))))
                part.triples.append((part.add(a, COLORS.index(c2), noun, SIDE[held], COLORS.index(c1)),
                                     part.add(b, COLORS.index(c1), noun, SIDE[held], COLORS.index(c2)),
                                     part.add(d, COLORS.index(c3), noun, SIDE[held], COLORS.index(c1))))
    return [body, part]


def count_task(rng: np.random.Generator, limit: int) -> TextTask:
    nouns, _, countable = vocabulary()
    task = TextTask("counts (two/three...)")
    for held in (False, True):
        for noun, role, n, other_noun in combos(rng, limit, nouns[held], countable[held], list(COUNTS[:-1]),
                                                nouns[held]):
            if noun == other_noun:
                continue
            for template in COUNT_TEMPLATES[held]:
                def say(k: int, x: str, t: str = template, r: str = role) -> str:
                    return t.format(noun=x, a_noun=with_article(x), n=NUMBER_WORDS[k], parts=PARTS[r][1][0])
                task.triples.append((task.add(say(n, noun), n, noun, SIDE[held]),
                                     task.add(say(n + 1, noun), n + 1, noun, SIDE[held]),
                                     task.add(say(n, other_noun), n, other_noun, SIDE[held])))
    return task


def synonym_task(name: str, meanings: list[tuple[str, ...]], say: Callable[[str, str, str], str],
                 templates: list[str], fillers: dict[bool, list[str]], other: Callable[[int], int],
                 rng: np.random.Generator, limit: int) -> TextTask:
    """Fitted on each meaning's first word with some fillers, scored on its other words with the others.
    Triples: (a synonym, the first word, another meaning's first word), same template and filler."""
    task = TextTask(name)
    for label, words in enumerate(meanings):
        for template, filler in combos(rng, limit, templates, fillers[False]):
            task.add(say(template, words[0], filler), label, filler, "fit")
        for word in words[1:]:
            for template, filler in combos(rng, limit, templates, fillers[True]):
                task.triples.append((task.add(say(template, word, filler), label, filler, "test"),
                                     task.add(say(template, words[0], filler), label, filler, "pair"),
                                     task.add(say(template, meanings[other(label)][0], filler), other(label),
                                              filler, "pair")))
    return task


def fill_noun(template: str, word: str, noun: str) -> str:
    return template.format(word=word, noun=noun, a_noun=with_article(noun))


def unique_nouns() -> list[tuple[str, ...]]:
    """Per category, its noun words that name no other category, first word first."""
    words = [w for ws in NOUNS.values() for w in ws]
    meanings = [tuple(w for w in ws if words.count(w) == 1) for ws in NOUNS.values()]
    return [m for m in meanings if m]


def synonym_tasks(rng: np.random.Generator, limit: int) -> list[TextTask]:
    nouns, _, _ = vocabulary()
    per = max(4, limit // 20)
    colours = [COLOR_SYNONYMS[c] for c in COLORS]
    comparatives = [COMPARATIVES[k] for k in (("height", 1), ("height", -1), ("width", 1), ("width", -1))]
    categories = unique_nouns()
    colour_fillers = {h: [c for c in COLORS if held_out(c) == h] for h in (False, True)}

    def another(n: int) -> Callable[[int], int]:
        return lambda label: (label + 1 + int(rng.integers(n - 1))) % n

    def fill_colour(template: str, word: str, colour: str) -> str:
        return template.format(noun=word, a_noun=with_article(word), color=colour)
    return [synonym_task("synonyms: colour words", colours, fill_noun, SYNONYM_TEMPLATES, nouns,
                         another(len(colours)), rng, per),
            synonym_task("synonyms: comparatives", comparatives, fill_noun, SYNONYM_TEMPLATES, nouns,
                         lambda label: label ^ 1, rng, per),
            synonym_task("synonyms: category nouns", categories, fill_colour, NOUN_TEMPLATES, colour_fillers,
                         another(len(categories)), rng, per)]


def text_tasks(rng: np.random.Generator, limit: int) -> list[TextTask]:
    return [negation_task(rng, limit), *binding_tasks(rng, limit, new_template=False),
            *binding_tasks(rng, limit, new_template=True), count_task(rng, limit), *synonym_tasks(rng, limit)]


def text_features(encoder: MiniLMCNNEncoder, sentences: list[str]) -> dict[str, Features]:
    """Per neural text encoder, [T, D] features (bag of words is fitted per task, on its fit rows)."""
    return {"minilm": minilm_embeddings(sentences).numpy(), "minilm+proj": encoder.encode_text(sentences)}


def bag_of_words(task: TextTask) -> Features:
    fit = [s for s, r in zip(task.sentences, task.roles, strict=True) if r == "fit"]
    words = CountVectorizer(binary=True, token_pattern=r"[a-z]+").fit(fit)
    return words.transform(task.sentences).toarray().astype(np.float32)


def cosines(x: Features, task: TextTask, rng: np.random.Generator) -> dict:
    """Minimal pairs against controls and against unrelated sentences of the task."""
    x = x / np.linalg.norm(x, axis=1, keepdims=True)
    a, b, c = (np.array(column) for column in zip(*task.triples, strict=True))
    minimal, control = np.sum(x[a] * x[b], 1), np.sum(x[a] * x[c], 1)
    i, j = rng.integers(len(x), size=(2, 500))
    unrelated = np.sum(x[i] * x[j], 1)[i != j]
    return {"cos_minimal": round(float(minimal.mean()), 3), "cos_control": round(float(control.mean()), 3),
            "cos_unrelated": round(float(unrelated.mean()), 3), "closer": round(float(np.mean(minimal > control)), 3)}


def binding_probe(x: Features, task: TextTask, rng: np.random.Generator) -> dict:
    """Share of held-out sentences whose probe scores the probed thing's colour above the other one named."""
    roles, labels, other = np.array(task.roles), np.array(task.labels), np.array(task.other)
    fit, test = roles == "fit", roles == "test"
    model = fit_probe(x[fit], labels[fit])
    column = {label: k for k, label in enumerate(model.classes_)}
    scores = model.decision_function(x[test])
    right = np.array([scores[n, column[y]] > scores[n, column[o]] for n, (y, o) in
                      enumerate(zip(labels[test], other[test], strict=True))])
    score = bootstrap_score(np.zeros(len(right)), np.where(right, 0, 1), np.array(task.groups)[test], rng)
    return summary(score, 0.5, int(test.sum()), 2)


def text_probe(x: Features, task: TextTask, rng: np.random.Generator) -> dict | None:
    if task.other is not None:
        return binding_probe(x, task, rng)
    roles, labels, groups = np.array(task.roles), np.array(task.labels), np.array(task.groups)
    fit, test = roles == "fit", roles == "test"
    out = probe(x[fit], labels[fit], x[test], labels[test], groups[test], rng)
    return None if out is None else out[0]


def text_probes(encoder: MiniLMCNNEncoder, limit: int, rng: np.random.Generator) -> tuple[dict, dict]:
    tasks = text_tasks(rng, limit)
    sentences = sorted({s for t in tasks for s in t.sentences})
    row = {s: i for i, s in enumerate(sentences)}
    features = text_features(encoder, sentences)
    results: dict[str, dict] = {"bag of words": {}, **{name: {} for name in features}}
    for task in tasks:
        rows = [row[s] for s in task.sentences]
        for name, x in {"bag of words": bag_of_words(task), **{n: f[rows] for n, f in features.items()}}.items():
            result = text_probe(x, task, rng)
            if result is None:
                continue
            if name != "bag of words":
                result.update(cosines(x, task, rng))
            results[name][task.name] = result
    info = {task.name: {"fit": task.roles.count("fit"), "test": task.roles.count("test"),
                        "triples": len(task.triples), "example": task.sentences[task.triples[0][0]]
                        if task.triples else task.sentences[0]} for task in tasks}
    return results, info


# ----------------------------------------------------------------------------------------------- report

def cell(result: dict | None) -> str:
    return "-" if result is None else f"{result['score']:5.1f} [{result['lo']:3.0f},{result['hi']:3.0f}]"


def image_table(results: dict) -> list[str]:
    encoders = list(results)
    tasks = list(dict.fromkeys(t for r in results.values() for t in r))
    lines = [f"{'image probe (balanced acc. %, 95% CI)':34} {'chance':>6}  " + "  ".join(f"{e:^15}" for e in encoders)]
    families = dict.fromkeys(next(r[t] for r in results.values() if t in r)["family"] for t in tasks)
    for family in families:
        members = [t for t in tasks if next(r[t] for r in results.values() if t in r)["family"] == family]
        for task in members:
            first = next(r[task] for r in results.values() if task in r)
            extra = [f"{r[task]['says_body_colour']:4.0f}" for r in results.values()
                     if task in r and "says_body_colour" in r[task]]
            cells = "  ".join(f"{cell(results[e].get(task)):15}" for e in encoders)
            lines.append(f"{task:34} {first['chance']:6.1f}  {cells}"
                         + (f"  says body colour %: {' '.join(extra)}" if extra else ""))
        if len(members) > 1:
            means = [np.mean([results[e][t]["score"] for t in members if t in results[e]]) for e in encoders]
            chance = np.mean([next(r[t] for r in results.values() if t in r)["chance"] for t in members])
            lines.append(f"{'  mean of ' + str(len(members)) + ' ' + family:34} {chance:6.1f}  "
                         + "  ".join(f"{m:5.1f}{'':10}" for m in means))
    return lines


def text_table(results: dict) -> list[str]:
    encoders = list(results)
    tasks = list(dict.fromkeys(t for r in results.values() for t in r))
    lines = [f"{'text probe (held-out words)':38} {'chance':>6}  " + "  ".join(f"{e:^15}" for e in encoders)
             + "  cosine minimal/control/unrelated, closer (minilm | +proj)"]
    for task in tasks:
        first = next(r[task] for r in results.values() if task in r)
        cos = [f"{r[task]['cos_minimal']:.2f}/{r[task]['cos_control']:.2f}/{r[task]['cos_unrelated']:.2f} "
               f"{r[task]['closer']:.2f}" for r in results.values() if task in r and "cos_minimal" in r[task]]
        cells = "  ".join(f"{cell(results[e].get(task)):15}" for e in encoders)
        lines.append(f"{task:38} {first['chance']:6.1f}  {cells}  " + " | ".join(cos))
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--dataset", type=Path, default=Path("data/simsnare"))
    parser.add_argument("--checkpoint", type=Path, help="a grounding checkpoint (default: the shipped one)")
    parser.add_argument("--split", choices=("fold", "objects"), default="fold")
    parser.add_argument("--objects", type=int, help="at most this many probe-train and probe-test objects each")
    parser.add_argument("--min-objects", type=int, default=5,
                        help="probe a part, part colour, count or shape word shown by this many objects per side")
    parser.add_argument("--text-combos", type=int, default=300, help="word combinations per text template")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    start = time.perf_counter()
    encoder = load_grounding_model(args.checkpoint).encoder
    if not isinstance(encoder, MiniLMCNNEncoder):
        raise SystemExit(f"probes read the offline MiniLM + CNN encoder; {args.checkpoint} holds {encoder.kind!r}")
    with threadpool_limits(1):
        image, image_info = image_probes(args.dataset, encoder, args.split, args.objects, args.min_objects,
                                         np.random.default_rng([args.seed, 0]))
        text, text_info = text_probes(encoder, args.text_combos, np.random.default_rng([args.seed, 1]))
    print("\n".join(image_table(image)))
    print()
    print("\n".join(text_table(text)))
    seconds = round(time.perf_counter() - start, 1)
    counts = image_info["objects"]
    print(f"\n{counts['train']} probe-train / {counts['test']} probe-test objects ({args.split} split), {seconds} s")
    print(json.dumps({"dataset": str(args.dataset), "checkpoint": str(args.checkpoint or "shipped default"),
                      **image_info, "image": image, "text": text, "text_tasks": text_info, "seconds": seconds}))


if __name__ == "__main__":
    main()
