"""The image net's pooled and part_roles options: channel maxima and part detectors that say a part is there
wherever the crop puts it."""

import numpy as np
import pytest
import torch

from snare_ros.crops import BACKGROUND_RGB
from snare_ros.models import CheckpointError, load_grounding_model
from snare_ros.models.checkpoint import save_checkpoint
from snare_ros.models.encoders import MiniLMCNNEncoder, SmallImageNet

torch.set_num_threads(1)


def crop_with_handle(row: int, col: int, size: int = 128) -> torch.Tensor:
    """A background crop with a small dark loop (a handle) whose top-left corner is at row, col."""
    image = np.full((size, size, 3), BACKGROUND_RGB, np.uint8)
    image[row:row + 12, col:col + 10] = (40, 40, 40)
    image[row + 3:row + 9, col + 3:col + 7] = BACKGROUND_RGB
    return torch.from_numpy(image)[None]


def test_channel_maxima_do_not_move_with_the_part_while_the_spatial_read_out_does():
    torch.manual_seed(0)
    net = SmallImageNet(128, pooled=True).eval()
    with torch.no_grad():
        # 32 px apart (two strides of the fourth block), both far enough from the borders that the padding is
        # outside every receptive field that reaches the loop
        here = net.conv_features(crop_with_handle(40, 40))[0]
        there = net.conv_features(crop_with_handle(72, 72))[0]
    assert not torch.allclose(here[0], there[0], atol=1e-3)
    for moved, still in zip(here[1:], there[1:], strict=True):
        assert torch.allclose(moved, still, atol=1e-5)


def test_pooled_adds_only_the_read_out_inputs_and_keeps_the_unpooled_weights_names():
    plain, pooled = SmallImageNet(64).state_dict(), SmallImageNet(64, pooled=True).state_dict()
    assert plain.keys() == pooled.keys()
    different = [k for k in plain if plain[k].shape != pooled[k].shape]
    assert different == ["readout.weight"] and pooled["readout.weight"].shape[1] - plain["readout.weight"].shape[1] \
        == 64 + 128
    assert SmallImageNet(64, pooled=True)(crop_with_handle(10, 10, size=64)).shape == (1, 512)


def test_a_pooled_encoder_round_trips_through_a_checkpoint_and_a_bad_flag_is_refused(tmp_path):
    torch.manual_seed(0)
    encoder = MiniLMCNNEncoder(32, pooled=True).eval()
    assert encoder.spec() == {"kind": "minilm-cnn", "resolution": 32, "pooled": True}
    assert MiniLMCNNEncoder(32).spec() == {"kind": "minilm-cnn", "resolution": 32}  # older checkpoints' spec
    path = tmp_path / "pooled.pt"
    heads = {"zero-shot": {"kind": "zero-shot", "pool": "mean", "views": "two", "dim": 512}}
    save_checkpoint(path, {"encoder": encoder.spec(), "heads": heads}, {"encoder": encoder})
    crops = [crop_with_handle(5, 5, size=32)[0].numpy()]
    loaded = load_grounding_model(path, head="zero-shot")
    assert np.allclose(loaded.encoder.encode_images(crops), encoder.encode_images(crops), atol=1e-2)  # float16
    bad = tmp_path / "bad.pt"
    save_checkpoint(bad, {"encoder": {**encoder.spec(), "pooled": "yes"}, "heads": heads}, {"encoder": encoder})
    with pytest.raises(CheckpointError, match="pooled must be true or false"):
        load_grounding_model(bad, head="zero-shot")


def test_a_part_map_adds_each_roles_highest_probability_to_the_read_out_and_round_trips(tmp_path):
    torch.manual_seed(0)
    roles = ("handle", "lid")
    net = SmallImageNet(64, part_roles=roles).eval()
    assert net.readout.weight.shape[1] - SmallImageNet(64).readout.weight.shape[1] == len(roles)
    with torch.no_grad():
        inputs, logits = net.conv_features(crop_with_handle(10, 10, size=64))
    assert logits.shape == (1, len(roles), 8, 8)
    assert torch.allclose(inputs[-1], logits.sigmoid().amax(dim=(2, 3)))
    assert SmallImageNet(64).conv_features(crop_with_handle(10, 10, size=64))[1] is None
    encoder = MiniLMCNNEncoder(32, part_roles=roles).eval()
    assert encoder.spec() == {"kind": "minilm-cnn", "resolution": 32, "part_roles": ["handle", "lid"]}
    path = tmp_path / "parts.pt"
    heads = {"zero-shot": {"kind": "zero-shot", "pool": "mean", "views": "two", "dim": 512}}
    save_checkpoint(path, {"encoder": encoder.spec(), "heads": heads}, {"encoder": encoder})
    crops = [crop_with_handle(5, 5, size=32)[0].numpy()]
    assert np.allclose(load_grounding_model(path, head="zero-shot").encoder.encode_images(crops),
                       encoder.encode_images(crops), atol=1e-2)
    bad = tmp_path / "bad.pt"
    save_checkpoint(bad, {"encoder": {**encoder.spec(), "part_roles": "handle"}, "heads": heads}, {"encoder": encoder})
    with pytest.raises(CheckpointError, match="part_roles must be a list"):
        load_grounding_model(bad, head="zero-shot")
