"""Caption pre-training of the offline encoder: which pairs are true, what a batch holds, the loss."""

import numpy as np
import torch
from fixtures.synthetic import object_entry

from snare_ros.constants import NUM_VIEWS
from snare_ros.models.training.contrastive import CaptionSet, batch_images, contrastive_loss, true_of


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
