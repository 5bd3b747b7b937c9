"""Object crops in one style for training renders and robot views, so the model sees alike images.

As in the paper's robot experiment, the background is replaced by a neutral grey and the object is
centred in a square with a margin, then resized. The mask is not dilated: pybullet's masks of the
renders are exact and the segmenter's nearly so (IoU 0.99), so dilating only adds a rim of the
table's colour around every object (benchmarks/view_gap.py measures it).
"""

from __future__ import annotations

import cv2
import numpy as np

BACKGROUND_RGB = (128, 128, 128)
DEFAULT_CROP_SIZE = 224
MARGIN = 0.1
DILATE_PX = 0


def kept_pixels(mask: np.ndarray, dilate_px: int = DILATE_PX) -> np.ndarray:
    """The pixels square_crop shows: the mask, dilated by dilate_px."""
    on = mask.astype(bool)
    if dilate_px <= 0:
        return on
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * dilate_px + 1, 2 * dilate_px + 1))
    return cv2.dilate(on.astype(np.uint8), kernel).astype(bool)


def square_crop(rgb: np.ndarray, mask: np.ndarray, size: int = DEFAULT_CROP_SIZE,
                dilate_px: int = DILATE_PX) -> np.ndarray:
    """Masked square crop (size x size x 3, uint8) of the object under mask; grey where not object."""
    canvas = square_canvas(rgb[..., :3], kept_pixels(mask, dilate_px), np.array(BACKGROUND_RGB, np.uint8))
    return cv2.resize(canvas, (size, size), interpolation=cv2.INTER_AREA)


def square_labels(labels: np.ndarray, mask: np.ndarray, size: int = DEFAULT_CROP_SIZE) -> np.ndarray:
    """labels (uint8 per pixel) where square_crop puts the pixels under mask, 0 elsewhere: a crop's
    per-pixel annotation (nearest neighbour, so no label is blended with another)."""
    canvas = square_canvas(labels, kept_pixels(mask), np.uint8(0))
    return cv2.resize(canvas, (size, size), interpolation=cv2.INTER_NEAREST)


def square_canvas(image: np.ndarray, on: np.ndarray, fill: np.ndarray) -> np.ndarray:
    """The pixels of image under on, centred in a square with MARGIN around their box, fill elsewhere."""
    if image.shape[:2] != on.shape[:2]:
        raise ValueError(f"image {image.shape[:2]} and mask {on.shape[:2]} differ in size")
    if not on.any():
        return np.full((1, 1, *image.shape[2:]), fill, image.dtype)
    ys, xs = np.nonzero(on)
    y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
    side = int(np.ceil(max(y1 - y0, x1 - x0) * (1 + 2 * MARGIN)))
    canvas = np.full((side, side, *image.shape[2:]), fill, image.dtype)
    oy, ox = (side - (y1 - y0)) // 2, (side - (x1 - x0)) // 2
    inside = on[y0:y1, x0:x1].reshape(y1 - y0, x1 - x0, *([1] * (image.ndim - 2)))
    canvas[oy:oy + y1 - y0, ox:ox + x1 - x0] = np.where(inside, image[y0:y1, x0:x1], fill)
    return canvas
