"""Trajectory files (``trajectory.h5``, schema ``hybridnav.trajectory``): one run, every event.

Layout (documented in docs/file-formats.md):

    /            attrs: schema, schema_version, provenance (config_yaml, seed,
                 hybridnav_version, git_commit, created_utc), world_name, world_source,
                 world_yaml, outcome, duration_ms, checkpoints_reached, contacts, path_length_m
    /events      one row per event: t_ms (E,) int64, event (E,) uint8 (attr labels),
                 pose (E, 3), wheels (E, 2), c_p (E, 2), c_o (E, 2), c (E, 2), ir (E, n_ir),
                 checkpoint_index (E,) int32, plan_index (E,) int32, contact (E,) bool
    /plans       t_ms (P,) int64, offset (P + 1,) int64, checkpoints_m (Q, 2): plan i is
                 checkpoints_m[offset[i]:offset[i + 1]]; reason (P,) bytes (start,
                 world_change, no_progress)
    /changes     (version 2) the timed changes applied, in order: t_ms (C,) int64 as
                 scheduled, applied_t_ms (C,) int64, action (C,) bytes, target (C,) bytes;
                 a version 1 file has none (its changes were applied at their times)
    /recoveries  (version 3) the recovery behaviours run, in order: t_ms (R,) int64,
                 behaviour (R,) bytes, duration_ms (R,) int64, count (R,) int64; each is
                 also an event row (event ``recovery``); an older file has none
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from hybridnav.errors import HybridNavError
from hybridnav.io.hdf5 import append_rows, create_appendable, open_checked, read_attr, read_dataset
from hybridnav.runtime.events import EVENT_NAMES
from hybridnav.runtime.recorder import EventBlock
from hybridnav.runtime.rules import AppliedChange, Plan, RecoveryRecord
from hybridnav.runtime.scheduler import RunResult
from hybridnav.world.files import world_from_text
from hybridnav.world.model import World

SCHEMA = "hybridnav.trajectory"
SCHEMA_VERSION = 3

_EVENT_COLUMNS: dict[str, tuple[tuple[int, ...], Any, str]] = {
    "t_ms": ((), np.int64, "ms"),
    "event": ((), np.uint8, ""),
    "pose": ((3,), np.float64, "m, m, rad"),
    "wheels": ((2,), np.float64, "m/s"),
    "c_p": ((2,), np.float64, "m/s"),
    "c_o": ((2,), np.float64, "m/s"),
    "c": ((2,), np.float64, "m/s"),
    "checkpoint_index": ((), np.int32, ""),
    "plan_index": ((), np.int32, ""),
    "contact": ((), np.bool_, ""),
}


class TrajectoryWriter:
    """A :class:`~hybridnav.runtime.recorder.Recorder` sink appending blocks to ``/events``."""

    def __init__(self, f: h5py.File, n_ir: int) -> None:
        group = f.create_group("events")
        self._datasets = {
            name: create_appendable(group, name, width, dtype, units)
            for name, (width, dtype, units) in _EVENT_COLUMNS.items()
        }
        self._datasets["ir"] = create_appendable(group, "ir", (n_ir,), np.float64, "reading")
        self._datasets["event"].attrs["labels"] = EVENT_NAMES

    def __call__(self, block: EventBlock) -> None:
        """Append one block of event rows."""
        for name, dataset in self._datasets.items():
            append_rows(dataset, getattr(block, name))


def write_run(f: h5py.File, result: RunResult, world_attrs: Mapping[str, Any]) -> None:
    """Write the plans and the run's outcome into an open trajectory file."""
    plans = f.create_group("plans")
    counts = [len(p.checkpoints_m) for p in result.plans]
    plans.create_dataset("t_ms", data=np.array([p.t_ms for p in result.plans], dtype=np.int64))
    plans.create_dataset("offset", data=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64))
    stacked = (
        np.vstack([p.checkpoints_m for p in result.plans]) if result.plans else np.zeros((0, 2))
    )
    plans.create_dataset("checkpoints_m", data=stacked.astype(np.float64))
    plans.create_dataset("reason", data=np.array([p.reason for p in result.plans], dtype="S"))
    changes = f.create_group("changes")
    changes.create_dataset("t_ms", data=np.array([c.t_ms for c in result.changes], np.int64))
    applied = [c.applied_t_ms for c in result.changes]
    changes.create_dataset("applied_t_ms", data=np.array(applied, dtype=np.int64))
    for name in ("action", "target"):
        text = [getattr(c, name) for c in result.changes]
        changes.create_dataset(name, data=np.array(text, dtype="S") if text else np.zeros(0, "S1"))
    recoveries = f.create_group("recoveries")
    for name in ("t_ms", "duration_ms", "count"):
        values = [getattr(r, name) for r in result.recoveries]
        recoveries.create_dataset(name, data=np.array(values, dtype=np.int64))
    names = [r.behaviour for r in result.recoveries]
    recoveries.create_dataset(
        "behaviour", data=np.array(names, dtype="S") if names else np.zeros(0, "S1")
    )
    for key, value in world_attrs.items():
        f.attrs[key] = value
    f.attrs["outcome"] = result.outcome
    f.attrs["duration_ms"] = int(result.duration_ms)
    f.attrs["checkpoints_reached"] = int(result.checkpoints_reached)
    f.attrs["contacts"] = int(result.contacts)
    f.attrs["path_length_m"] = float(result.path_length_m)
    f.attrs["stalls"] = int(result.stalls)


@dataclass(frozen=True, slots=True, eq=False)
class TrajectoryRecord:
    """A trajectory file read back: its attributes, events, plans, applied changes (none
    from a version 1 file) and recoveries (none from a file older than version 3)."""

    attrs: dict[str, Any]
    events: EventBlock
    plans: tuple[Plan, ...]
    path: str = "<memory>"
    changes: tuple[AppliedChange, ...] = ()
    recoveries: tuple[RecoveryRecord, ...] = ()

    def world(self) -> World:
        """The world the run was in, rebuilt from the copy of its file stored in the record."""
        text = str(self.attrs.get("world_yaml", ""))
        if not text:
            raise HybridNavError(
                f"{self.path}: attribute world_yaml is empty; cannot rebuild the world"
            )
        return world_from_text(text, f"{self.path}:world_yaml")

    def world_as_run(self) -> World:
        """:meth:`world` with its timed changes at the times the run applied them (a change
        may have waited for the robot); from a version 1 file, as the world file times them."""
        from hybridnav.runtime.metrics import as_applied

        world = self.world()
        return as_applied(world, self.changes) if self.attrs["schema_version"] >= 2 else world


def read_trajectory(path: str | Path) -> TrajectoryRecord:
    """Read a ``trajectory.h5``; any damage gives one line naming the file and the part."""
    with open_checked(path, SCHEMA, SCHEMA_VERSION) as f:
        attrs = {key: read_attr(f, key, path) for key in f.attrs}
        if "events" not in f or "plans" not in f:
            raise HybridNavError(f"{path}: groups /events and /plans are required")
        ev = f["events"]
        columns = {name: read_dataset(ev, name, path) for name in (*_EVENT_COLUMNS, "ir")}
        lengths = {len(v) for v in columns.values()}
        if len(lengths) != 1:
            raise HybridNavError(
                f"{path}: /events datasets have different lengths {sorted(lengths)}"
            )
        pl = f["plans"]
        t_ms = read_dataset(pl, "t_ms", path)
        offset = read_dataset(pl, "offset", path)
        checkpoints = read_dataset(pl, "checkpoints_m", path)
        reasons = (
            [r.decode() for r in read_dataset(pl, "reason", path)]
            if "reason" in pl
            else ["start"] * len(t_ms)
        )
        plans = tuple(
            Plan(int(t), checkpoints[offset[i] : offset[i + 1]], reasons[i])
            for i, t in enumerate(t_ms)
        )
        changes = _read_changes(f, path)
        recoveries = _read_recoveries(f, path)
    return TrajectoryRecord(
        attrs=attrs,
        events=EventBlock(**columns),
        plans=plans,
        path=str(path),
        changes=changes,
        recoveries=recoveries,
    )


def _read_recoveries(f: h5py.File, path: str | Path) -> tuple[RecoveryRecord, ...]:
    """The recoveries of a version 3 file (an older one has no ``/recoveries``)."""
    if int(f.attrs["schema_version"]) < 3:
        return ()
    if "recoveries" not in f:
        raise HybridNavError(f"{path}: group /recoveries is required")
    g = f["recoveries"]
    columns = [
        read_dataset(g, name, path) for name in ("t_ms", "behaviour", "duration_ms", "count")
    ]
    if len({len(c) for c in columns}) != 1:
        raise HybridNavError(f"{path}: /recoveries datasets have different lengths")
    return tuple(
        RecoveryRecord(int(t), b.decode(), int(d), int(n))
        for t, b, d, n in zip(*columns, strict=True)
    )


def _read_changes(f: h5py.File, path: str | Path) -> tuple[AppliedChange, ...]:
    """The applied changes of a version 2 file (a version 1 file has no ``/changes``)."""
    if int(f.attrs["schema_version"]) < 2:
        return ()
    if "changes" not in f:
        raise HybridNavError(f"{path}: group /changes is required")
    g = f["changes"]
    t_ms, applied = read_dataset(g, "t_ms", path), read_dataset(g, "applied_t_ms", path)
    action, target = read_dataset(g, "action", path), read_dataset(g, "target", path)
    if not len(t_ms) == len(applied) == len(action) == len(target):
        raise HybridNavError(f"{path}: /changes datasets have different lengths")
    return tuple(
        AppliedChange(int(t), a.decode(), n.decode(), int(at))
        for t, at, a, n in zip(t_ms, applied, action, target, strict=True)
    )
