"""The grounder's decisions, without ROS: cleaning expressions, choosing the next vantage, the debug image."""

from __future__ import annotations

import random
import unicodedata
from dataclasses import dataclass

import cv2
import numpy as np

from snare_ros.dataset.snare_format import NUM_VIEWS

VIEW_STEP_DEG = 360.0 / NUM_VIEWS
POLICIES = ("fixed", "random", "next-best-view")


class ExpressionError(ValueError):
    """An expression with nothing to ground."""


def clean_expression(text: str, max_chars: int) -> str:
    """Printable text with single spaces, cut to max_chars; ExpressionError when nothing is left.

    Control and format characters (including zero-width ones) are dropped; emoji and other scripts stay,
    the text encoder decides what they mean.
    """
    kept = "".join(" " if unicodedata.category(c) in ("Cc", "Zl", "Zp") or c.isspace() else c
                   for c in text if unicodedata.category(c) not in ("Cf", "Co", "Cs", "Cn"))
    cleaned = " ".join(kept.split())[:max_chars].strip()
    if not any(c.isalnum() for c in cleaned):
        raise ExpressionError("the expression is empty or has no letters or digits" if not cleaned
                              else f"the expression {cleaned[:40]!r} has no letters or digits")
    return cleaned


def circular_view_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = np.abs(np.asarray(a) - np.asarray(b)) % NUM_VIEWS
    return np.minimum(d, NUM_VIEWS - d)


def predicted_views(estimated: np.ndarray, seen_azimuth_deg: float, azimuth_deg: float) -> np.ndarray:
    """Views each candidate would show from a camera at azimuth_deg, given its view estimated at seen_azimuth_deg.

    SimSNARE's view i is the camera at azimuth i*45 degrees in the object's frame, so turning the camera
    by d degrees about the workspace advances every object's view by d/45.
    """
    return np.round(estimated + (azimuth_deg - seen_azimuth_deg) / VIEW_STEP_DEG).astype(int) % NUM_VIEWS


@dataclass(frozen=True)
class VantageChoice:
    name: str | None
    reason: str


def choose_vantage(policy: str, options: dict[str, float], visited: list[str], current_azimuth_deg: float,
                   estimated_views: np.ndarray | None, confidence: float, stop_confidence: float,
                   rng: random.Random, fixed: str) -> VantageChoice:
    """The next vantage point (name) to look from, or None to answer now.

    options maps vantage names to their azimuths. fixed always takes `fixed`; random picks one not yet
    visited; next-best-view stops when the answer is already confident enough and otherwise takes the
    vantage whose predicted views of the candidates lie farthest from every view seen so far (with the
    view estimates of LaGOR; without them, the largest turn), preferring the shorter move on ties.
    """
    if policy not in POLICIES:
        raise ValueError(f"view policy must be one of {POLICIES}, got {policy!r}")
    unvisited = {n: a for n, a in options.items() if n not in visited}
    if policy == "fixed":
        return VantageChoice(fixed if fixed not in visited else None, "fixed second vantage")
    if not unvisited:
        return VantageChoice(None, "every vantage point visited")
    if policy == "random":
        return VantageChoice(rng.choice(sorted(unvisited)), "random vantage")
    if confidence >= stop_confidence:
        return VantageChoice(None, f"confident enough after {len(visited)} view(s) ({confidence:.2f})")
    seen = np.asarray(estimated_views) if estimated_views is not None and (np.asarray(estimated_views) >= 0).all() \
        else np.zeros((1, 1), int)

    def score(item: tuple[str, float]) -> tuple[float, float]:
        turn = item[1] - current_azimuth_deg
        new = predicted_views(seen[:, -1], current_azimuth_deg, item[1])
        novelty = circular_view_distance(new[:, None], seen).min(axis=1).mean()
        return float(novelty), -abs((turn + 180.0) % 360.0 - 180.0)

    best = max(unvisited.items(), key=score)
    return VantageChoice(best[0], f"next-best-view (predicted novelty {score(best)[0]:.1f} view steps)")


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
