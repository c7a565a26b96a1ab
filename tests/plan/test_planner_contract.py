"""The Planner contract (hybridnav.plan.contract): both planners pass it, broken ones do not."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from hybridnav.plan.cells import CellsPlanner
from hybridnav.plan.contract import check_planner
from hybridnav.plan.grid import GridPlanner
from hybridnav.world.files import list_worlds


def _grid() -> GridPlanner:
    return GridPlanner()


@pytest.mark.parametrize("factory", [CellsPlanner, _grid], ids=["cells", "grid"])
def test_the_planners_pass_the_contract_on_the_rooms(factory: Any) -> None:
    rooms = [p.stem for p in list_worlds() if p.stem.startswith("three_rooms")]
    check_planner(factory, worlds=rooms)


@pytest.mark.parametrize(
    "factory",
    [CellsPlanner, lambda: GridPlanner(resolution_m=0.1)],  # 1000 cells a side at most
    ids=["cells", "grid at 10 cm"],
)
def test_the_planners_plan_in_the_open_fields(factory: Any) -> None:
    """The 100 m field at 1 cm would be 10^8 cells, which the grid refuses: it plans coarser."""
    check_planner(factory, worlds=["open_field", "open_field_large"], rooms=False)


class _StraightToGoal:
    """Ignores the walls."""

    def plan(self, world: Any, start: Any, goal_xy_m: Any) -> np.ndarray:
        return np.asarray(goal_xy_m, dtype=np.float64).reshape(1, 2)


class _NeverUnreachable(CellsPlanner):
    """Plans as cells does, but returns the goal where cells finds no way."""

    def plan(self, world: Any, start: Any, goal_xy_m: Any) -> np.ndarray:
        found = super().plan(world, start, goal_xy_m)
        return found if len(found) else np.asarray(goal_xy_m, dtype=np.float64).reshape(1, 2)


class _Float32(CellsPlanner):
    def plan(self, world: Any, start: Any, goal_xy_m: Any) -> np.ndarray:
        return super().plan(world, start, goal_xy_m).astype(np.float32)


@pytest.mark.parametrize(
    ("broken", "clause"),
    [
        (_StraightToGoal, "keeps the radius|is clear"),
        (_NeverUnreachable, "an unreachable goal"),
        (_Float32, "a plan is float64"),
    ],
    ids=["through walls", "no empty plan", "float32"],
)
def test_a_broken_planner_is_caught_naming_the_clause(broken: Any, clause: str) -> None:
    with pytest.raises(AssertionError, match=f"Planner contract: .*({clause})"):
        check_planner(broken, worlds=["three_rooms"], random_pairs=5)
