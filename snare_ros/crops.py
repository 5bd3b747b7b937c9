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
    if rgb.shape[:2] != mask.shape[:2]:
        raise ValueError(f"image {rgb.shape[:2]} and mask {mask.shape[:2]} differ in size")
    on = kept_pixels(mask, dilate_px)
    out = np.empty((size, size, 3), np.uint8)
    out[:] = BACKGROUND_RGB
    if not on.any():
        return out
    ys, xs = np.nonzero(on)
    y0, y1, x0, x1 = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
    side = int(np.ceil(max(y1 - y0, x1 - x0) * (1 + 2 * MARGIN)))
    canvas = np.empty((side, side, 3), np.uint8)
    canvas[:] = BACKGROUND_RGB
    oy, ox = (side - (y1 - y0)) // 2, (side - (x1 - x0)) // 2
    patch = np.where(on[y0:y1, x0:x1, None], rgb[y0:y1, x0:x1, :3], np.array(BACKGROUND_RGB, np.uint8))
    canvas[oy:oy + y1 - y0, ox:ox + x1 - x0] = patch
    return cv2.resize(canvas, (size, size), interpolation=cv2.INTER_AREA)
