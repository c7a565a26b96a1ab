"""The sensed map: IR hits the planner did not know of become obstacles it plans around."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hybridnav.errors import HybridNavError
from hybridnav.plan.cells import CellsPlanner
from hybridnav.plan.contract import check_plan
from hybridnav.plan.sensed import NoSensedMap, SensedGrid, ir_points
from hybridnav.robot.ir import ir_reading
from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import Pose
from hybridnav.world.files import load_world, resolve_world
from hybridnav.world.geometry import ray_cast, solid_geometry
from hybridnav.world.model import Obstacle, World, WorldChange

ROBOT = RobotSpec(noise=False)


def readings(world: World, pose: Pose) -> np.ndarray:
    """The noise-free IR readings at ``pose`` in ``world`` (its solids as they are)."""
    origins, directions = ROBOT.ir_rays(pose.x_m, pose.y_m, pose.heading_rad)
    distances, _ = ray_cast(origins, directions, solid_geometry(world))
    return np.array(
        [ir_reading(float(d), 1.0, ROBOT.ir_range_m, ROBOT.ir_max_reading, 0.0) for d in distances]
    )


def box_world() -> tuple[World, World]:
    """The three rooms with an unforeseen box across the west room: (truth, as told)."""
    rooms = load_world(resolve_world("three_rooms"))
    box = Obstacle(
        "box",
        "polygon",
        np.array([0.25, 0.25]),
        polygon_m=np.array([[0.22, 0.05], [0.28, 0.05], [0.28, 0.45], [0.22, 0.45]]),
        known=False,
    )
    truth = replace(rooms, obstacles=(box,))
    return truth, truth.known()


def test_ir_points_invert_the_reading_model() -> None:
    truth, _ = box_world()
    pose = Pose(0.19, 0.25, 0.0)  # facing the box's west face at x = 0.22
    origins, directions = ROBOT.ir_rays(pose.x_m, pose.y_m, pose.heading_rad)
    points = ir_points(
        origins, directions, readings(truth, pose), ROBOT.ir_range_m, ROBOT.ir_max_reading
    )
    front = points[2:4]  # the two sensors looking straight ahead
    assert np.allclose(front[:, 0], 0.22, atol=1e-9)


def test_hits_on_an_unknown_box_are_marked_and_known_walls_are_not() -> None:
    truth, told = box_world()
    grid = SensedGrid()
    grid.reset(ROBOT)
    assert (
        grid.observe(told, Pose(0.19, 0.25, 0.0), readings(truth, Pose(0.19, 0.25, 0.0)), 0)
        is False
    )
    cells = np.array(grid.marked_cells(0)) * grid.resolution_m
    assert len(cells)
    assert np.all(np.abs(cells[:, 0] - 0.22) <= 0.011)
    wall = SensedGrid()
    wall.reset(ROBOT)
    beside_wall = Pose(0.46, 0.15, 0.0)  # facing the known wall at x = 0.495
    wall.observe(told, beside_wall, readings(truth, beside_wall), 0)
    assert wall.marked_cells(0) == []


def test_the_planner_routes_around_what_was_marked() -> None:
    truth, told = box_world()
    grid = SensedGrid()
    grid.reset(ROBOT)
    for y in np.arange(0.09, 0.42, 0.02):  # the robot has looked along the box's face
        pose = Pose(0.19, float(y), 0.0)
        grid.observe(told, pose, readings(truth, pose), 0)
    known = grid.known_world(told, 1000)
    assert len(known.obstacles) >= 1
    assert all(o.known for o in known.obstacles)
    start = Pose(0.12, 0.25, 0.0)
    blind = CellsPlanner().plan(told, start, told.goal_m)
    with pytest.raises(AssertionError):  # the plan made without the marks runs into the box
        check_plan(truth, start.xy_m, blind)
    seen = CellsPlanner().plan(known, start, told.goal_m)
    assert len(seen) == 0  # the box spans the room: no way round it on this side


def test_marks_are_forgotten_and_a_ray_through_them_clears_them() -> None:
    truth, told = box_world()
    grid = SensedGrid(forget_after_ms=1024)
    grid.reset(ROBOT)
    pose = Pose(0.19, 0.25, 0.0)
    grid.observe(told, pose, readings(truth, pose), 0)
    assert grid.marked_cells(1024)
    assert not grid.marked_cells(1025)
    grid.observe(told, pose, readings(truth, pose), 0)
    gone = told  # the box has moved away: the same rays now see nothing
    grid.observe(gone, pose, readings(gone, pose), 128)
    assert grid.marked_cells(128) == []


def test_a_marked_stalled_spot_is_held_and_not_cleared_by_a_glance() -> None:
    _, told = box_world()
    grid = SensedGrid(stall_hold_ms=5000)
    grid.reset(ROBOT)
    grid.mark(np.array([[0.215, 0.25]]), 0)
    pose = Pose(0.19, 0.25, 0.0)
    grid.observe(told, pose, readings(told, pose), 128)  # nothing ahead in the told world
    assert grid.marked_cells(4999)
    assert not grid.marked_cells(5001)


def test_a_hit_inside_an_open_doorway_closes_it_once() -> None:
    rooms = load_world(resolve_world("three_rooms"))
    closed = rooms.apply(WorldChange(0, "close", "lower"))
    told = rooms.known()
    grid = SensedGrid()
    grid.reset(ROBOT)
    pose = Pose(0.96, 0.13, 0.0)  # facing the lower doorway, found closed
    assert grid.observe(told, pose, readings(closed, pose), 0) is True
    assert grid.observe(told, pose, readings(closed, pose), 128) is False  # once
    known = grid.known_world(told, 128)
    assert not known.doorway("lower").is_open
    assert known.doorway("upper").is_open


def test_no_sensed_map_changes_nothing() -> None:
    _, told = box_world()
    none = NoSensedMap()
    none.reset(ROBOT)
    assert none.observe(told, Pose(0.19, 0.25, 0.0), np.full(8, 1023.0), 0) is False
    assert none.known_world(told, 0) is told


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("resolution_m", 0.0),
        ("detect_fraction", 1.0),
        ("forget_after_ms", 0),
        ("stall_hold_ms", 1.5),
    ],
)
def test_bad_parameters_name_the_field(key: str, value: float) -> None:
    with pytest.raises(HybridNavError, match=f"sensed_map.{key}"):
        SensedGrid(**{key: value})  # type: ignore[arg-type]


def test_a_doorway_found_closed_stays_closed_until_a_ray_passes_through_it() -> None:
    rooms = load_world(resolve_world("three_rooms"))
    closed = rooms.apply(WorldChange(0, "close", "lower"))
    told = rooms.known()
    grid = SensedGrid(forget_after_ms=1024)
    grid.reset(ROBOT)
    pose = Pose(0.96, 0.13, 0.0)
    assert grid.observe(told, pose, readings(closed, pose), 0)
    later = grid.known_world(told, 60_000)  # every mark forgotten: the doorway is not
    assert grid.marked_cells(60_000) == []
    assert not later.doorway("lower").is_open
    grid.observe(told, pose, readings(rooms, pose), 60_000)  # open again: the rays go through
    assert grid.known_world(told, 60_128).doorway("lower").is_open
