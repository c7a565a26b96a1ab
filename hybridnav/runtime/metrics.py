"""What one navigation run achieved: outcome, time, path quality, clearance, contacts, replans.

Computed after the run from its recorded events (poses at every event, i.e. at least every
avoidance tick of 128 ms) and the true world, unknown obstacles included.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from hybridnav.runtime.rules import REACHED
from hybridnav.runtime.scheduler import RunResult
from hybridnav.signals import FloatArray
from hybridnav.world.geometry import clearance, solid_geometry
from hybridnav.world.model import World


@dataclass(frozen=True, slots=True)
class RunMetrics:
    """The per-run figures of §3.2's scenarios (and the robustness sweep).

    Attributes:
        outcome: reached, timeout, unreachable or collided.
        time_to_goal_s: simulated time until the robot stopped at the goal (None if not).
        duration_s: simulated time of the run.
        path_length_m: distance travelled.
        shortest_path_m: a near-shortest collision-free path from start to goal in the world
            as it was at the end of the run, every static obstacle known (inf if none).
        path_ratio: ``path_length_m / shortest_path_m`` for a reached goal (None otherwise).
        min_clearance_m: the smallest gap between the robot's body and any surface (moving
            obstacles included) at the recorded events; 0 at contact.
        contacts: times the robot came into contact with a surface.
        replans: plans made after the first.
        plan_changes: replans that changed the checkpoints.
        checkpoints_reached: checkpoints passed, the goal included.
        checkpoints_planned: checkpoints of the first plan.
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

    @property
    def reached(self) -> bool:
        """Whether the robot stopped at the goal."""
        return self.outcome == REACHED

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (an infinite shortest path becomes None)."""
        doc = asdict(self)
        if not math.isfinite(self.shortest_path_m):
            doc["shortest_path_m"] = None
        return doc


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


def shortest_reference_m(world: World, radius_m: float) -> float:
    """A near-shortest collision-free path length from the world's start to its goal, in the
    world after all its changes with every static obstacle present (moving ones ignored)."""
    from dataclasses import replace

    from hybridnav.plan.grid import shortest_path_length_m

    final = world.at(np.iinfo(np.int64).max)
    final = replace(final, moving_obstacles=())
    return float(shortest_path_length_m(final, world.start.xy_m, world.goal_m, radius_m))


def run_metrics(
    result: RunResult,
    world: World,
    radius_m: float,
    t_ms: FloatArray,
    xy_m: FloatArray,
    shortest_path_m: float | None = None,
) -> RunMetrics:
    """The metrics of a run from its result and its recorded event times and positions.

    ``shortest_path_m`` can be passed when it is already known (many seeds, one world).
    """
    shortest = shortest_reference_m(world, radius_m) if shortest_path_m is None else shortest_path_m
    reached = result.outcome == REACHED
    gaps = body_clearance_m(world, t_ms, xy_m, radius_m)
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
    )
