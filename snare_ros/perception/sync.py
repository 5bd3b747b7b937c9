"""Frame assembly without message_filters: parts matched by stamp in a bounded cache, and a bounded queue."""

from __future__ import annotations

import threading
from collections import OrderedDict, deque
from typing import Any, Generic, TypeVar

Item = TypeVar("Item")


class StampMatcher:
    """Collects the parts of a frame (colour, depth, ...) that share one stamp.

    At most capacity stamps wait for their missing parts; beyond that the oldest is forgotten.
    A completed frame also discards older incomplete ones: their parts will not come any more.
    """

    def __init__(self, parts: tuple[str, ...], capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"the stamp cache needs room for at least one frame, got {capacity}")
        self.parts = frozenset(parts)
        self.capacity = capacity
        self.pending: OrderedDict[Any, dict[str, Any]] = OrderedDict()
        self.discarded = 0
        self.last_missing: frozenset[str] = frozenset()  # the parts the last discarded frame lacked

    def add(self, part: str, stamp, message) -> dict[str, Any] | None:
        """The complete frame {part: message} once stamp has every part, else None."""
        if part not in self.parts:
            raise KeyError(f"unknown frame part {part!r}")
        frame = self.pending.setdefault(stamp, {})
        frame[part] = message
        if frame.keys() == self.parts:
            while next(iter(self.pending)) != stamp:
                self._discard_oldest()
            return self.pending.pop(stamp)
        while len(self.pending) > self.capacity:
            self._discard_oldest()
        return None

    def _discard_oldest(self) -> None:
        _, frame = self.pending.popitem(last=False)
        self.discarded += 1
        self.last_missing = self.parts - frame.keys()


class DropOldestQueue(Generic[Item]):
    """A thread-safe queue of at most capacity items that drops the oldest when a new one comes."""

    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"queue capacity must be at least 1, got {capacity}")
        self.items: deque[Item] = deque(maxlen=capacity)
        self.ready = threading.Condition()
        self.dropped = 0

    def put(self, item: Item) -> None:
        with self.ready:
            if len(self.items) == self.items.maxlen:
                self.dropped += 1
            self.items.append(item)
            self.ready.notify()

    def get(self, timeout: float) -> Item | None:
        """The oldest item kept, or None after timeout seconds without one."""
        with self.ready:
            if not self.ready.wait_for(lambda: bool(self.items), timeout):
                return None
            return self.items.popleft()
