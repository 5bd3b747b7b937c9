"""The CLIP encoder path, on a randomly initialised CLIP folder the test writes (no download)."""

import numpy as np
import pytest
import torch
from fixtures.clip_local import write_random_clip

from snare_ros.crops import square_crop
from snare_ros.models import load_grounding_model
from snare_ros.models.checkpoint import save_checkpoint
from snare_ros.models.encoders import ClipEncoder
from snare_ros.models.heads import LagorHead

torch.set_num_threads(1)  # the machine is shared; one thread is faster than two contended ones


@pytest.fixture(scope="module")
def clip_dir(tmp_path_factory):
    return write_random_clip(tmp_path_factory.mktemp("clip"), size="tiny")


def test_clip_encodes_texts_and_crops_to_512(clip_dir):
    encoder = ClipEncoder(clip_dir)
    texts = encoder.encode_text(["a white file cabinet", "", "émoji 😀 \x07 " + "long " * 2000])
    assert texts.shape == (3, 512) and np.isfinite(texts).all()
    rgb = np.random.default_rng(0).integers(0, 255, (100, 150, 3), dtype=np.uint8)
    mask = np.zeros((100, 150), bool)
    mask[20:80, 40:110] = True
    images = encoder.encode_images([square_crop(rgb, mask), square_crop(rgb, ~mask)])
    assert images.shape == (2, 512) and not np.allclose(images[0], images[1])


def test_a_clip_checkpoint_loads_and_decides(clip_dir, tmp_path):
    path = tmp_path / "clip-lagor.pt"
    save_checkpoint(path, {"encoder": {"kind": "clip", "path": str(clip_dir)},
                           "heads": {"lagor": {"kind": "lagor", "pool": "max", "views": "two", "dim": 512}}},
                    {"heads.lagor": LagorHead()})
    model = load_grounding_model(path)
    text = model.encode_text(["the round one"])[0]
    views = model.encode_images([np.full((224, 224, 3), v * 30, np.uint8) for v in range(6)]).reshape(3, 2, 512)
    decision = model.decide(text, views)
    assert decision.probabilities.shape == (3,) and decision.estimated_views.shape == (3, 2)
    assert model.tokenizer is model.encoder.tokenizer and "".join(model.tokenizer.tokenize("mug")) == "mug</w>"
