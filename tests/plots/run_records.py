"""Recorded runs for the run-figure, animation and trajectory-value tests, and their helpers.

The runs are made by the ``hnav run`` command in a subprocess, so these tests depend only on
the command line and the trajectory file format, not on how the application layer is laid out.
"""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

from hybridnav.io.trajectory import TrajectoryRecord, read_trajectory

HORIZON_MS = 20480
CHANGE_T_MS = 8192  # when three_rooms_changing closes its lower doorway


def record_run(world: str, out_dir: Path) -> TrajectoryRecord:
    """Run ``world`` for :data:`HORIZON_MS` with ``hnav run`` and read its trajectory back."""
    command = [
        sys.executable,
        "-m",
        "hybridnav",
        "run",
        f"world={world}",
        f"horizon_ms={HORIZON_MS}",
        f"paths.output_dir={out_dir}",
    ]
    done = subprocess.run(command, cwd=out_dir, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    return read_trajectory(out_dir / "trajectory.h5")


def span_ms(record: TrajectoryRecord) -> float:
    """The time from the first event to the last [ms]."""
    return float(record.events.t_ms[-1] - record.events.t_ms[0])


def expected_footprint_times_ms(record: TrajectoryRecord, interval_ms: float) -> np.ndarray:
    """Every interval from the first event, and the last event (once, if it is on the grid)."""
    t0, t1 = float(record.events.t_ms[0]), float(record.events.t_ms[-1])
    regular = t0 + interval_ms * np.arange(math.floor((t1 - t0) / interval_ms) + 1)
    return np.unique(np.append(regular, t1))


def with_replan(record: TrajectoryRecord) -> TrajectoryRecord:
    """Fig. 9 by hand: at 8.192 s the lower-doorway checkpoint gives way to the upper one.

    The events say the robot passed the west doorway (checkpoint 0) at 4.096 s and was on its
    way to the lower one when the new plan came.
    """
    # plans built from the record's own (whatever module the Plan class lives in)
    template = record.plans[0]
    first = dataclasses.replace(
        template,
        t_ms=0,
        checkpoints_m=np.array([[0.5, 0.35], [1.0, 0.13], [1.35, 0.15]]),
        reason="start",
    )
    second = dataclasses.replace(
        template,
        t_ms=CHANGE_T_MS,
        checkpoints_m=np.array([[1.0, 0.39], [1.35, 0.15]]),
        reason="world_change",
    )
    t_ms = record.events.t_ms
    after = t_ms >= CHANGE_T_MS
    events = dataclasses.replace(
        record.events,
        plan_index=after.astype(np.int32),
        checkpoint_index=np.where(after, 0, (t_ms >= 4096).astype(np.int32)).astype(np.int32),
    )
    return dataclasses.replace(record, plans=(first, second), events=events)


def with_contacts(record: TrajectoryRecord, rows: list[int]) -> TrajectoryRecord:
    """``record`` with contacts at event ``rows`` only."""
    contact = np.zeros(len(record.events), dtype=bool)
    contact[rows] = True
    return dataclasses.replace(record, events=dataclasses.replace(record.events, contact=contact))


def without_events(record: TrajectoryRecord) -> TrajectoryRecord:
    """``record`` with no event rows."""
    empty = {f.name: getattr(record.events, f.name)[:0] for f in dataclasses.fields(record.events)}
    return dataclasses.replace(record, events=dataclasses.replace(record.events, **empty))
