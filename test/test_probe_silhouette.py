"""benchmarks/probes.py's silhouette profile: the outline measured in bands, whatever the object's colours."""

import sys
from pathlib import Path

import numpy as np
import torch

from snare_ros.crops import BACKGROUND_RGB

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
from probes import SILHOUETTE_BANDS as B  # noqa: E402
from probes import silhouette_profile  # noqa: E402


def crop(*boxes: tuple[int, int, int, int], colour=(200, 40, 40)) -> np.ndarray:
    image = np.full((64, 64, 3), BACKGROUND_RGB, np.uint8)
    for y0, y1, x0, x1 in boxes:
        image[y0:y1, x0:x1] = colour
    return image


def profiles(*images: np.ndarray) -> np.ndarray:
    return silhouette_profile(torch.from_numpy(np.stack(images))).numpy()


def test_a_tall_object_and_a_flat_one_differ_in_extent_and_aspect_not_in_fill():
    tall, flat = profiles(crop((8, 56, 28, 36)), crop((28, 36, 8, 56)))
    assert tall.shape == (4 * B + 4,)
    height, width, fill, aspect = tall[-4:]
    assert (height, width, fill) == (0.75, 0.125, 1.0) and np.isclose(aspect, np.log(6))
    assert np.allclose(flat[-4:], [0.125, 0.75, 1.0, -np.log(6)])


def test_legs_side_by_side_are_counted_in_the_bands_below_the_top():
    table = profiles(crop((8, 24, 8, 56), (24, 56, 10, 14), (24, 56, 50, 54)))[0]
    row_runs, width_at_height = table[2 * B:3 * B] * 4, table[:B]
    assert np.allclose(row_runs[2:6], 1) and np.allclose(row_runs[6:14], 2) and not row_runs[14:].any()
    assert np.allclose(width_at_height[2:6], 0.75) and np.allclose(width_at_height[6:14], 0.125)


def test_colour_does_not_change_the_profile_and_an_empty_crop_gives_zeros():
    shape = ((8, 56, 20, 44), (30, 40, 44, 52))
    red, blue = profiles(crop(*shape), crop(*shape, colour=(30, 60, 220)))
    assert np.array_equal(red, blue)
    assert not profiles(np.full((64, 64, 3), BACKGROUND_RGB, np.uint8)).any()
