"""EventQueue: time, then kind, then push order; payloads never compared."""

from __future__ import annotations

import random

from hybridnav.runtime.events import EVENT_NAMES, Event, EventKind, EventQueue


def drain(queue: EventQueue) -> list[Event]:
    out = []
    while queue:
        out.append(queue.pop())
    return out


def test_kinds_run_world_planner_reach_avoid() -> None:
    # the codes are stored in trajectory files: a new kind only ever comes last
    assert [int(k) for k in EventKind] == [0, 1, 2, 3, 4]
    assert EVENT_NAMES == ["world", "planner", "reach", "avoid", "recovery"]
    assert EventKind.WORLD < EventKind.PLANNER < EventKind.REACH < EventKind.AVOID


def test_orders_by_time_then_kind() -> None:
    queue = EventQueue()
    queue.push(128, EventKind.AVOID)
    queue.push(0, EventKind.AVOID)
    queue.push(0, EventKind.REACH)
    queue.push(0, EventKind.PLANNER)
    queue.push(128, EventKind.WORLD)
    queue.push(64, EventKind.REACH)
    got = [(e.t_ms, e.kind) for e in drain(queue)]
    assert got == [(0, 1), (0, 2), (0, 3), (64, 2), (128, 0), (128, 3)]


def test_equal_time_and_kind_keep_push_order() -> None:
    queue = EventQueue()
    for name in ("first", "second", "third"):
        queue.push(256, EventKind.WORLD, name)
    queue.push(0, EventKind.WORLD, "early")
    assert [e.payload for e in drain(queue)] == ["early", "first", "second", "third"]


def test_payloads_are_never_compared() -> None:
    class Opaque:
        def __lt__(self, other: object) -> bool:
            raise AssertionError("payload compared")

        __gt__ = __le__ = __ge__ = __lt__

    queue = EventQueue()
    for _ in range(20):
        queue.push(8, EventKind.WORLD, Opaque())
    assert len(drain(queue)) == 20


def test_random_pushes_pop_sorted() -> None:
    rng = random.Random(3)
    queue = EventQueue()
    pushed = []
    for i in range(2000):
        t, kind = rng.randrange(0, 50) * 8, EventKind(rng.randrange(4))
        queue.push(t, kind, i)
        pushed.append((t, int(kind), i))
    popped = [(e.t_ms, e.kind, e.payload) for e in drain(queue)]
    assert popped == sorted(pushed)


def test_peek_and_len() -> None:
    queue = EventQueue()
    assert queue.peek_t_ms() is None
    assert len(queue) == 0
    queue.push(1024, EventKind.REACH)
    queue.push(128, EventKind.AVOID)
    assert queue.peek_t_ms() == 128
    assert len(queue) == 2
    event = queue.pop()
    assert (event.t_ms, event.kind, event.payload) == (128, EventKind.AVOID, None)
    assert queue.peek_t_ms() == 1024
    queue.pop()
    assert not queue
    assert queue.peek_t_ms() is None


def test_interleaved_push_and_pop() -> None:
    # the runtime pushes the next tick while popping: later pushes at the same time still follow
    queue = EventQueue()
    queue.push(0, EventKind.AVOID, "a0")
    queue.push(0, EventKind.REACH, "r0")
    first = queue.pop()
    assert first.payload == "r0"
    queue.push(0, EventKind.AVOID, "a1")
    queue.push(0, EventKind.PLANNER, "p")
    assert [e.payload for e in drain(queue)] == ["p", "a0", "a1"]
