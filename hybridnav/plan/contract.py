"""The :class:`~hybridnav.protocols.Planner` contract as executable checks.

:func:`check_planner` plans with a planner a factory builds and checks everything the runtime
relies on: a plan is a ``(K, 2)`` float64 array ending exactly at the goal, whose every leg
(from the start through each checkpoint) keeps the robot's radius from every solid; a replan
from a doorway or from beside a wall is valid too; and an unreachable goal (cut off, inside a
wall, too near one, outside the bounds) is the empty plan ``(0, 2)``.  A new planner passes
this before it is registered, as a backend passes :func:`hybridnav.sim.contract.check_backend`.

Example:
    >>> from hybridnav.plan.contract import check_planner
    >>> from hybridnav.plan.cells import CellsPlanner
    >>> check_planner(CellsPlanner, worlds=["three_rooms"], random_pairs=5)
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from hybridnav.signals import FloatArray, Pose
from hybridnav.world.files import list_worlds, load_world, resolve_world
from hybridnav.world.geometry import clearance, inside_solid, solid_geometry
from hybridnav.world.model import World, WorldChange

if TYPE_CHECKING:
    from hybridnav.protocols import Planner

ROBOT_RADIUS_M = 0.025
"""The radius the planners are built with by default (the paper's Khepera)."""
_SAMPLE_M = 0.002
_TOL_M = 1e-9

REPLAN_POSES_XY_M = (
    (0.5, 0.35),  # the west doorway's centre
    (0.5, 0.32),  # in the west doorway, off centre
    (1.0, 0.10),  # in the lower doorway, off centre
    (0.12, 0.028),  # 3 mm beyond the radius from the bottom wall
    (0.028, 0.25),  # near the west edge
    (0.468, 0.2),  # near the west face of the wall at x = 0.5
    (0.6, 0.45),  # in the middle room's corner, behind the wall end
)
"""Starts in ``three_rooms`` a replan must handle: in doorways and beside walls."""
UNREACHABLE = (
    (("lower", "upper"), (1.35, 0.15)),  # the east room cut off
    ((), (0.5, 0.1)),  # inside the wall at x = 0.5
    ((), (1.35, 0.01)),  # closer than the radius to the bottom wall
    ((), (1.6, 0.2)),  # outside the bounds
)
"""``(closed doorways, goal)`` pairs in ``three_rooms`` with no way to the goal."""


def three_rooms(*closed: str) -> World:
    """The known ``three_rooms``, with the doorways named in ``closed`` closed."""
    world = load_world(resolve_world("three_rooms"))
    for door in closed:
        world = world.apply(WorldChange(0, "close", door))
    return world.known()


def check_plan(
    world: World, start_xy_m: FloatArray, plan: object, radius_m: float = ROBOT_RADIUS_M
) -> None:
    """A valid plan: ``(K, 2)`` float64, K >= 1, ending at the goal; every leg clear.

    Each leg is sampled every 2 mm; every sample lies outside the solids and keeps
    ``radius_m`` from them.

    Raises:
        AssertionError: naming what is wrong.
    """
    _require(isinstance(plan, np.ndarray), f"a plan is a numpy array, got {type(plan).__name__}")
    assert isinstance(plan, np.ndarray)
    _require(plan.dtype == np.float64, f"a plan is float64, got {plan.dtype}")
    _require(plan.ndim == 2 and plan.shape[1] == 2, f"a plan is (K, 2), got {plan.shape}")
    _require(len(plan) >= 1, f"{world.name}: a reachable goal has a non-empty plan")
    _require(bool(np.array_equal(plan[-1], world.goal_m)), "a plan ends exactly at the goal")
    geometry = solid_geometry(world)
    b = world.bounds
    bounds = np.array([b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m])
    for a, c in itertools.pairwise(np.vstack([start_xy_m, plan])):
        n = max(2, math.ceil(float(np.linalg.norm(c - a)) / _SAMPLE_M) + 1)
        samples = a + np.linspace(0.0, 1.0, n)[:, None] * (c - a)
        _require(not inside_solid(samples, geometry, bounds).any(), f"leg {a} -> {c} is clear")
        gap = float(clearance(samples, geometry).min())
        _require(gap >= radius_m - _TOL_M, f"leg {a} -> {c} keeps the radius (gap {gap:.4f} m)")


def check_planner(
    factory: Callable[[], Planner],
    worlds: Sequence[str] | None = None,
    random_pairs: int = 60,
    seed: int = 0,
    rooms: bool = True,
) -> None:
    """Check that the planners ``factory()`` builds honour the Planner contract.

    Args:
        factory: builds a planner for the default robot (radius 25 mm).
        worlds: shipped world names to plan in, known part and whole; default: every one.
        random_pairs: random start-goal pairs per cluttered world (seeded by ``seed``).
        rooms: also the clauses set in the paper's three rooms (replans from doorways and
            beside walls, random pairs, unreachable goals); false for a planner built for
            other worlds only (say, a grid too coarse for a 12 cm doorway).

    Raises:
        AssertionError: naming the first clause of the contract the planner breaks.
    """
    names = list(worlds) if worlds is not None else [p.stem for p in list_worlds()]
    for name in names:
        full = load_world(resolve_world(name))
        for world in (full.known(), full):
            check_plan(world, world.start.xy_m, factory().plan(world, world.start, world.goal_m))
    if not rooms:
        return
    world = three_rooms()
    for xy in REPLAN_POSES_XY_M:
        start = Pose(xy[0], xy[1], 0.0)
        check_plan(world, np.array(xy), factory().plan(world, start, world.goal_m))
    rng = np.random.default_rng(seed)
    for name in ("three_rooms_static_obstacle", "three_rooms_u_trap"):
        _check_random_pairs(factory(), load_world(resolve_world(name)), rng, random_pairs)
    for closed, goal in UNREACHABLE:
        plan = factory().plan(three_rooms(*closed), world.start, np.array(goal))
        _require(
            isinstance(plan, np.ndarray) and plan.shape == (0, 2) and plan.dtype == np.float64,
            f"an unreachable goal {goal} (closed: {', '.join(closed) or 'none'}) is the empty "
            f"(0, 2) float64 plan, got {getattr(plan, 'shape', plan)}",
        )


def _check_random_pairs(
    planner: Planner, world: World, rng: np.random.Generator, pairs: int
) -> None:
    """Plans between random free points, the obstacle known (one planner: its caches too)."""
    geometry = solid_geometry(world)
    b = world.bounds
    lo, hi = (b.x_min_m, b.y_min_m), (b.x_max_m, b.y_max_m)
    points = rng.uniform(lo, hi, (400, 2))
    inside = np.asarray(inside_solid(points, geometry, np.array([*lo, *hi])), dtype=bool)
    free = ~inside & (clearance(points, geometry) >= ROBOT_RADIUS_M)
    points = points[free][: pairs + 1]
    for start, goal in itertools.pairwise(points):
        plan = planner.plan(world, Pose(float(start[0]), float(start[1]), 0.0), goal)
        check_plan(replace(world, goal_m=goal), start, plan)


def _require(condition: bool, message: str) -> None:
    if not condition:
        raise AssertionError(f"Planner contract: {message}")
