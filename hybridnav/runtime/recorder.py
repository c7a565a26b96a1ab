"""Recorder: one row per event, buffered and handed on in blocks so memory stays flat."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hybridnav.signals import FloatArray

SCALAR_COLUMNS = (
    "t_ms", "event", "x_m", "y_m", "heading_rad", "wheel_left_mps", "wheel_right_mps",
    "c_p_left_mps", "c_p_right_mps", "c_o_left_mps", "c_o_right_mps", "c_left_mps",
    "c_right_mps", "checkpoint_index", "plan_index", "contact",
)  # fmt: skip


@dataclass(frozen=True, slots=True, eq=False)
class EventBlock:
    """A block of recorded event rows (E rows).

    Attributes:
        t_ms: ``(E,)`` int64 event times.
        event: ``(E,)`` uint8 event kinds (see ``runtime.events.EVENT_NAMES``).
        pose: ``(E, 3)`` x [m], y [m], heading [rad] at the event.
        wheels: ``(E, 2)`` wheel speeds the motors ran at [m/s].
        c_p, c_o, c: ``(E, 2)`` the reach command, the avoid command and the fused motor
            command in force after the event [m/s].
        ir: ``(E, n_ir)`` IR readings.
        checkpoint_index: ``(E,)`` int32 index of the active checkpoint in the active plan.
        plan_index: ``(E,)`` int32 index of the active plan (see ``Plan``).
        contact: ``(E,)`` bool, touched a surface since the previous event.
    """

    t_ms: FloatArray
    event: FloatArray
    pose: FloatArray
    wheels: FloatArray
    c_p: FloatArray
    c_o: FloatArray
    c: FloatArray
    ir: FloatArray
    checkpoint_index: FloatArray
    plan_index: FloatArray
    contact: FloatArray

    def __len__(self) -> int:
        return len(self.t_ms)

    @staticmethod
    def concatenate(blocks: list[EventBlock], n_ir: int) -> EventBlock:
        """Join blocks end to end (an empty list gives an empty block)."""
        if not blocks:
            return _block(np.zeros((0, len(SCALAR_COLUMNS))), np.zeros((0, n_ir)))
        fields = {name: np.concatenate([getattr(b, name) for b in blocks]) for name in _FIELDS}
        return EventBlock(**fields)


_FIELDS = ("t_ms", "event", "pose", "wheels", "c_p", "c_o", "c", "ir",
           "checkpoint_index", "plan_index", "contact")  # fmt: skip


def _block(rows: FloatArray, ir: FloatArray) -> EventBlock:
    return EventBlock(
        t_ms=rows[:, 0].astype(np.int64),
        event=rows[:, 1].astype(np.uint8),
        pose=rows[:, 2:5].copy(),
        wheels=rows[:, 5:7].copy(),
        c_p=rows[:, 7:9].copy(),
        c_o=rows[:, 9:11].copy(),
        c=rows[:, 11:13].copy(),
        ir=ir,
        checkpoint_index=rows[:, 13].astype(np.int32),
        plan_index=rows[:, 14].astype(np.int32),
        contact=rows[:, 15].astype(bool),
    )


class Recorder:
    """Collects event rows and hands a full :class:`EventBlock` to ``sink`` every ``block_rows``.

    With ``sink=None`` blocks are kept in memory (:meth:`events` joins them); a file sink
    (``io.hdf5``) appends them to resizable datasets instead, so a long run's memory stays flat.
    """

    def __init__(
        self, n_ir: int, sink: Callable[[EventBlock], None] | None = None, block_rows: int = 4096
    ) -> None:
        self.n_ir = n_ir
        self._sink = sink
        self._block_rows = block_rows
        self._rows: list[tuple[float, ...]] = []
        self._ir: list[FloatArray] = []
        self._kept: list[EventBlock] = []
        self.n_rows = 0

    def record(self, row: tuple[float, ...], ir: FloatArray) -> None:
        """Add one row: the values of ``SCALAR_COLUMNS`` in order, and the IR readings."""
        self._rows.append(row)
        self._ir.append(ir)
        self.n_rows += 1
        if len(self._rows) >= self._block_rows:
            self.flush()

    def flush(self) -> None:
        """Hand the buffered rows on as one block."""
        if not self._rows:
            return
        block = _block(np.array(self._rows, dtype=np.float64), np.array(self._ir, dtype=np.float64))
        self._rows, self._ir = [], []
        if self._sink is None:
            self._kept.append(block)
        else:
            self._sink(block)

    def events(self) -> EventBlock:
        """Every row recorded so far (in-memory recorders only)."""
        self.flush()
        return EventBlock.concatenate(self._kept, self.n_ir)
