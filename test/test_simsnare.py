"""SimSNARE on the tiny preset: files in SNARE's format, folds, discriminative expressions, resuming."""

import json
from collections import Counter

import cv2
import numpy as np
import pybullet as p
import pytest
import torch

from snare_ros.constants import NUM_VIEWS
from snare_ros.dataset.simsnare.captions import object_captions, view_facts
from snare_ros.dataset.simsnare.expressions import Claim, candidate_claims, describe, discriminative
from snare_ros.dataset.simsnare.generate import (
    DATASET_VERSION,
    FOLDS,
    PRESETS,
    Preset,
    dataset_version,
    generate,
    object_facts,
    plan_objects,
    write_expressions,
)
from snare_ros.dataset.simsnare.language import COLOR_WORDS
from snare_ros.dataset.simsnare.render import ViewCamera, ViewRenderer
from snare_ros.dataset.simsnare.visibility import (
    Look,
    color_distance,
    contrasting,
    measure_view,
    parts_made_out,
    run_together,
)
from snare_ros.dataset.snare_format import load_records, view_key
from snare_ros.models.encoders import MiniLMCNNEncoder
from snare_ros.models.training.extract import extract_features
from snare_ros.models.training.features import read_feature_file
from snare_ros.sim.objects import PALETTE, build_object, spawn_object
from snare_ros.sim.objects.catalogue import load_object

TINY = PRESETS["tiny"]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("simsnare")
    summary = generate(out, TINY, seed=3, image_size=96)
    return out, summary


def objects_index(out):
    return json.loads((out / "objects.json").read_text())


def facts_of(out):
    return {i: object_facts(load_object(out, i), Look.from_json(e)) for i, e in objects_index(out).items()}


def test_records_and_views_round_trip_through_the_snare_reader(dataset):
    out, summary = dataset
    index = objects_index(out)
    for fold in FOLDS:
        records = load_records(out / f"{fold}.json")
        assert len(records) == summary["folds"][fold]["expressions"] > 0
        assert {r.visual for r in records} == {True, False}
        for record in records:
            assert len(record.objects) == 2 and record.ans in (0, 1)
            assert all(index[o]["fold"] == fold for o in record.objects)
    some_id = next(iter(index))
    for view in range(NUM_VIEWS):
        image = cv2.imread(str(out / "views" / f"{view_key(some_id, view)}.png"))
        assert image.shape == (96, 96, 3)
    assert (out / "gallery.png").stat().st_size > 0


def test_every_object_gets_its_own_camera(dataset):
    out, _ = dataset
    cameras = [json.dumps(e["camera"]) for e in objects_index(out).values()]
    assert len(set(cameras)) == len(cameras)


def test_folds_have_disjoint_categories(dataset):
    out, _ = dataset
    index = objects_index(out)
    categories = {f: {e["category"] for e in index.values() if e["fold"] == f} for f in FOLDS}
    assert all(categories[f] for f in FOLDS)
    assert not (categories["train"] & categories["val"] or categories["train"] & categories["test"]
                or categories["val"] & categories["test"])


def test_every_written_expression_is_discriminative_and_blind_ones_have_no_colour(dataset):
    out, _ = dataset
    facts = facts_of(out)
    written = write_expressions(plan_objects(TINY, 3), facts, seed=3)
    for fold in FOLDS:
        on_disk = load_records(out / f"{fold}.json")
        assert [r for r, _ in written[fold]] == on_disk
        for record, expression in written[fold]:
            referent, distractor = record.objects[record.ans], record.objects[1 - record.ans]
            assert discriminative(expression.claims, facts[referent], facts[distractor])
            if not record.visual:
                assert not any(w.strip(".,").lower() in COLOR_WORDS for w in record.annotation.split())


def unseen(model) -> Look:
    """A look at model in which no part can be made out."""
    roles = model.attributes["parts"]
    return Look({r: [] for r in roles}, {r: [] for r in roles}, {r: 0 for r in roles}, {r: 0.0 for r in roles},
                {model.attributes["color"]: 1.0}, 1.0)


def test_claims_about_parts_need_a_view_that_shows_them():
    mug = build_object("mug", 0)
    facts = object_facts(mug, unseen(mug))
    hidden = [c for c in candidate_claims(facts, dict(facts), visual=False) if c.role]
    assert hidden == []


def test_a_part_the_colour_of_what_it_sits_on_cannot_be_made_out():
    model = build_object("mug", 0)
    labels = np.full((40, 60), -1)
    labels[5:35, 5:35] = 0
    labels[12:20, 12:20] = 1
    measures = [measure_view(labels, 2)] * NUM_VIEWS
    for color, made_out in ((model.parts[0].color, False), (next(c for c in PALETTE if c != model.parts[0].color
                                                                   and color_distance(c, model.parts[0].color) > 40),
                                                              True)):
        model.parts[1].color = color
        assert parts_made_out(model, measures, contrasting(model))[:, 1].all() == made_out
    labels[12:20, 12:20] = 0
    labels[12:20, 33:50] = 1  # a handle sticking out of the body: its outline is mostly against the background
    model.parts[1].color = model.parts[0].color
    assert parts_made_out(model, [measure_view(labels, 2)] * NUM_VIEWS, contrasting(model))[:, 1].all()
    model.parts[1].role = "lid"  # a lid the body's colour looks like the body's top, however it stands out
    assert not parts_made_out(model, [measure_view(labels, 2)] * NUM_VIEWS, contrasting(model))[:, 1].any()


def test_parts_of_one_role_that_run_together_cannot_be_counted():
    model = build_object("chair", 0)
    legs = [k for k, part in enumerate(model.parts) if part.role == "leg"][:2]
    labels = np.full((30, 60), -1)
    labels[5:25, 10:20], labels[5:25, 20:30] = legs
    measures = [measure_view(labels, len(model.parts))] * NUM_VIEWS
    assert run_together(measures, legs, contrasting(model)).all()
    labels[5:25, 20] = -1
    assert not run_together([measure_view(labels, len(model.parts))] * NUM_VIEWS, legs, contrasting(model)).any()


def test_proportions_are_the_objects_own_and_shown_by_their_views():
    mug = object_facts(build_object("mug", 0), unseen(build_object("mug", 0)))

    def reshaped(real: float, shown: float) -> dict:
        """The mug made `real` times taller for its width, its silhouettes `shown` times taller."""
        return {**mug, "height": mug["height"] * real, "proportion": mug["proportion"] * shown}

    taller = Claim("bigger", "height", direction=1)
    assert taller.verdict(reshaped(1.5, 1.2), mug) is True and taller.verdict(mug, reshaped(1.5, 1.2)) is False
    assert taller.verdict(reshaped(1.1, 1.5), mug) is None  # under the margin, however tall it looks
    assert taller.verdict(reshaped(1.0, 1.5), mug) is None  # looks taller (a lower camera) but is not
    assert taller.verdict(reshaped(1.5, 1.0), mug) is None  # is taller but its views do not show it
    assert taller.verdict(mug, reshaped(1.5, 1.0)) is None


def test_claims_need_a_visible_margin_over_the_other_object():
    mug = object_facts(build_object("mug", 0), unseen(build_object("mug", 0)))
    mixed = {**mug, "color_share": {"red": 0.45, "blue": 0.4, "white": 0.15}, "color": "red"}
    assert Claim("color", "red").verdict(mixed, mug) is None
    assert Claim("color", "blue").verdict(mixed, mug) is None and Claim("color", "white").verdict(mixed, mug) is False
    four_legs = {**mug, "parts": {"leg": 4}, "countable": {"leg": []}, "seen_count": {"leg": 3}}
    assert Claim("count", role="leg", number=2).verdict(four_legs, mug) is False
    assert Claim("count", role="leg", number=4).verdict(four_legs, mug) is None


def test_some_parts_are_seen_only_from_some_views(dataset):
    out, _ = dataset
    partial = [views for e in objects_index(out).values() for views in e["visible"].values()
               if 0 < len(views) < NUM_VIEWS]
    assert partial


def test_rendering_and_expressions_are_deterministic(dataset):
    out, _ = dataset
    model = build_object("drawer_unit", 7)
    camera = ViewCamera.draw(np.random.default_rng(1))
    with ViewRenderer(64) as renderer:
        first, second = renderer.render(model, camera), renderer.render(model, camera)
    assert all(np.array_equal(a, b) for a, b in zip(first.crops, second.crops, strict=True))
    assert np.array_equal(first.part_pixels, second.part_pixels)
    facts = facts_of(out)
    ids = sorted(facts)
    texts = [[e.text for e in describe(facts[ids[0]], facts[ids[1]], True, np.random.default_rng(5))]
             for _ in range(2)]
    assert texts[0] == texts[1] and texts[0]


def test_rerun_resumes_and_reproduces_the_records(dataset):
    out, _ = dataset
    before = {f: (out / f"{f}.json").read_text() for f in FOLDS}
    rendered_lines = (out / "rendered.jsonl").read_text()
    summary = generate(out, TINY, seed=3, image_size=96, gallery=False)
    assert (out / "rendered.jsonl").read_text() == rendered_lines
    assert {f: (out / f"{f}.json").read_text() for f in FOLDS} == before
    assert summary["folds"]["train"]["objects"] == len([o for o in plan_objects(TINY, 3) if o.fold == "train"])
    with pytest.raises(ValueError):
        generate(out, TINY, seed=4, image_size=96)


def test_every_view_has_its_part_crop_and_a_dataset_without_them_gets_them_on_the_next_run(dataset):
    out, _ = dataset
    objects = objects_index(out)
    for object_id, entry in objects.items():
        assert entry["part_roles"] == [part.role for part in load_object(out, object_id).parts]
        for v in range(NUM_VIEWS):
            parts = cv2.imread(str(out / "parts" / f"{view_key(object_id, v)}.png"), cv2.IMREAD_UNCHANGED)
            assert parts.shape == (96, 96) and 0 < parts.max() <= len(entry["part_roles"])
    object_id = sorted(objects)[0]
    kept = {v: (out / "parts" / f"{view_key(object_id, v)}.png").read_bytes() for v in range(NUM_VIEWS)}
    view = (out / "views" / f"{view_key(object_id, 0)}.png").read_bytes()
    (out / "parts" / f"{view_key(object_id, 3)}.png").unlink()
    generate(out, TINY, seed=3, image_size=96, gallery=False)
    assert {v: (out / "parts" / f"{view_key(object_id, v)}.png").read_bytes() for v in range(NUM_VIEWS)} == kept
    assert (out / "views" / f"{view_key(object_id, 0)}.png").read_bytes() == view


def test_more_train_expressions_leave_val_and_test_as_they_were(dataset):
    out, _ = dataset
    planned, facts = plan_objects(TINY, 3), facts_of(out)
    usual, more = write_expressions(planned, facts, 3), write_expressions(planned, facts, 3, train_per_type=6)
    for fold in ("val", "test"):
        assert [r for r, _ in more[fold]] == [r for r, _ in usual[fold]]
    per_object = Counter((record.objects[record.ans], record.visual) for record, _ in more["train"])
    assert max(per_object.values()) == 6 and np.mean(list(per_object.values())) > 4
    assert len(more["train"]) > 1.5 * len(usual["train"])
    for record, expression in more["train"]:
        referent, distractor = record.objects[record.ans], record.objects[1 - record.ans]
        assert discriminative(expression.claims, facts[referent], facts[distractor])


def test_load_object_spawns_the_dataset_object(dataset):
    out, _ = dataset
    object_id, entry = next(iter(objects_index(out).items()))
    model = load_object(out, object_id)
    shown_colors = {"color": entry["attributes"]["color"], "colors": entry["attributes"]["colors"]}
    assert model.object_id == object_id and {**model.attributes, **shown_colors} == entry["attributes"]
    client = p.connect(p.DIRECT)
    try:
        body = spawn_object(client, model, (0.5, 0.0), 0.0)
        assert p.getNumJoints(body, physicsClientId=client) == len(model.parts) - 1
    finally:
        p.disconnect(client)


def test_a_larger_preset_grows_from_a_smaller_ones_renders(dataset, tmp_path):
    out, _ = dataset
    larger = Preset(TINY.objects + 6, TINY.categories_per_family)
    summary = generate(tmp_path, larger, seed=3, image_size=96, gallery=False, grow_from=out)
    small_ids, large_ids = set(objects_index(out)), set(objects_index(tmp_path))
    assert small_ids < large_ids
    some_id = sorted(small_ids)[0]
    for folder in ("views", "parts"):
        name = f"{folder}/{view_key(some_id, 0)}.png"
        assert (tmp_path / name).samefile(out / name)
    assert sum(f["objects"] for f in summary["folds"].values()) == len(large_ids)


def test_view_captions_state_only_what_their_view_shows(dataset):
    out, _ = dataset
    rng = np.random.default_rng(0)
    hidden_somewhere, lacking = 0, Counter()
    for entry in objects_index(out).values():
        absent = tuple(r for r in ("lid", "handle", "leg", "drawer") if r not in entry["attributes"]["parts"])
        for view, captions in enumerate(object_captions(entry, rng, per_view=3, absent=absent)):
            assert captions
            for text, facts in captions:
                assert facts <= view_facts(entry, view) and f"noun:{entry['category']}" in facts
                said = {f.split(":")[1] for f in facts if f.startswith("lacks:")}
                assert said <= set(absent) and (" without " in text or " no " in text) == bool(said)
                lacking.update(said)
            for role, views in entry["visible"].items():
                if view not in views:
                    hidden_somewhere += 1
                    assert all(f"part:{role}" not in facts for _, facts in captions)
    assert hidden_somewhere and lacking


def test_data_of_another_dataset_version_is_refused(dataset, tmp_path):
    out, _ = dataset
    assert dataset_version([out / "train.json", out / "objects.json"]) == DATASET_VERSION
    (tmp_path / "manifest.json").write_text(json.dumps({"preset": {}, "seed": 3, "image_size": 96}))
    with pytest.raises(ValueError, match="version"):
        dataset_version([out / "train.json", tmp_path / "train.json"])
    with pytest.raises(ValueError, match="version"):
        generate(tmp_path, TINY, seed=3, image_size=96)
    assert dataset_version([tmp_path / "elsewhere" / "train.json"]) is None


def test_features_are_extracted_again_when_a_view_is_rendered_again(dataset, tmp_path):
    out, _ = dataset
    torch.manual_seed(0)
    encoder = MiniLMCNNEncoder()
    folds = {"test": out / "test.json"}
    first = read_feature_file(extract_features(encoder, folds, out / "views", tmp_path, progress=False).image_features)
    object_id = load_records(out / "test.json")[0].objects[0]
    view = out / "views" / f"{view_key(object_id, 0)}.png"
    original = view.read_bytes()
    try:
        cv2.imwrite(str(view), cv2.flip(cv2.imread(str(view)), 0))
        again = read_feature_file(extract_features(encoder, folds, out / "views", tmp_path,
                                                   progress=False).image_features)
    finally:
        view.write_bytes(original)
    key = view_key(object_id, 0)
    assert not np.allclose(first[key], again[key])
    assert np.allclose(first[view_key(object_id, 1)], again[view_key(object_id, 1)])
