"""Events in integer milliseconds and a deterministic queue."""

from __future__ import annotations

import heapq
import itertools
from enum import IntEnum
from typing import NamedTuple


class EventKind(IntEnum):
    """Who an event wakes; at equal times they run in this order."""

    WORLD = 0
    PLANNER = 1
    REACH = 2
    AVOID = 3
    RECOVERY = 4
    """Not queued: the row a recovery behaviour records when it starts (in a reach tick)."""


EVENT_NAMES = [k.name.lower() for k in EventKind]
"""Labels of the ``event`` column of a trajectory file, indexed by its value."""


class Event(NamedTuple):
    """A module's wake-up at ``t_ms``; ``seq`` keeps equal (time, kind) in push order.

    A named tuple, so the heap compares events in C: (time, kind, seq) is unique, and the
    payload is never compared.
    """

    t_ms: int
    kind: int
    seq: int
    payload: object = None


class EventQueue:
    """A heap of events ordered by time, then kind, then push order."""

    def __init__(self) -> None:
        self._heap: list[Event] = []
        self._counter = itertools.count()

    def push(self, t_ms: int, kind: EventKind, payload: object = None) -> None:
        """Schedule ``kind`` at ``t_ms``."""
        heapq.heappush(self._heap, Event(t_ms, int(kind), next(self._counter), payload))

    def pop(self) -> Event:
        """Remove and return the earliest event."""
        return heapq.heappop(self._heap)

    def restore(self, event: Event) -> None:
        """Put back an event just popped; it keeps its place (its time, kind and seq)."""
        heapq.heappush(self._heap, event)

    def peek_t_ms(self) -> int | None:
        """Time of the earliest event, or None if empty."""
        return self._heap[0].t_ms if self._heap else None

    def __len__(self) -> int:
        return len(self._heap)
