"""What the run figures and animations show, derived from a recorded run (no drawing).

Everything here reads a :class:`~hybridnav.io.trajectory.TrajectoryRecord` (and the
:class:`~hybridnav.world.model.World` of the run) and returns plain numbers, arrays and text:

* :class:`Track` / :func:`robot_track`: the robot's poses, one per distinct event time.
* :func:`footprint_times_ms`, :func:`frame_times_ms`: when to draw the robot, or a frame.
* :func:`checkpoint_marks`, :func:`new_checkpoint_masks`: every plan's checkpoints, and which
  a replan introduced or dropped.
* :func:`world_states`, :func:`closed_during_run`, :func:`closing_time_ms`: the world's
  successive states and the doorways that closed.
* :func:`contact_points_m`, :func:`robot_radius_m`, :func:`run_title`, :func:`replans_label`.

Pure numpy: no matplotlib, so this can be tested (and used) without it.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from hybridnav.io.trajectory import TrajectoryRecord
    from hybridnav.world.model import Doorway, World

DEFAULT_ROBOT_RADIUS_M = 0.025  # files written before robot_radius_m was recorded: a Khepera
# checkpoints closer than this are the same checkpoint (planners recompute doorway centres)
SAME_CHECKPOINT_M = 1e-4


# ---------------------------------------------------------------------------------------------
# the robot's track


@dataclass(frozen=True, eq=False)
class Track:
    """The robot's poses, one row per distinct event time (the last event at that time)."""

    t_ms: np.ndarray  # (N,) strictly increasing
    pose: np.ndarray  # (N, 3) x [m], y [m], unwrapped heading [rad]
    row: np.ndarray  # (N,) index of the event row each sample came from

    @property
    def t_start_ms(self) -> float:
        """The first event's time [ms]."""
        return float(self.t_ms[0])

    @property
    def t_end_ms(self) -> float:
        """The last event's time [ms]."""
        return float(self.t_ms[-1])

    def pose_at(self, t_ms: np.ndarray) -> np.ndarray:
        """Poses ``(Q, 3)`` at times ``t_ms``, linear between events (clamped at the ends)."""
        t = np.asarray(t_ms, dtype=float)
        return np.column_stack([np.interp(t, self.t_ms, self.pose[:, i]) for i in range(3)])

    def row_at(self, t_ms: float) -> int:
        """The event row in force at ``t_ms``: the last one at or before it."""
        i = max(int(np.searchsorted(self.t_ms, t_ms, side="right")) - 1, 0)
        return int(self.row[i])


def robot_track(record: TrajectoryRecord) -> Track | None:
    """The robot's track, or None for a record without events."""
    events = record.events
    if len(events) == 0:
        return None
    t_ms = np.asarray(events.t_ms, dtype=float)
    # several modules wake at the same millisecond; the last row holds the state after them
    times, first = np.unique(t_ms, return_index=True)
    last = np.append(first[1:], len(t_ms)) - 1
    pose = np.asarray(events.pose, dtype=float)[last].copy()
    # unwrapped, so interpolating across the +-pi seam does not spin the robot round
    pose[:, 2] = np.unwrap(pose[:, 2])
    return Track(times, pose, last)


def footprint_times_ms(track: Track, interval_ms: float) -> np.ndarray:
    """Every ``interval_ms`` from the start, plus the end (once, if it falls on the grid)."""
    start, end = track.t_start_ms, track.t_end_ms
    times = start + interval_ms * np.arange(math.ceil((end - start) / interval_ms))
    return np.append(times[times < end], end)


def frame_times_ms(track: Track, step_ms: float, max_frames: int) -> np.ndarray:
    """Evenly spaced times from the first to the last event, at most ``step_ms`` apart
    unless that would take more than ``max_frames`` frames."""
    span_ms = track.t_end_ms - track.t_start_ms
    n = min(math.ceil(span_ms / step_ms) + 1, max_frames) if span_ms > 0 else 1
    return np.linspace(track.t_start_ms, track.t_end_ms, max(n, 1))


def heading_ticks(pose: np.ndarray, radius_m: float) -> np.ndarray:
    """Segments ``(Q, 2, 2)`` from each centre to the rim in the heading direction."""
    tip = pose[:, :2] + radius_m * np.column_stack([np.cos(pose[:, 2]), np.sin(pose[:, 2])])
    return np.stack([pose[:, :2], tip], axis=1)


def contact_points_m(record: TrajectoryRecord) -> np.ndarray:
    """Where the robot touched something, ``(C, 2)``: each distinct millimetre once (a robot
    pushing against a wall records hundreds of contacts at one spot)."""
    contact = np.asarray(record.events.contact, dtype=bool)
    return np.unique(np.round(np.asarray(record.events.pose)[contact, :2], 3), axis=0)


# ---------------------------------------------------------------------------------------------
# attributes and text


def robot_radius_m(record: TrajectoryRecord) -> float:
    """The recorded robot radius; a Khepera's where it is missing or not a positive number."""
    value = record.attrs.get("robot_radius_m", DEFAULT_ROBOT_RADIUS_M)
    try:
        radius = float(value)
    except (TypeError, ValueError):
        return DEFAULT_ROBOT_RADIUS_M
    return radius if math.isfinite(radius) and radius > 0 else DEFAULT_ROBOT_RADIUS_M


def _attr_float(record: TrajectoryRecord, key: str) -> float | None:
    try:
        value = float(record.attrs[key])
    except (KeyError, TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _count(n: float, noun: str) -> str:
    return f"{int(n)} {noun}{'s' if n != 1 else ''}"


def run_title(record: TrajectoryRecord, world: World, track: Track | None) -> str:
    """World name, outcome and time; whatever a damaged or old file lacks is left out."""
    name = str(record.attrs.get("world_name") or world.name)
    outcome = record.attrs.get("outcome")
    duration_ms = _attr_float(record, "duration_ms")
    if duration_ms is None and track is not None:
        duration_ms = track.t_end_ms
    head = str(outcome) if outcome is not None else "outcome not recorded"
    if duration_ms is not None:
        head += f" after {duration_ms / 1000.0:.1f} s"
    details = []
    reached = _attr_float(record, "checkpoints_reached")
    if reached is not None:
        details.append(_count(reached, "checkpoint"))
    contacts = _attr_float(record, "contacts")
    if contacts is not None:
        details.append(_count(contacts, "contact"))
    replans = len(record.plans) - 1
    if replans > 0:
        details.append(_count(replans, "replan"))
    if record.plans and len(record.plans[-1].checkpoints_m) == 0:
        details.append("goal unreachable")
    text = f"{name} \N{EM DASH} {head}"
    return f"{text} ({', '.join(details)})" if details else text


def replans_label(record: TrajectoryRecord) -> str:
    """When the replans that brought new checkpoints came: ``replan at 8.2 s``."""
    masks = new_checkpoint_masks(record)
    times_s = [record.plans[i].t_ms / 1000.0 for i, mask in enumerate(masks) if mask.any()]
    if not times_s or len(times_s) > 3:
        return f"{len(times_s)} replans" if times_s else "replan"
    return (
        f"replan{'s' if len(times_s) > 1 else ''} at "
        + ", ".join(f"{t:.1f}" for t in times_s)
        + " s"
    )


# ---------------------------------------------------------------------------------------------
# checkpoints across plans


def plan_points(record: TrajectoryRecord, i: int) -> np.ndarray:
    """Plan ``i``'s checkpoints ``(K, 2)`` [m], the goal last."""
    return np.asarray(record.plans[i].checkpoints_m, dtype=float).reshape(-1, 2)


def _contains(points: np.ndarray, point: np.ndarray) -> bool:
    if len(points) == 0:
        return False
    return bool((np.linalg.norm(points - point, axis=1) <= SAME_CHECKPOINT_M).any())


def new_checkpoint_masks(record: TrajectoryRecord) -> list[np.ndarray]:
    """Per plan, which of its checkpoints the plan before did not have (none for plan 0)."""
    masks = []
    for i in range(len(record.plans)):
        points = plan_points(record, i)
        if i == 0:
            masks.append(np.zeros(len(points), dtype=bool))
        else:
            before = plan_points(record, i - 1)
            masks.append(np.array([not _contains(before, p) for p in points], dtype=bool))
    return masks


def _active_index_before(record: TrajectoryRecord, plan: int, t_ms: float) -> int:
    """The checkpoint ``plan`` was heading for just before ``t_ms`` (0 if it never ran)."""
    events = record.events
    rows = np.flatnonzero((np.asarray(events.plan_index) == plan) & (events.t_ms <= t_ms))
    return int(events.checkpoint_index[rows[-1]]) if len(rows) else 0


@dataclass(frozen=True, eq=False)
class CheckpointMarks:
    """Every distinct checkpoint of every plan, classified for drawing."""

    points_m: np.ndarray  # (C, 2)
    new: np.ndarray  # (C,) bool: introduced by a replan (a triangle)
    superseded: np.ndarray  # (C,) bool: dropped by a replan before it was reached (hollow)

    def without(self, point_m: np.ndarray) -> CheckpointMarks:
        """The marks except one at ``point_m`` (the goal: its star marks it already)."""
        keep = np.linalg.norm(self.points_m - point_m, axis=1) > SAME_CHECKPOINT_M
        return CheckpointMarks(self.points_m[keep], self.new[keep], self.superseded[keep])


def checkpoint_marks(record: TrajectoryRecord) -> CheckpointMarks:
    """Every plan's checkpoints once each, in the order they were first planned."""
    points: list[np.ndarray] = []
    new: list[bool] = []
    superseded: list[bool] = []

    def find(point: np.ndarray) -> int:
        for k, known in enumerate(points):
            if np.linalg.norm(known - point) <= SAME_CHECKPOINT_M:
                return k
        return -1

    masks = new_checkpoint_masks(record)
    for i, plan in enumerate(record.plans):
        current = plan_points(record, i)
        if i > 0:
            # only the checkpoints still ahead when the replan came can be superseded: one
            # already reached drops out of the new plan because it is behind the robot
            before = plan_points(record, i - 1)
            ahead = before[_active_index_before(record, i - 1, plan.t_ms) :]
            for point in ahead:
                k = find(point)  # always found: every earlier plan's points are in the list
                if k >= 0 and not _contains(current, point):
                    superseded[k] = True
        for point, is_new in zip(current, masks[i], strict=True):
            k = find(point)
            if k < 0:
                points.append(point)
                new.append(bool(is_new))
                superseded.append(False)
            else:
                superseded[k] = False  # planned again
    return CheckpointMarks(
        np.array(points).reshape(-1, 2), np.array(new, dtype=bool), np.array(superseded, bool)
    )


# ---------------------------------------------------------------------------------------------
# the world during the run


def world_states(world: World, t_end_ms: float) -> list[tuple[float, float, World]]:
    """The world's successive states up to ``t_end_ms``: ``(since_ms, until_ms, world)``."""
    times = sorted({c.t_ms for c in world.changes if c.t_ms <= t_end_ms})
    edges = [-math.inf, *[float(t) for t in times], math.inf]
    return [(lo, hi, world.at(lo)) for lo, hi in itertools.pairwise(edges)]


def closed_during_run(start: World, end: World) -> list[Doorway]:
    """Doorways open at the start of the run and closed at its end."""
    was_open = {d.name for d in start.doorways if d.is_open}
    return [d for d in end.doorways if not d.is_open and d.name in was_open]


def closing_time_ms(world: World, name: str, t_end_ms: float) -> float | None:
    """When doorway ``name`` last closed by ``t_end_ms``, or None if it did not."""
    times = [
        c.t_ms
        for c in world.changes
        if c.target == name and c.action == "close" and c.t_ms <= t_end_ms
    ]
    return float(times[-1]) if times else None
