"""DirectPlanner: the goal alone, whatever the world (the decapitated baseline of §2.1)."""

from __future__ import annotations

import numpy as np

from hybridnav.plan.direct import DirectPlanner
from hybridnav.plugins import planners
from hybridnav.protocols import Planner
from hybridnav.signals import Pose
from hybridnav.world.files import load_world, resolve_world
from hybridnav.world.model import WorldChange


def test_plan_is_the_goal_alone() -> None:
    world = load_world(resolve_world("three_rooms")).known()
    plan = DirectPlanner().plan(world, world.start, world.goal_m)
    np.testing.assert_array_equal(plan, [[1.35, 0.15]])
    assert plan.dtype == np.float64


def test_plan_ignores_walls_and_closed_doorways() -> None:
    world = load_world(resolve_world("three_rooms"))
    for door in ("lower", "upper"):
        world = world.apply(WorldChange(0, "close", door))
    plan = DirectPlanner().plan(world.known(), Pose(0.3, 0.3, 1.0), world.goal_m)
    np.testing.assert_array_equal(plan, [[1.35, 0.15]])


def test_plan_is_a_copy_of_the_goal() -> None:
    world = load_world(resolve_world("open_field"))
    goal = np.array([0.5, 0.0])
    plan = DirectPlanner().plan(world, world.start, goal)
    plan[0, 0] = 9.0
    assert goal[0] == 0.5


def test_registered_as_direct() -> None:
    planner = planners.create({"name": "direct"})
    assert isinstance(planner, DirectPlanner)
    assert isinstance(planner, Planner)
