"""What every checkpoint planner promises, on every shipped world (cells and grid alike)."""

from __future__ import annotations

from pathlib import Path

import pytest
from plan_checks import WORLDS, assert_valid_plan

from hybridnav.plan.cells import CellsPlanner
from hybridnav.plan.grid import GridPlanner
from hybridnav.world.files import load_world

PLANNERS = [CellsPlanner, GridPlanner]


@pytest.mark.parametrize("planner", PLANNERS, ids=["cells", "grid"])
@pytest.mark.parametrize("path", WORLDS, ids=[p.stem for p in WORLDS])
def test_valid_plan_on_every_shipped_world(planner: type, path: Path) -> None:
    world = load_world(path).known()
    plan = planner().plan(world, world.start, world.goal_m)
    assert_valid_plan(world, world.start.xy_m, plan)


@pytest.mark.parametrize("planner", PLANNERS, ids=["cells", "grid"])
@pytest.mark.parametrize("path", WORLDS, ids=[p.stem for p in WORLDS])
def test_valid_plan_when_every_obstacle_is_known(planner: type, path: Path) -> None:
    # the full world: discs and concave polygons, the decomposition's harder cases
    world = load_world(path)
    plan = planner().plan(world, world.start, world.goal_m)
    assert_valid_plan(world, world.start.xy_m, plan)
