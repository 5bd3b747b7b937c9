"""View policies: where the grounder looks next, or whether it answers now. One interface, three policies."""

from __future__ import annotations

import random
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from snare_ros.constants import NUM_VIEWS

VIEW_STEP_DEG = 360.0 / NUM_VIEWS
POLICIES = ("fixed", "random", "next-best-view")


@dataclass(frozen=True)
class Situation:
    """What a policy knows when it chooses: the vantages it may choose from (name -> azimuth, degrees), the ones
    already seen or refused, the current azimuth, and the latest decision (LaGOR's view estimates [M, N], -1
    without an estimator; the chosen probability)."""

    options: Mapping[str, float]
    visited: tuple[str, ...]
    here_deg: float
    estimated_views: np.ndarray
    confidence: float


@dataclass(frozen=True)
class VantageChoice:
    name: str | None  # None: answer now
    reason: str


class ViewPolicy(Protocol):
    # False where choose() ignores the decision: its choice can be made before the first look's decision, and
    # the camera set off while that look is segmented.
    reads_decision: bool

    def choose(self, situation: Situation) -> VantageChoice:
        """The next vantage to look from, or a choice with no name to answer now."""


@dataclass(frozen=True)
class FixedPolicy:
    """Always the same second vantage (the paper's robot experiment)."""

    vantage: str
    reads_decision = False

    def choose(self, situation: Situation) -> VantageChoice:
        return VantageChoice(None if self.vantage in situation.visited else self.vantage, "fixed second vantage")


@dataclass(frozen=True)
class RandomPolicy:
    """Any option not yet visited."""

    rng: random.Random
    reads_decision = False

    def choose(self, situation: Situation) -> VantageChoice:
        unvisited = sorted(set(situation.options) - set(situation.visited))
        if not unvisited:
            return VantageChoice(None, "every vantage point visited")
        return VantageChoice(self.rng.choice(unvisited), "random vantage")


@dataclass(frozen=True)
class NextBestView:
    """Answer now when confident enough; otherwise the option with the most expected gain.

    For each candidate, the view it would show from an option is predicted from LaGOR's estimate of its current
    view (without estimates, from the turn alone), and view_gain(offset in 45-degree steps) scores that view
    against the nearest one seen; the shorter move wins ties.
    """

    stop_confidence: float
    view_gain: Callable[[int], float]
    reads_decision = True

    def choose(self, situation: Situation) -> VantageChoice:
        unvisited = {n: a for n, a in situation.options.items() if n not in situation.visited}
        if not unvisited:
            return VantageChoice(None, "every vantage point visited")
        if situation.confidence >= self.stop_confidence:
            return VantageChoice(None, f"confident enough after {len(situation.visited)} view(s) "
                                       f"({situation.confidence:.2f})")
        estimated = np.asarray(situation.estimated_views)
        seen = estimated if estimated.size and (estimated >= 0).all() else np.zeros((1, 1), int)

        def score(item: tuple[str, float]) -> tuple[float, float]:
            turn = item[1] - situation.here_deg
            new = predicted_views(seen[:, -1], situation.here_deg, item[1])
            gains = [min(self.view_gain(int(v - s)) for s in row) for v, row in zip(new, seen, strict=True)]
            return float(np.mean(gains)), -abs((turn + 180.0) % 360.0 - 180.0)

        best = max(unvisited.items(), key=score)
        return VantageChoice(best[0], f"next-best-view (expected gain {score(best)[0]:.2f})")


def predicted_views(estimated: np.ndarray, seen_azimuth_deg: float, azimuth_deg: float) -> np.ndarray:
    """Views each candidate would show from a camera at azimuth_deg, given its view estimated at seen_azimuth_deg.

    SimSNARE's view i is the camera at azimuth i*45 degrees in the object's frame, so turning the camera
    by d degrees about the workspace advances every object's view by d/45.
    """
    return np.round(estimated + (azimuth_deg - seen_azimuth_deg) / VIEW_STEP_DEG).astype(int) % NUM_VIEWS

