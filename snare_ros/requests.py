"""The grounder's requests without ROS: ids that stay unique across restarts, counting messages a topic lost,
and checking the segmenter's views before they are trusted."""

from __future__ import annotations

import itertools
import math
from collections import Counter
from collections.abc import Iterator, Sequence

REQUESTS_PER_MS = 1_000_000


def request_ids(start_ns: int) -> Iterator[int]:
    """start_ms * 1,000,000 + n for the n-th request since start: a restarted grounder's ids are above every
    earlier run's (a run would need a million requests per millisecond to reach the next one's)."""
    return itertools.count(start_ns // 1_000_000 * REQUESTS_PER_MS)


class SequenceGaps:
    """Messages a topic lost, from each publisher's sequence numbers (rmw's publication_sequence_number).

    rclpy does not say which publisher sent a message, so each publisher's numbers are followed as a run:
    a number one above a run's last continues it; 1 (a new publisher) or a number below every run starts
    a run; any other number continues the nearest run below it and the numbers it skips were lost. With
    several publishers at once a skip may be credited to the wrong one; the count is of messages that
    some publisher sent and this subscriber never took.
    """

    def __init__(self, max_runs: int = 64) -> None:
        self.runs: list[int] = []
        self.max_runs = max_runs

    def missed(self, number: int | None) -> int:
        """How many messages were lost just before this one (0 when the rmw gives no numbers)."""
        if number is None:
            return 0
        if number - 1 in self.runs:
            self.runs[self.runs.index(number - 1)] = number
            return 0
        below = [last for last in self.runs if last < number]
        if number == 1 or not below:
            self.runs = [*self.runs, number][-self.max_runs:]
            return 0
        nearest = max(below)
        self.runs[self.runs.index(nearest)] = number
        return number - nearest - 1


def repeated(values: Sequence) -> list:
    """The values that appear more than once, sorted."""
    return sorted(v for v, count in Counter(values).items() if count > 1)


def view_problems(ids: Sequence[int], centroids: Sequence[Sequence[float]],
                  crop_problems: Sequence[str | None]) -> list[str]:
    """Why a segmented view cannot be trusted: id 0 (it means "nothing chosen"), an id twice, a centroid
    that is not finite, a crop the model cannot read (crop_problems: why, per object, None where readable);
    [] for a good view."""
    problems = []
    if 0 in ids:
        problems.append("an object has id 0, which means nothing chosen")
    if twice := repeated(ids):
        problems.append(f"ids {twice} appear more than once")
    broken = [i for i, c in zip(ids, centroids, strict=True) if not all(math.isfinite(v) for v in c)]
    if broken:
        problems.append(f"objects {broken} have a centroid that is not finite")
    unreadable = [(i, why) for i, why in zip(ids, crop_problems, strict=True) if why is not None]
    if unreadable:
        problems.append(f"objects {[i for i, _ in unreadable]} have a crop that cannot be read ({unreadable[0][1]})")
    return problems


def vantage_table_problems(names: Sequence[str], azimuths: Sequence[float]) -> list[str]:
    """Why the arm's vantage table cannot be used: no vantage, an empty or repeated name, an azimuth that is
    not finite; [] for a good table."""
    problems = [] if names else ["it names no vantage point"]
    if any(not name.strip() for name in names):
        problems.append("a vantage point has an empty name")
    if twice := repeated(names):
        problems.append(f"names {twice} appear more than once")
    broken = [n for n, azimuth in zip(names, azimuths, strict=True) if not math.isfinite(azimuth)]
    if broken:
        problems.append(f"vantage points {broken} have an azimuth that is not finite")
    return problems
