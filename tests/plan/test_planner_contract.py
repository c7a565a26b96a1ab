"""What every checkpoint planner promises, on every shipped world (cells and grid alike)."""

from __future__ import annotations

import itertools
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from plan_checks import RADIUS_M, WORLDS, assert_valid_plan, three_rooms

from hybridnav.plan.cells import CellsPlanner
from hybridnav.plan.grid import GridPlanner
from hybridnav.signals import Pose
from hybridnav.world.files import load_world, resolve_world
from hybridnav.world.geometry import clearance, inside_solid, solid_geometry
from hybridnav.world.model import World

PLANNERS = [CellsPlanner, GridPlanner]


def _built(planner: type, world: World) -> Any:
    """The planner with its defaults, the grid coarsened to at most 1000 cells a side (it
    refuses the 100 m training field at 1 cm)."""
    if planner is GridPlanner:
        b = world.bounds
        span_m = max(b.x_max_m - b.x_min_m, b.y_max_m - b.y_min_m)
        return GridPlanner(resolution_m=max(0.01, span_m / 1000))
    return planner()


@pytest.mark.parametrize("planner", PLANNERS, ids=["cells", "grid"])
@pytest.mark.parametrize("path", WORLDS, ids=[p.stem for p in WORLDS])
def test_valid_plan_on_every_shipped_world(planner: type, path: Path) -> None:
    world = load_world(path).known()
    plan = _built(planner, world).plan(world, world.start, world.goal_m)
    assert_valid_plan(world, world.start.xy_m, plan)


@pytest.mark.parametrize("planner", PLANNERS, ids=["cells", "grid"])
@pytest.mark.parametrize("path", WORLDS, ids=[p.stem for p in WORLDS])
def test_valid_plan_when_every_obstacle_is_known(planner: type, path: Path) -> None:
    # the full world: discs and concave polygons, the decomposition's harder cases
    world = load_world(path)
    plan = _built(planner, world).plan(world, world.start, world.goal_m)
    assert_valid_plan(world, world.start.xy_m, plan)


@pytest.mark.parametrize("planner", PLANNERS, ids=["cells", "grid"])
@pytest.mark.parametrize(
    "xy",
    [
        (0.5, 0.35),  # the west doorway's centre
        (0.5, 0.32),  # in the west doorway, off centre: outside F
        (1.0, 0.10),  # in the lower doorway, off centre
        (0.12, 0.028),  # 3 mm beyond the radius from the bottom wall
        (0.028, 0.25),  # near the west edge
        (0.468, 0.2),  # near the west face of the wall at x = 0.5
        (0.6, 0.45),  # in the middle room's corner, behind the wall end
    ],
)
def test_replan_from_a_doorway_or_near_a_wall(planner: type, xy) -> None:
    world = three_rooms()
    plan = planner().plan(world, Pose(*xy, 0.0), world.goal_m)
    assert_valid_plan(world, np.array(xy), plan)


@pytest.mark.parametrize("planner", PLANNERS, ids=["cells", "grid"])
@pytest.mark.parametrize("name", ["three_rooms_static_obstacle", "three_rooms_u_trap"])
def test_random_starts_and_goals_give_valid_plans(planner: type, name, rng) -> None:
    world = load_world(resolve_world(name))  # the disc or the concave trap known
    geometry = solid_geometry(world)
    points = rng.uniform([0.0, 0.0], [1.5, 0.5], (400, 2))
    outside = ~inside_solid(points, geometry, np.array([0.0, 0.0, 1.5, 0.5]))
    points = points[outside & (clearance(points, geometry) >= RADIUS_M)][:60]
    plans = planner()
    for start, goal in itertools.pairwise(points):
        plan = plans.plan(world, Pose(*start, 0.0), goal)
        assert_valid_plan(replace(world, goal_m=goal), start, plan)


@pytest.mark.parametrize("planner", PLANNERS, ids=["cells", "grid"])
@pytest.mark.parametrize(
    ("closed", "goal"),
    [
        (("lower", "upper"), (1.35, 0.15)),  # the east room cut off
        ((), (0.5, 0.1)),  # inside the wall at x = 0.5
        ((), (1.35, 0.01)),  # closer than the radius to the bottom wall
        ((), (1.6, 0.2)),  # outside the bounds
    ],
)
def test_unreachable_goal_is_an_empty_plan(planner: type, closed, goal) -> None:
    world = three_rooms(*closed)
    plan = planner().plan(world, world.start, np.array(goal))
    assert plan.shape == (0, 2)
    assert plan.dtype == np.float64
