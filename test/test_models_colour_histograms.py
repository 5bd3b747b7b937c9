"""The colour histograms beside the CNN: shares of the object's pixels (not the background), and where."""

import numpy as np
import torch

from snare_ros.crops import BACKGROUND_RGB
from snare_ros.models.encoders import COLOUR_LEVELS, HISTOGRAM_DIM, SmallImageNet, colour_histograms

BINS = COLOUR_LEVELS ** 3


def test_colour_shares_count_only_the_object_and_say_where_a_colour_is():
    image = np.full((16, 16, 3), BACKGROUND_RGB, np.uint8)
    image[:4, :8] = (200, 30, 30)  # a red lid, top left
    image[4:12, :8] = (35, 70, 200)  # a blue body below it
    shares = colour_histograms(torch.from_numpy(image)[None])[0].numpy()
    assert shares.shape == (HISTOGRAM_DIM,)
    whole, quadrants = shares[:BINS], shares[BINS:].reshape(4, BINS)
    assert np.count_nonzero(whole) == 2 and np.isclose(whole.sum(), 1.0) and np.isclose(whole.max(), 2 / 3)
    assert np.count_nonzero(quadrants[0]) == 2 and np.count_nonzero(quadrants[2]) == 1
    assert not quadrants[1].any() and not quadrants[3].any()


def test_an_empty_crop_gives_zeros_and_the_image_net_takes_a_batch():
    empty = np.full((2, 64, 64, 3), BACKGROUND_RGB, np.uint8)
    assert not colour_histograms(torch.from_numpy(empty)).any()
    assert SmallImageNet(64)(torch.from_numpy(empty)).shape == (2, 512)
