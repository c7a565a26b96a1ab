"""Checkpoints with clearance: kept off jambs and corners, and lined up through doorways."""

from __future__ import annotations

import numpy as np
import pytest

from hybridnav.plan.cells import CellsPlanner, doorway_axes, keep_clear
from hybridnav.plan.contract import check_plan, check_planner
from hybridnav.plan.workspace import segments_visible, workspace
from hybridnav.world.files import load_world, resolve_world
from hybridnav.world.geometry import clearance

PAPER = {"checkpoint_margin_m": 0.0, "doorway_approach_m": 0.0}


def rooms():
    return load_world(resolve_world("three_rooms")).known()


def test_the_paper_settings_give_the_papers_plan() -> None:
    world = rooms()
    plan = CellsPlanner(**PAPER).plan(world, world.start, world.goal_m)
    assert np.allclose(plan, [[0.5, 0.35], [1.0, 0.13], [1.35, 0.15]])


def test_each_doorway_is_crossed_straight_on_its_normal() -> None:
    world = rooms()
    plan = CellsPlanner(checkpoint_margin_m=0.0).plan(world, world.start, world.goal_m)
    assert np.allclose(plan, [[0.44, 0.35], [0.56, 0.35], [0.94, 0.13], [1.06, 0.13], [1.35, 0.15]])
    check_plan(world, world.start.xy_m, plan)
    axes = {tuple(np.round(c, 3)): n for c, n in doorway_axes(world)}
    assert np.allclose(np.abs(axes[(0.5, 0.35)]), [1.0, 0.0])  # a doorway in a wall at x = 0.5


def test_a_checkpoint_in_a_corner_moves_off_it_and_its_legs_stay_in_free_space() -> None:
    world = rooms()
    ws = workspace(world, 0.025, 0.01)
    start = np.array([0.2, 0.2])
    corner = np.array([[0.036, 0.036], [0.2, 0.4], [0.3, 0.4]])  # 36 mm from two walls
    kept = keep_clear(corner, start, ws, 0.025 + 0.01 + 0.02)
    gaps = clearance(kept, ws.geometry)
    assert gaps[0] >= 0.055 - 1e-9
    assert np.linalg.norm(kept[0] - corner[0]) <= 0.03  # moved no farther than it needed
    assert np.array_equal(kept[1:], corner[1:])  # clear ones, and the goal, stay
    legs = np.vstack([start, kept])
    assert segments_visible(ws.free, legs[:-1], legs[1:]).all()


@pytest.mark.parametrize("kwargs", [{}, PAPER], ids=["defaults", "paper"])
def test_the_planner_contract_holds(kwargs: dict[str, float]) -> None:
    check_planner(lambda: CellsPlanner(**kwargs), worlds=["three_rooms", "three_rooms_u_trap"])
