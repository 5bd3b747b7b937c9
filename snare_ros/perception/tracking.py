"""Object ids that survive camera motion: detections are matched to remembered world positions."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment


@dataclass
class Track:
    position: np.ndarray  # running mean of the observed positions
    observations: int


class ObjectTracker:
    """Gives each detection in a view the id of the nearest remembered object within tolerance_m.

    One view's detections get distinct ids (optimal assignment); an unmatched detection is a new
    object. Objects out of view are remembered until reset().
    """

    def __init__(self, tolerance_m: float) -> None:
        if tolerance_m <= 0:
            raise ValueError(f"association tolerance must be positive, got {tolerance_m}")
        self.tolerance_m = tolerance_m
        self.tracks: dict[int, Track] = {}
        self.next_id = 1

    def reset(self) -> None:
        self.tracks.clear()
        self.next_id = 1

    def assign(self, positions: list[np.ndarray]) -> list[int]:
        ids = [0] * len(positions)
        known = list(self.tracks)
        if positions and known:
            distance = np.linalg.norm(np.asarray(positions)[:, None, :]
                                      - np.asarray([self.tracks[i].position for i in known])[None, :, :], axis=2)
            for row, col in zip(*linear_sum_assignment(distance), strict=True):
                if distance[row, col] <= self.tolerance_m:
                    ids[row] = known[col]
        for index, position in enumerate(positions):
            if ids[index] == 0:
                ids[index] = self.next_id
                self.next_id += 1
                self.tracks[ids[index]] = Track(np.asarray(position, float), 0)
            track = self.tracks[ids[index]]
            track.observations += 1
            track.position = track.position + (np.asarray(position, float) - track.position) / track.observations
        return ids
