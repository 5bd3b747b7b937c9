"""Caption pre-training of the offline encoder: which pairs are true, what a batch holds, the loss."""

import json

import cv2
import numpy as np
import pytest
import torch
from fixtures.synthetic import object_entry

from snare_ros.constants import NUM_VIEWS
from snare_ros.crops import BACKGROUND_RGB
from snare_ros.dataset.simsnare.captions import counterfactual, view_facts
from snare_ros.dataset.snare_format import view_key
from snare_ros.models.encoders import object_pixels, silhouette_log_aspect
from snare_ros.models.training.contrastive import (
    CaptionSet,
    ContrastiveConfig,
    batch_images,
    contrastive_loss,
    part_classes,
    part_map_loss,
    train_encoder,
    true_of,
)
from snare_ros.models.training.train import pretraining_views


def mug(color: str, handle_views: list[int]) -> dict:
    entry = object_entry(color, "mug")
    entry["attributes"]["parts"]["handle"] = 1
    entry["attributes"]["part_colors"]["handle"] = color
    entry["visible"]["handle"] = entry["countable"]["handle"] = handle_views
    return entry


def test_a_caption_is_true_of_every_image_with_its_facts():
    objects = [mug("red", [0, 1, 2]), mug("blue", list(range(NUM_VIEWS)))]
    captions = CaptionSet.build(objects, per_view=3, rng=np.random.default_rng(0))
    truth = true_of(captions.caption_facts, captions.image_facts)
    assert truth[torch.arange(len(captions.texts)), captions.image_of_caption].all()
    for row, text in enumerate(captions.texts):
        if "handle" in text:
            assert not truth[row, 5], "view 5 of the red mug hides its handle"
        if "red" in text:
            assert not truth[row, NUM_VIEWS:].any(), "nothing red is true of the blue mug"
    assert [len(c) for c in captions.captions_of_image] == [
        int((captions.image_of_caption == i).sum()) for i in range(2 * NUM_VIEWS)]


def test_a_batch_holds_anchors_another_view_and_a_look_alike():
    category_of = torch.tensor([0, 0, 1, 1, 1])
    anchors = torch.tensor([0, 9, 20, 33])
    members = batch_images(anchors, category_of, torch.Generator().manual_seed(0))
    objects, views = members // NUM_VIEWS, members % NUM_VIEWS
    assert torch.equal(members[:4], anchors)
    assert torch.equal(objects[4:8], anchors // NUM_VIEWS) and (views[4:8] != anchors % NUM_VIEWS).all()
    assert (objects[8:] != anchors // NUM_VIEWS).all()
    assert torch.equal(category_of[objects[8:]], category_of[anchors // NUM_VIEWS])


def test_the_loss_rewards_aligned_pairs_and_counts_every_true_pair():
    torch.manual_seed(0)
    features = torch.nn.functional.normalize(torch.randn(4, 16), dim=-1)
    scale = torch.tensor(np.log(10.0))
    only_own = torch.eye(4, dtype=torch.bool)
    aligned = contrastive_loss(features, features, scale, only_own)
    shuffled = contrastive_loss(features, features.roll(1, 0), scale, only_own)
    assert aligned < shuffled
    text, image = features[:2], features[2:]
    both = torch.ones(2, 2, dtype=torch.bool)
    logits = 10.0 * text @ image.T
    expected = -(logits.log_softmax(1).mean() + logits.T.log_softmax(1).mean()) / 2
    assert torch.isclose(contrastive_loss(text, image, scale, both), expected.float())


def write_source(root, entries: dict[str, dict]) -> dict:
    """objects.json and a flat-coloured views/ folder: a pre-training source."""
    (root / "views").mkdir(parents=True)
    for object_id in entries:
        for v in range(NUM_VIEWS):
            cv2.imwrite(str(root / "views" / f"{view_key(object_id, v)}.png"), np.full((16, 16, 3), 30 * v, np.uint8))
    (root / "objects.json").write_text(json.dumps(entries))
    return {"objects": str(root / "objects.json"), "views": str(root / "views")}


def test_pre_training_sees_the_train_fold_and_every_object_of_a_caption_pool(tmp_path):
    folds = {"train_mug": "train", "val_cup": "val", "test_box": "test"}
    dataset = write_source(tmp_path / "dataset", {o: {**mug("red", [0]), "fold": f} for o, f in folds.items()})
    pool = write_source(tmp_path / "pool", {f"pool_{f}": {**mug("blue", [1]), "fold": f} for f in folds.values()})
    config = {**dataset, "caption_pools": [pool]}
    objects, images, _ = pretraining_views(config, 8, None)
    assert [o["attributes"]["color"] for o in objects] == ["red", "blue", "blue", "blue"]
    assert images.shape == (4, NUM_VIEWS, 8, 8, 3) and images[1, 3].mean() == 90
    assert len(pretraining_views(dataset, 8, None)[0]) == 1, "never a val or test object of the dataset"
    with pytest.raises(ValueError, match="another seed"):
        pretraining_views({**dataset, "caption_pools": [dataset]}, 8, None)


def test_the_part_read_out_sees_part_facts_only_and_reaches_the_image_net():
    objects = [mug("red", [0, 1, 2]), mug("blue", list(range(NUM_VIEWS)))]
    objects[1]["attributes"]["parts"].pop("handle")
    captions = CaptionSet.build(objects, per_view=2, rng=np.random.default_rng(0))
    facts = {i: fact for fact, i in captions.vocabulary.items()}
    read = [facts[int(i)] for i in captions.part_columns()]
    assert "part:handle" in read and "lacks:handle" in read
    assert all(f.split(":")[0] in ("part", "lacks") for f in read)
    assert not any(f.startswith(("color:", "noun:", "view:")) for f in read)
    images = np.random.default_rng(1).integers(0, 255, (2, NUM_VIEWS, 16, 16, 3), dtype=np.uint8)
    weights = [train_encoder(objects, images, ContrastiveConfig(epochs=1, batch_size=4, resolution=16,
                                                                part_loss_weight=w), progress=False)
               .image_net.readout.weight for w in (0.0, 5.0)]
    assert not torch.equal(*weights), "the part loss changes what the image net learns"


def test_part_crops_become_one_class_per_role_across_categories():
    mug_entry, jug_entry = mug("red", [0]), mug("blue", [0])
    mug_entry["part_roles"] = ["body", "handle"]
    jug_entry["category"], jug_entry["part_roles"] = "jug", ["handle", "body", "spout_rim"]
    maps = np.zeros((2, NUM_VIEWS, 4, 4), np.uint8)
    maps[0, 0, 0] = [0, 1, 2, 2]
    maps[1, 0, 0] = [0, 1, 2, 3]
    classes, roles = part_classes([mug_entry, jug_entry], maps)
    assert roles == sorted(mug_entry["attributes"]["parts"]) and roles.index("handle") == 0
    assert classes[0, 0, 0].tolist() == [0, 1, 2, 2] and classes[1, 0, 0].tolist() == [0, 2, 1, 1]
    with pytest.raises(ValueError, match="run the dataset command again"):
        part_classes([mug("red", [0])], maps[:1])


def test_the_part_map_loss_is_least_for_the_cells_each_role_shows_and_weighs_rare_parts_up():
    classes = torch.zeros((1, 8, 8), dtype=torch.long)
    classes[0, :4, :4] = 1  # an unnamed part (a body)
    classes[0, 0, 0] = 2  # one pixel of the first role, in the top-left cell
    shown = torch.zeros((1, 2, 2, 2))
    shown[0, 0, 0, 0] = 1.0
    exact = part_map_loss(10 * (2 * shown - 1), classes)
    assert exact < 1e-3
    assert exact < part_map_loss(torch.zeros((1, 2, 2, 2)), classes)
    never = part_map_loss(torch.full((1, 2, 2, 2), -10.0), classes)
    assert never > 4, "a detector that never fires is as wrong as the cells it misses, however few"


def test_pre_training_reads_the_part_crops_beside_the_views_and_learns_from_them(tmp_path):
    entry = {**mug("red", [0, 1, 2]), "fold": "train", "part_roles": ["body", "handle"]}
    dataset = write_source(tmp_path / "dataset", {"mug_a": entry, "mug_b": {**entry, "part_roles": ["body"]}})
    (tmp_path / "dataset" / "parts").mkdir()
    for object_id in ("mug_a", "mug_b"):
        for v in range(NUM_VIEWS):
            parts = np.zeros((16, 16), np.uint8)
            parts[4:12, 4:12], parts[4:8, 12:] = 1, 2 if object_id == "mug_a" else 1
            cv2.imwrite(str(tmp_path / "dataset" / "parts" / f"{view_key(object_id, v)}.png"), parts)
    objects, images, part_maps = pretraining_views(dataset, 16, None, with_parts=True)
    assert part_maps.shape == (2, NUM_VIEWS, 16, 16) and part_maps[0, 0, 5, 13] == 2 and part_maps[1, 0, 5, 13] == 1
    config = ContrastiveConfig(epochs=1, batch_size=4, resolution=16, part_map_weight=1.0)
    with pytest.raises(ValueError, match="part crops"):
        train_encoder(objects, images, config, progress=False)
    plain, with_map = (train_encoder(objects, images, ContrastiveConfig(epochs=1, batch_size=4, resolution=16,
                                                                       part_map_weight=w), progress=False,
                                     part_maps=part_maps) for w in (0.0, 1.0))
    assert with_map.spec()["part_roles"] == sorted(entry["attributes"]["parts"]) and "part_roles" not in plain.spec()
    assert not torch.equal(plain.image_net.conv[0].weight, with_map.image_net.conv[0].weight), \
        "the part map's loss changes what the image net learns"


def test_a_counterfactual_caption_is_false_of_its_view_by_one_fact():
    objects = [mug("red", [0, 1, 2]), mug("blue", list(range(NUM_VIEWS)))]
    objects[1]["attributes"]["parts"].pop("handle")
    rng = np.random.default_rng(0)
    changed = set()
    for o, obj in enumerate(objects):
        for view in range(NUM_VIEWS):
            for _ in range(20):
                text, facts = counterfactual(obj, view, rng, absent=("handle",) if o else ())
                false = facts - view_facts(obj, view)
                assert len(false) == 1, (text, false)
                changed.add(next(iter(false)).split(":")[0])
                if o == 1 and "handle" in text:
                    assert false == {"part:handle"}, "the mug without a handle said to have one"
    assert changed == {"color", "lacks", "part", "part_color", "count"}


def test_counterfactuals_are_hard_negatives_of_their_own_image_only_in_the_images_softmax():
    objects = [mug("red", [0, 1, 2]), mug("blue", list(range(NUM_VIEWS)))]
    captions = CaptionSet.build(objects, per_view=2, rng=np.random.default_rng(0), counterfactuals_per_view=2)
    truth = true_of(captions.caption_facts, captions.image_facts)
    for image, rows in enumerate(captions.counterfactuals_of_image):
        assert len(rows) == 2 and not truth[rows, image].any()
        assert truth[captions.captions_of_image[image], image].all()
    plain = CaptionSet.build(objects, per_view=2, rng=np.random.default_rng(0))
    assert plain.texts == captions.texts[:len(plain.texts)] and not any(map(len, plain.counterfactuals_of_image))
    torch.manual_seed(0)
    text, image = torch.randn(3, 16), torch.randn(2, 16)
    scale = torch.tensor(np.log(10.0))
    own = torch.tensor([[True, False], [False, True], [False, False]])  # row 2 is true of neither image
    logits = 10.0 * torch.nn.functional.normalize(text, dim=-1) @ torch.nn.functional.normalize(image, dim=-1).T
    expected = -(logits[:2].log_softmax(1).diagonal().mean() + logits.T.log_softmax(1)[[0, 1], [0, 1]].mean()) / 2
    assert torch.isclose(contrastive_loss(text, image, scale, own), expected)
    assert contrastive_loss(text, image, scale, own) > contrastive_loss(text[:2], image, scale, own[:2])


def test_pre_training_with_counterfactuals_learns_otherwise_and_as_before_without_them():
    objects = [mug("red", [0, 1, 2]), mug("blue", list(range(NUM_VIEWS)))]
    images = np.random.default_rng(1).integers(0, 255, (2, NUM_VIEWS, 16, 16, 3), dtype=np.uint8)
    weights = [train_encoder(objects, images, ContrastiveConfig(epochs=1, batch_size=4, resolution=16,
                                                                counterfactuals_per_view=n), progress=False)
               .image_net.readout.weight for n in (0, 1, 0)]
    assert not torch.equal(weights[0], weights[1]) and torch.equal(weights[0], weights[2])


def test_pre_training_a_pooled_image_net_gives_an_encoder_that_says_so():
    objects = [mug("red", [0, 1, 2]), mug("blue", list(range(NUM_VIEWS)))]
    images = np.random.default_rng(1).integers(0, 255, (2, NUM_VIEWS, 16, 16, 3), dtype=np.uint8)
    plain, pooled = (train_encoder(objects, images, ContrastiveConfig(epochs=1, batch_size=4, resolution=16,
                                                                      pooled=p), progress=False) for p in (False, True))
    assert pooled.spec() == {**plain.spec(), "pooled": True}
    assert pooled.image_net.readout.in_features == plain.image_net.readout.in_features + 64 + 128
    assert np.isfinite(pooled.encode_images(list(images[0]))).all()


def test_silhouette_proportion_is_the_object_pixels_box_whatever_the_colour():
    crops = np.tile(np.array(BACKGROUND_RGB, np.uint8), (3, 16, 16, 1))
    crops[0, 2:14, 6:9] = (200, 30, 30)  # 12 rows by 3 columns
    crops[1, 7:9, 1:15] = (0, 0, 0)  # 2 by 14, black
    aspects = silhouette_log_aspect(object_pixels(torch.from_numpy(crops)))
    assert aspects.tolist() == pytest.approx([np.log(12 / 3), np.log(2 / 14), 0.0])


def test_the_proportion_read_out_changes_what_the_image_net_learns_and_nothing_without_it():
    objects = [mug("red", [0, 1, 2]), mug("blue", list(range(NUM_VIEWS)))]
    images = np.random.default_rng(1).integers(0, 255, (2, NUM_VIEWS, 16, 16, 3), dtype=np.uint8)
    images[..., :4, :, :] = BACKGROUND_RGB
    weights = [train_encoder(objects, images, ContrastiveConfig(epochs=1, batch_size=4, resolution=16,
                                                                proportion_loss_weight=w), progress=False)
               .image_net.readout.weight for w in (0.0, 5.0, 0.0)]
    assert not torch.equal(weights[0], weights[1]) and torch.equal(weights[0], weights[2])
