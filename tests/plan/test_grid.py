"""GridPlanner and the shortest-path metric: valid plans on every world, compiled = Python."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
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
from hybridnav.plan.grid import (
    GridPlanner,
    _compiled,
    astar_parents,
    greedy_sight,
    grid_map,
    shortest_path_length_m,
    trace_path,
)
from hybridnav.plugins import planners
from hybridnav.protocols import Planner
from hybridnav.world.files import load_world, resolve_world
from hybridnav.world.geometry import clearance, inside_solid, solid_geometry
from hybridnav.world.model import WorldChange


@pytest.fixture(scope="module", autouse=True)
def _compile() -> None:
    """Compile (or load) the kernels once, outside every test's own time."""
    world = load_world(resolve_world("three_rooms"))
    GridPlanner().plan(world, world.start, world.goal_m)


def test_three_rooms_plan_goes_through_the_doorways() -> None:
    world = three_rooms()
    plan = GridPlanner().plan(world, world.start, world.goal_m)
    assert within(crossings_y(world.start.xy_m, plan, 0.5), WEST_GAP)
    assert within(crossings_y(world.start.xy_m, plan, 1.0), LOWER_GAP)
    assert len(plan) <= 5  # turning points only, not a cell per centimetre


def test_lower_doorway_closed_goes_through_the_upper_one() -> None:
    world = three_rooms("lower")
    plan = GridPlanner().plan(world, world.start, world.goal_m)
    assert_valid_plan(world, world.start.xy_m, plan)
    ys = crossings_y(world.start.xy_m, plan, 1.0)
    assert within(ys, UPPER_GAP)
    assert not any(LOWER_GAP[0] <= y <= LOWER_GAP[1] for y in ys)


def test_goal_in_a_narrow_spot_off_the_free_cells_is_reached() -> None:
    world = three_rooms()
    goal = np.array([1.35, 0.03])
    plan = GridPlanner().plan(world, world.start, goal)
    assert_valid_plan(replace(world, goal_m=goal), world.start.xy_m, plan)


def test_cache_gives_identical_plans_from_distinct_known_worlds() -> None:
    source = load_world(resolve_world("three_rooms"))
    first, second = source.known(), source.known()
    planner = GridPlanner()
    a = planner.plan(first, source.start, source.goal_m)
    b = planner.plan(second, source.start, source.goal_m)
    np.testing.assert_array_equal(a, b)
    assert grid_map(first, 0.01) is grid_map(second, 0.01)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("robot_radius_m", 0.0),
        ("margin_m", -0.01),
        ("margin_m", None),
        ("resolution_m", 0.0),
        ("resolution_m", -0.01),
        ("resolution_m", math.inf),
    ],
)
def test_bad_parameters_name_the_field(field, value) -> None:
    with pytest.raises(HybridNavError, match=rf"planner\.{field}"):
        GridPlanner(**{field: value})


def test_too_fine_a_grid_is_a_user_error() -> None:
    world = load_world(resolve_world("open_field"))
    with pytest.raises(HybridNavError, match=r"planner\.resolution_m: .* cells"):
        GridPlanner(resolution_m=1e-4).plan(world, world.start, world.goal_m)


def test_registered_as_grid() -> None:
    planner = planners.create({"name": "grid", "resolution_m": 0.02})
    assert isinstance(planner, GridPlanner)
    assert isinstance(planner, Planner)


# -- the grid, its kernels, and the metric ------------------------------------------------------


def test_free_cells_keep_the_growth() -> None:
    world = three_rooms()
    grid = grid_map(world, 0.01)
    assert grid.clearance_m.shape == (50, 150)
    free = grid.free(RADIUS_M + 0.01)
    centres = grid.centres_m(np.argwhere(free))
    geometry = solid_geometry(world)
    assert clearance(centres, geometry).min() >= RADIUS_M + 0.01
    assert not inside_solid(centres, geometry, np.array([0.0, 0.0, 1.5, 0.5])).any()
    # the west doorway's gap, 0.12 m less twice 0.035 m, leaves 5 free cells across
    assert free[:, 50].sum() == 5


def test_compiled_kernels_match_the_python_ones(rng) -> None:
    free = rng.random((30, 40)) > 0.3
    free[2, 3] = free[27, 35] = True
    astar, trace, greedy = _compiled()
    expected = trace_path(astar_parents(free, (2, 3), (27, 35)), 27 * 40 + 35, 40)
    got = trace(astar(free, (2, 3), (27, 35)), 27 * 40 + 35, 40)
    np.testing.assert_array_equal(got, expected)
    if len(expected):
        origin, points = np.zeros(2), (expected[:, ::-1] + 0.5) * 0.01
        none = np.zeros(len(points), dtype=bool)
        args = (free, origin, 0.01, points, none, False, none, False)
        np.testing.assert_array_equal(greedy(*args), greedy_sight(*args))


def test_astar_finds_the_octile_shortest_path() -> None:
    free = np.ones((10, 10), dtype=bool)
    free[1:10, 5] = False  # a wall with a gap at the top row
    path = trace_path(astar_parents(free, (9, 0), (9, 9)), 9 * 10 + 9, 10)
    steps = np.abs(np.diff(path, axis=0)).sum(axis=1)
    cost = np.where(steps == 2, math.sqrt(2.0), 1.0).sum()
    # up to (0, 4): 4 diagonals + 5 straight; across (0, 5); down from (0, 6): 3 + 6
    assert cost == pytest.approx(7 * math.sqrt(2.0) + 13)
    assert all(free[r, c] for r, c in path)
    assert trace_path(astar_parents(free & False, (9, 0), (9, 9)), 99, 10).shape == (0, 2)


def test_shortest_path_length_in_the_open_is_the_distance() -> None:
    world = load_world(resolve_world("open_field"))
    length = shortest_path_length_m(world, world.start.xy_m, world.goal_m, RADIUS_M)
    assert length == pytest.approx(0.5, abs=1e-9)


def test_shortest_path_length_through_the_three_rooms() -> None:
    world = load_world(resolve_world("three_rooms"))
    length = shortest_path_length_m(world, world.start.xy_m, world.goal_m, RADIUS_M)
    # the taut string around the doorway corners, each grown by the radius (by hand)
    corners = np.array([[0.12, 0.12], [0.47, 0.315], [0.53, 0.315], [0.97, 0.165], [1.35, 0.15]])
    taut = float(np.sum(np.linalg.norm(np.diff(corners, axis=0), axis=1)))
    assert length == pytest.approx(taut, abs=0.005)


def test_shortest_path_length_counts_unknown_obstacles() -> None:
    open_rooms = load_world(resolve_world("three_rooms"))
    trap = load_world(resolve_world("three_rooms_u_trap"))
    base = shortest_path_length_m(open_rooms, open_rooms.start.xy_m, open_rooms.goal_m, RADIUS_M)
    longer = shortest_path_length_m(trap, trap.start.xy_m, trap.goal_m, RADIUS_M)
    assert longer > base + 0.01
    assert shortest_path_length_m(trap.known(), trap.start.xy_m, trap.goal_m, RADIUS_M) == (
        pytest.approx(base)
    )


def test_shortest_path_length_is_inf_without_a_path() -> None:
    world = load_world(resolve_world("three_rooms"))
    for door in ("lower", "upper"):
        world = world.apply(WorldChange(0, "close", door))
    assert shortest_path_length_m(world, world.start.xy_m, world.goal_m, RADIUS_M) == math.inf
