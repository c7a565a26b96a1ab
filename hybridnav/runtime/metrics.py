"""What one navigation run achieved: outcome, time, path quality, clearance, contacts, replans.

Computed after the run from its recorded events (poses at every event, i.e. at least every
avoidance tick of 128 ms) and the true world, unknown obstacles included, its timed changes
taken at the times they were applied (a doorway that waited for the robot closed later).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from hybridnav.runtime.rules import REACHED, AppliedChange, RecoveryRecord, solids_differ
from hybridnav.runtime.scheduler import RunResult
from hybridnav.signals import FloatArray
from hybridnav.world.geometry import (
    clearance,
    disc_gap_m,
    obstacle_gap_m,
    point_segment_distance,
    polygon_edges,
    polygon_gap_m,
    solid_geometry,
)
from hybridnav.world.model import World, WorldChange


@dataclass(frozen=True, slots=True)
class RunMetrics:
    """The per-run figures of §3.2's scenarios (and the robustness sweep).

    Attributes:
        outcome: reached, timeout, unreachable or collided.
        time_to_goal_s: simulated time until the robot stopped at the goal (None if not).
        duration_s: simulated time of the run.
        path_length_m: distance travelled.
        shortest_path_m: a near-shortest collision-free path from start to goal in the world
            as it is at the start (t = 0), every static obstacle present, moving ones ignored
            (inf if none): the way the robot would take if nothing changed.
        path_ratio: ``path_length_m / shortest_path_m`` for a reached goal (None otherwise);
            never below 1 but for the reference's few per cent of grid error.
        min_clearance_m: the smallest gap between the robot's body and any surface (moving
            obstacles included) at the recorded events; 0 at contact.
        contacts: times the robot came into contact with a surface.
        replans: plans made after the first.
        plan_changes: replans that changed the checkpoints.
        checkpoints_reached: checkpoints passed, the goal included.
        checkpoints_planned: checkpoints of the first plan.
        shortest_path_final_m: the same from the start in the world after every timed change
            (the way the robot would take had it known the changes from the start; equal to
            ``shortest_path_m`` when no change alters the static solids; inf if none; None
            when not measured, in a document from before it was).
        changes: every timed change applied, with its scheduled and applied time (not in
            :meth:`as_dict`, whose values are all scalars; ``metrics.json`` lists them).
        contact_surfaces: what each contact was with, in order (the surface nearest the
            robot when it began, e.g. ``walls[3], a jamb of doorway 'lower'``); not in
            :meth:`as_dict` either.
        stalls: how often the robot stalled (stayed put for ``runtime.stall_ms``); None when
            not measured, in a document from before it was.
        recoveries: the recovery behaviours run, in order (not in :meth:`as_dict`).
    """

    outcome: str
    time_to_goal_s: float | None
    duration_s: float
    path_length_m: float
    shortest_path_m: float
    path_ratio: float | None
    min_clearance_m: float
    contacts: int
    replans: int
    plan_changes: int
    checkpoints_reached: int
    checkpoints_planned: int
    shortest_path_final_m: float | None = None
    changes: tuple[AppliedChange, ...] = ()
    contact_surfaces: tuple[str, ...] = ()
    stalls: int | None = None
    recoveries: tuple[RecoveryRecord, ...] = ()

    @property
    def reached(self) -> bool:
        """Whether the robot stopped at the goal."""
        return self.outcome == REACHED

    def as_dict(self) -> dict[str, Any]:
        """The scalar figures, JSON-ready (an infinite shortest path becomes None)."""
        doc = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in _LISTS}
        for key in ("shortest_path_m", "shortest_path_final_m"):
            if doc[key] is not None and not math.isfinite(doc[key]):
                doc[key] = None
        return doc


_LISTS = ("changes", "contact_surfaces", "recoveries")


def _nearest_surface(world: World, t_ms: int, xy_m: FloatArray) -> str:
    """The name of the surface of ``world`` at ``t_ms`` nearest the point ``xy_m``."""
    at = world.at(t_ms)
    gaps = [("the outer wall", float(point_segment_distance(xy_m, at.bounds.edges()).min()))]
    for i, wall in enumerate(at.walls):
        jambs = [
            d.name
            for d in at.doorways
            if point_segment_distance(wall.polygon_m, polygon_edges(d.polygon_m)).min() < 1e-6
        ]
        jamb = f", a jamb of doorway {jambs[0]!r}" if jambs else ""
        gaps.append((f"walls[{i}]{jamb}", polygon_gap_m(xy_m, wall.polygon_m)))
    for d in at.doorways:
        if not d.is_open:
            gaps.append((f"the closed doorway {d.name!r}", polygon_gap_m(xy_m, d.polygon_m)))
    for o in at.obstacles:
        if o.present:
            gaps.append((f"the obstacle {o.name!r}", obstacle_gap_m(xy_m, o)))
    for mo in at.moving_obstacles:
        centre = np.asarray(mo.path.position_m(float(t_ms)), dtype=np.float64)
        gaps.append((f"the moving obstacle {mo.name!r}", disc_gap_m(xy_m, centre, mo.radius_m)))
    return min(gaps, key=lambda named: named[1])[0]


def contact_surfaces(
    world: World, t_ms: FloatArray, xy_m: FloatArray, contact: FloatArray
) -> tuple[str, ...]:
    """What each contact (a run of events flagged ``contact``) was with: the surface nearest
    the robot at the first event of it, in the world as it was then."""
    xy_m = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
    return tuple(
        _nearest_surface(world, int(t_ms[k]), xy_m[k : k + 1]) for k in contact_onsets(contact)
    )


def contact_onsets(contact: FloatArray) -> npt.NDArray[np.intp]:
    """The events at which a contact (a run of events flagged ``contact``) began."""
    flags = np.asarray(contact, dtype=bool)
    return np.flatnonzero(flags & ~np.concatenate(([False], flags[:-1])))


def body_clearance_m(
    world: World, t_ms: FloatArray, xy_m: FloatArray, radius_m: float
) -> FloatArray:
    """Gap between a body of ``radius_m`` at each ``xy_m`` ``(E, 2)`` and the nearest surface
    of ``world`` at time ``t_ms`` ``(E,)`` (static solids as changed by then, moving discs)."""
    t_ms = np.asarray(t_ms, dtype=np.int64)
    xy_m = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
    gap = np.full(len(t_ms), np.inf)
    edges = [0, *[c.t_ms for c in world.changes], np.iinfo(np.int64).max]
    for lo, hi in itertools.pairwise(edges):
        # one static geometry per stretch between changes; a change at t counts from t on
        rows = (t_ms >= lo) & (t_ms < hi)
        if rows.any():
            geometry = solid_geometry(world.at(int(lo)))
            gap[rows] = clearance(xy_m[rows], geometry)
    for moving in world.moving_obstacles:
        centres = moving.path.position_m(t_ms.astype(np.float64))
        gap = np.minimum(gap, np.linalg.norm(xy_m - centres, axis=1) - moving.radius_m)
    return np.asarray(gap - radius_m, dtype=np.float64)


def as_applied(world: World, changes: tuple[AppliedChange, ...]) -> World:
    """``world`` with its timed changes at the times they were applied (those never applied
    left out), so that ``world.at(t)`` is the world as the robot met it at ``t``."""
    timed = [WorldChange(c.applied_t_ms, c.action, c.target) for c in changes]  # type: ignore[arg-type]
    return replace(world, changes=tuple(sorted(timed, key=lambda c: c.t_ms)))


def shortest_reference_m(world: World, radius_m: float, final: bool = False) -> float:
    """A near-shortest collision-free path length from the world's start to its goal, with
    every static obstacle present (moving ones ignored), in the world as it is at the start
    (t = 0, changes at 0 made), or with ``final`` after every timed change."""
    from hybridnav.plan.grid import shortest_path_length_m

    at = world.at(np.iinfo(np.int64).max if final else 0)
    at = replace(at, moving_obstacles=())
    return float(shortest_path_length_m(at, world.start.xy_m, world.goal_m, radius_m))


def reversing_figures(t_ms: FloatArray, c: FloatArray, contact: FloatArray) -> tuple[float, int]:
    """How long a run was commanded backwards (the fused c's mean wheel speed below zero),
    in seconds, and how many of its contacts began then: only two IR sensors look back."""
    if len(t_ms) == 0:
        return 0.0, 0
    backwards = c.mean(axis=1) < 0.0
    dt_s = np.diff(np.asarray(t_ms, dtype=np.float64), append=float(t_ms[-1])) / 1000.0
    return float(dt_s[backwards].sum()), int(backwards[contact_onsets(contact)].sum())


def run_metrics(
    result: RunResult,
    world: World,
    radius_m: float,
    t_ms: FloatArray,
    xy_m: FloatArray,
    shortest_path_m: float | None = None,
    shortest_path_final_m: float | None = None,
    contact: FloatArray | None = None,
) -> RunMetrics:
    """The metrics of a run from its result and its recorded event times and positions.

    ``shortest_path_m`` and ``shortest_path_final_m`` can be passed when already known (many
    seeds, one world).  The clearance sees each timed change from when it was applied.  With
    the events' ``contact`` flags, the metrics name what each contact was with.
    """
    shortest = shortest_reference_m(world, radius_m) if shortest_path_m is None else shortest_path_m
    if shortest_path_final_m is not None:
        shortest_final = shortest_path_final_m
    elif solids_differ(world.at(0), world.at(np.iinfo(np.int64).max)):  # any change made
        shortest_final = shortest_reference_m(world, radius_m, final=True)
    else:
        shortest_final = shortest
    reached = result.outcome == REACHED
    gaps = body_clearance_m(as_applied(world, result.changes), t_ms, xy_m, radius_m)
    changes = sum(
        not np.array_equal(a.checkpoints_m, b.checkpoints_m)
        for a, b in itertools.pairwise(result.plans)
    )
    return RunMetrics(
        outcome=result.outcome,
        time_to_goal_s=result.duration_ms / 1000.0 if reached else None,
        duration_s=result.duration_ms / 1000.0,
        path_length_m=float(result.path_length_m),
        shortest_path_m=shortest,
        path_ratio=(
            float(result.path_length_m / shortest)
            if reached and math.isfinite(shortest) and shortest > 0
            else None
        ),
        min_clearance_m=float(max(gaps.min(), 0.0)) if len(gaps) else math.inf,
        contacts=int(result.contacts),
        replans=result.replans,
        plan_changes=int(changes),
        checkpoints_reached=int(result.checkpoints_reached),
        checkpoints_planned=len(result.plans[0].checkpoints_m) if result.plans else 0,
        shortest_path_final_m=shortest_final,
        changes=result.changes,
        contact_surfaces=(
            ()
            if contact is None
            else contact_surfaces(as_applied(world, result.changes), t_ms, xy_m, contact)
        ),
        stalls=result.stalls,
        recoveries=result.recoveries,
    )
