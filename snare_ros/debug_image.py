"""The grounder's debug image: what it saw and what it chose, for a person watching."""

from __future__ import annotations

import cv2
import numpy as np


def debug_image(rgb: np.ndarray, boxes: dict[int, tuple[int, int, int, int]], probabilities: dict[int, float],
                chosen: int | None, expression: str, status: str) -> np.ndarray:
    """The camera image with every candidate's box and probability, the chosen one in green, and the text."""
    out = np.ascontiguousarray(rgb.copy())
    for obj_id, (x, y, w, h) in boxes.items():
        colour = (0, 200, 0) if obj_id == chosen else (230, 160, 0)
        cv2.rectangle(out, (x, y), (x + w, y + h), colour, 3 if obj_id == chosen else 2)
        label = f"#{obj_id} p={probabilities.get(obj_id, float('nan')):.2f}"
        cv2.putText(out, label, (x, max(14, y - 6)), cv2.FONT_HERSHEY_SIMPLEX, 0.5, colour, 2, cv2.LINE_AA)
    banner = f"{expression[:70]}  [{status}]"
    cv2.rectangle(out, (0, 0), (out.shape[1], 24), (0, 0, 0), -1)
    cv2.putText(out, banner.encode("ascii", "replace").decode(), (6, 17), cv2.FONT_HERSHEY_SIMPLEX, 0.5,
                (255, 255, 255), 1, cv2.LINE_AA)
    return out
