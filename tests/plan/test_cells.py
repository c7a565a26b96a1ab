"""CellsPlanner and the shared workspace: valid plans on every world, the paper's three rooms."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import shapely
from plan_checks import (
    LOWER_GAP,
    RADIUS_M,
    UPPER_GAP,
    WEST_GAP,
    assert_valid_plan,
    crossings_y,
    three_rooms,
    within,
)

from hybridnav.errors import HybridNavError
from hybridnav.plan.cells import CellsPlanner, decomposition
from hybridnav.plan.workspace import workspace
from hybridnav.plugins import planners
from hybridnav.protocols import Planner
from hybridnav.signals import Pose
from hybridnav.world.files import load_world, resolve_world
from hybridnav.world.geometry import clearance, inside_solid, solid_geometry
from hybridnav.world.model import WorldChange

PAPER = {"checkpoint_margin_m": 0.0, "doorway_approach_m": 0.0, "portal_points": "midpoint"}
"""The planner as navigation=paper sets it."""


def test_three_rooms_plan_is_the_papers_two_doorways_and_the_goal() -> None:
    world = three_rooms()
    plan = CellsPlanner(**PAPER).plan(world, world.start, world.goal_m)
    np.testing.assert_allclose(plan, [[0.5, 0.35], [1.0, 0.13], [1.35, 0.15]], atol=0.01)
    assert within(crossings_y(world.start.xy_m, plan, 0.5), WEST_GAP)
    assert within(crossings_y(world.start.xy_m, plan, 1.0), LOWER_GAP)


def test_lower_doorway_closed_goes_through_the_upper_one() -> None:
    world = three_rooms("lower")
    plan = CellsPlanner(**PAPER).plan(world, world.start, world.goal_m)
    assert_valid_plan(world, world.start.xy_m, plan)
    # the turn to the goal is too sharp to make in the doorway with margin to spare, so the
    # doorway's far end stays a checkpoint of its own
    np.testing.assert_allclose(plan, [[0.5, 0.35], [1.04, 0.39], [1.35, 0.15]], atol=0.01)
    ys = crossings_y(world.start.xy_m, plan, 1.0)
    assert within(ys, UPPER_GAP)
    assert not any(LOWER_GAP[0] <= y <= LOWER_GAP[1] for y in ys)


def test_replan_after_the_change_from_the_middle_room() -> None:
    world = three_rooms("lower")
    start = np.array([0.8, 0.12])
    plan = CellsPlanner().plan(world, Pose(*start, 0.0), world.goal_m)
    assert_valid_plan(world, start, plan)
    assert within(crossings_y(start, plan, 1.0), UPPER_GAP)


def test_start_in_contact_still_gets_a_way_out() -> None:
    world = three_rooms()
    plan = CellsPlanner().plan(world, Pose(0.12, 0.02, 0.0), world.goal_m)
    assert len(plan) >= 1
    assert np.array_equal(plan[-1], world.goal_m)
    assert clearance(plan, solid_geometry(world)).min() >= RADIUS_M


def test_start_at_the_goal() -> None:
    world = three_rooms()
    plan = CellsPlanner().plan(world, Pose(1.35, 0.15, 0.0), world.goal_m)
    np.testing.assert_array_equal(plan, [[1.35, 0.15]])


def test_goal_in_a_narrow_spot_outside_f_is_reached() -> None:
    world = three_rooms()
    goal = np.array([1.35, 0.03])  # clearance 30 mm: beyond the radius, within the margin
    plan = CellsPlanner().plan(world, world.start, goal)
    assert np.array_equal(plan[-1], goal)
    assert_valid_plan(replace(world, goal_m=goal), world.start.xy_m, plan)


def test_cache_gives_identical_plans_from_distinct_known_worlds() -> None:
    source = load_world(resolve_world("three_rooms"))
    first, second = source.known(), source.known()
    assert first is not second
    planner = CellsPlanner()
    a = planner.plan(first, source.start, source.goal_m)
    b = planner.plan(second, source.start, source.goal_m)
    np.testing.assert_array_equal(a, b)
    assert workspace(first, RADIUS_M, 0.01) is workspace(second, RADIUS_M, 0.01)
    closed = source.apply(WorldChange(0, "close", "lower")).known()
    assert workspace(closed, RADIUS_M, 0.01) is not workspace(first, RADIUS_M, 0.01)


def test_merge_distance_zero_keeps_both_ends_of_a_doorway() -> None:
    world = three_rooms()
    plan = CellsPlanner(merge_distance_m=0.0).plan(world, world.start, world.goal_m)
    assert_valid_plan(world, world.start.xy_m, plan)
    assert len(plan) > 3


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("robot_radius_m", 0.0),
        ("robot_radius_m", -0.025),
        ("margin_m", -0.01),
        ("margin_m", True),
        ("margin_m", "wide"),
        ("merge_distance_m", -0.1),
        ("merge_distance_m", math.nan),
    ],
)
def test_bad_parameters_name_the_field(field, value) -> None:
    with pytest.raises(HybridNavError, match=rf"planner\.{field}"):
        CellsPlanner(**{field: value})


def test_registered_as_cells() -> None:
    planner = planners.create({"name": "cells", "margin_m": 0.005})
    assert isinstance(planner, CellsPlanner)
    assert isinstance(planner, Planner)
    assert planner.margin_m == 0.005


# -- the workspace and the decomposition -------------------------------------------------------


@pytest.mark.parametrize(
    "name", ["three_rooms", "three_rooms_static_obstacle", "three_rooms_u_trap"]
)
def test_free_space_keeps_the_growth_from_every_solid(name, rng) -> None:
    world = load_world(resolve_world(name))  # every obstacle, known or not
    ws = workspace(world, RADIUS_M, 0.01)
    geometry = solid_geometry(world)
    points = rng.uniform([0.0, 0.0], [1.5, 0.5], (4000, 2))
    in_free = shapely.intersects_xy(ws.free, points[:, 0], points[:, 1])
    in_reach = shapely.intersects_xy(ws.reach, points[:, 0], points[:, 1])
    assert in_free.sum() > 1000
    assert not inside_solid(points[in_reach], geometry, ws.bounds_xy).any()
    assert clearance(points[in_free], geometry).min() >= RADIUS_M + 0.01 - 1e-9
    assert clearance(points[in_reach], geometry).min() >= RADIUS_M - 1e-9
    # and the mitre corners lose little: most points with that clearance are in F
    fits = (clearance(points, geometry) >= RADIUS_M + 0.012) & ~inside_solid(
        points, geometry, ws.bounds_xy
    )
    assert in_free[fits].mean() > 0.97


@pytest.mark.parametrize(
    "name", ["three_rooms", "three_rooms_static_obstacle", "three_rooms_u_trap"]
)
def test_decomposition_tiles_free_space_with_convex_cells(name) -> None:
    ws = workspace(load_world(resolve_world(name)), RADIUS_M, 0.01)
    dec = decomposition(ws)
    areas = shapely.area(dec.cells)
    np.testing.assert_allclose(areas, shapely.area(shapely.convex_hull(dec.cells)), rtol=1e-9)
    assert areas.sum() == pytest.approx(ws.free.area, rel=1e-9)
    # every portal midpoint lies in F, on the shared side of two cells
    for xy in dec.portal_xy:
        assert shapely.intersects_xy(ws.free, *xy)
        assert shapely.intersects_xy(dec.cells, *xy).sum() == 2


def test_three_rooms_decomposition() -> None:
    dec = decomposition(workspace(three_rooms(), RADIUS_M, 0.01))
    assert len(dec.cells) == 6  # three rooms, the west passage, the lower and upper ones
    expected = [[0.46, 0.35], [0.54, 0.35], [0.96, 0.13], [1.04, 0.13], [0.96, 0.39], [1.04, 0.39]]
    got = sorted(map(tuple, dec.portal_xy.round(6)))
    np.testing.assert_allclose(got, sorted(map(tuple, expected)), atol=1e-9)


def test_with_the_defaults_each_doorway_is_crossed_on_its_normal() -> None:
    world = three_rooms("lower")
    plan = CellsPlanner().plan(world, world.start, world.goal_m)
    assert_valid_plan(world, world.start.xy_m, plan)
    np.testing.assert_allclose(
        plan, [[0.44, 0.35], [0.56, 0.35], [0.94, 0.39], [1.06, 0.39], [1.35, 0.15]], atol=0.01
    )
    ys = crossings_y(world.start.xy_m, plan, 1.0)
    assert within(ys, UPPER_GAP)
