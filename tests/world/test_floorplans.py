"""The floor-plan generator: its rules hold for every world of the suite and of other specs.

Each property is checked on the worlds 0-199 of the shipped suite and on a few other specs
(other seeds, a single row of rooms, crowded rooms that always close a doorway), with the
repository's own geometry and planner rather than the generator's code: a rule the
generator checks wrongly fails here.
"""

from __future__ import annotations

import math
import re
from dataclasses import replace
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import shapely
import yaml
from cli_helpers import hnav

from hybridnav.errors import HybridNavError
from hybridnav.plan.cells import CellsPlanner
from hybridnav.plan.workspace import workspace
from hybridnav.resources import data_dir
from hybridnav.signals import Pose
from hybridnav.world.files import world_from_text
from hybridnav.world.floorplans import (
    CHANGE_PERIOD_MS,
    DOOR_SLACK_M,
    FloorPlanSpec,
    floor_plan,
    floor_plan_data,
    floor_plan_text,
    load_suite,
    spec_from_mapping,
    suite,
)
from hybridnav.world.geometry import clearance, inside_solid, solid_geometry
from hybridnav.world.model import World

SUITE = FloorPlanSpec()
OTHERS = (
    FloorPlanSpec(seed=1, count=15),
    FloorPlanSpec(seed=2024, count=15, rows=(1, 1), cols=(2, 4)),
    FloorPlanSpec(
        seed=7,
        count=15,
        rows=(3, 4),
        furniture_per_room=(1, 3),
        unforeseen=(2, 3),
        moving=(1, 3),
        closing_probability=1.0,
        announced_probability=0.0,
    ),
)
CASES = [(SUITE, i) for i in range(SUITE.count)]
CASES += [(spec, i) for spec in OTHERS for i in range(spec.count)]
IDS = [f"seed{spec.seed}-{i}" for spec, i in CASES]
TOL_M = 1e-9


@cache
def generated(spec: FloorPlanSpec, index: int) -> tuple[dict[str, Any], World]:
    return floor_plan_data(spec, index), floor_plan(spec, index)


def _bounds_xy(world: World) -> np.ndarray:
    b = world.bounds
    return np.array([b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m])


def _in_one_part(world: World, spec: FloorPlanSpec, points: list[Any]) -> bool:
    """Whether all points lie in one connected part of the planner's free space F."""
    free = workspace(world, spec.robot_radius_m, spec.clearance_margin_m).free
    xy = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    return any(
        shapely.contains_xy(part, xy[:, 0], xy[:, 1]).all() for part in shapely.get_parts(free)
    )


def _all_known(world: World) -> World:
    """The world with every static obstacle told to the planner."""
    return replace(world, obstacles=tuple(replace(o, known=True) for o in world.obstacles))


def _grid_lines(data: dict[str, Any]) -> tuple[list[float], list[float]]:
    """The column and row edges, from the internal walls and the bounds."""
    walls = data["walls"] + data["doorways"]
    b = data["bounds_m"]
    xs = {w["from_m"][0] for w in walls if w["from_m"][0] == w["to_m"][0]}
    ys = {w["from_m"][1] for w in walls if w["from_m"][1] == w["to_m"][1]}
    return sorted({b["x_min"], b["x_max"], *xs}), sorted({b["y_min"], b["y_max"], *ys})


def _room_of(data: dict[str, Any], xy: Any) -> tuple[int, int]:
    xs, ys = _grid_lines(data)
    return int(np.searchsorted(ys, xy[1]) - 1), int(np.searchsorted(xs, xy[0]) - 1)


def _side_points(spec: FloorPlanSpec, door: dict[str, Any]) -> list[tuple[float, float]]:
    """A point on each side of a doorway, just clear of the wall grown by radius + margin."""
    (x0, y0), (x1, y1) = door["from_m"], door["to_m"]
    length = math.hypot(x1 - x0, y1 - y0)
    nx, ny = -(y1 - y0) / length, (x1 - x0) / length
    step = spec.wall_thickness_m / 2 + spec.robot_radius_m + spec.clearance_margin_m + 0.005
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    return [(cx + nx * step, cy + ny * step), (cx - nx * step, cy - ny * step)]


def _route(data: dict[str, Any]) -> shapely.LineString:
    """The room-graph route: start, the doorway centres (the fixed checkpoints), goal."""
    return shapely.LineString([data["start"]["xy_m"], *data["checkpoints_m"], data["goal_m"]])


# -- every world keeps every rule -------------------------------------------------------------


@pytest.mark.parametrize(("spec", "index"), CASES, ids=IDS)
def test_a_world_round_trips_through_yaml(spec: FloorPlanSpec, index: int) -> None:
    data, world = generated(spec, index)
    for text in (yaml.safe_dump(data), floor_plan_text(spec, index)):
        again = world_from_text(text, "again.yaml")
        mine, theirs = solid_geometry(world), solid_geometry(again)
        np.testing.assert_array_equal(mine.segments, theirs.segments)
        np.testing.assert_array_equal(mine.circles, theirs.circles)
        assert [d.name for d in again.doorways] == [d.name for d in world.doorways]
        assert again.moving_obstacles == world.moving_obstacles
        assert again.changes == world.changes
        assert again.start == world.start
        np.testing.assert_array_equal(again.goal_m, world.goal_m)
    assert world.name == f"{spec.name}-{index:03d}"
    assert str(len(world.doorways)) in world.description


@pytest.mark.parametrize(("spec", "index"), CASES, ids=IDS)
def test_rooms_and_doorways_are_within_their_ranges(spec: FloorPlanSpec, index: int) -> None:
    data, world = generated(spec, index)
    xs, ys = _grid_lines(data)
    assert spec.cols[0] <= len(xs) - 1 <= spec.cols[1]
    assert spec.rows[0] <= len(ys) - 1 <= spec.rows[1]
    low, high = spec.room_size_m
    assert all(low - TOL_M <= size <= high + TOL_M for size in np.diff(xs))
    assert all(low - TOL_M <= size <= high + TOL_M for size in np.diff(ys))
    narrowest = 2 * (spec.robot_radius_m + spec.clearance_margin_m) + DOOR_SLACK_M
    ends = {tuple(w[key]) for w in data["walls"] for key in ("from_m", "to_m")}
    for door, entry in zip(world.doorways, data["doorways"], strict=True):
        assert spec.door_width_m[0] - TOL_M <= door.width_m <= spec.door_width_m[1] + TOL_M
        assert door.width_m >= narrowest - TOL_M
        # the doorway exactly fills a gap of a wall split around it
        assert tuple(entry["from_m"]) in ends
        assert tuple(entry["to_m"]) in ends
    # a spanning tree of the grid at least: every room has a doorway
    rooms = {_room_of(data, p) for d in data["doorways"] for p in _side_points(spec, d)}
    assert len(rooms) == (len(xs) - 1) * (len(ys) - 1)
    assert len(world.doorways) >= len(rooms) - 1


@pytest.mark.parametrize(("spec", "index"), CASES, ids=IDS)
def test_start_and_goal_are_clear_and_in_far_rooms(spec: FloorPlanSpec, index: int) -> None:
    data, world = generated(spec, index)
    geometry = solid_geometry(world)
    places = np.array([world.start.xy_m, world.goal_m])
    assert not inside_solid(places, geometry, _bounds_xy(world)).any()
    assert (clearance(places, geometry) >= spec.start_goal_clearance_m - TOL_M).all()
    start_room, goal_room = _room_of(data, world.start.xy_m), _room_of(data, world.goal_m)
    xs, ys = _grid_lines(data)
    assert start_room != goal_room
    # opposite corners of the grid
    assert {start_room[0], goal_room[0]} == {0, len(ys) - 2}
    assert {start_room[1], goal_room[1]} == {0, len(xs) - 2}
    assert -math.pi <= world.start.heading_rad < math.pi


@pytest.mark.parametrize(("spec", "index"), CASES, ids=IDS)
def test_start_goal_and_every_doorway_are_connected(spec: FloorPlanSpec, index: int) -> None:
    """With everything present, known or not: every room stays passable."""
    world = generated(spec, index)[1]
    centres = [d.center_m for d in world.doorways]
    assert _in_one_part(world, spec, [world.start.xy_m, world.goal_m, *centres])


@pytest.mark.parametrize(("spec", "index"), CASES, ids=IDS)
def test_a_closing_leaves_another_route(spec: FloorPlanSpec, index: int) -> None:
    data, world = generated(spec, index)
    route_doors = np.array(data["checkpoints_m"]).reshape(-1, 2)
    for change, entry in zip(world.changes, data["changes"], strict=True):
        assert change.action == "close"
        assert change.t_ms % CHANGE_PERIOD_MS == 0
        assert spec.closing_time_s[0] * 1000 <= change.t_ms <= spec.closing_time_s[1] * 1000
        assert isinstance(entry["announced"], bool)
        door = world.doorway(change.target)
        # on the initial route: a fixed checkpoint is its centre
        assert np.hypot(*(route_doors - door.center_m).T).min() < 1e-6
        closed = world.apply(change)
        (door_entry,) = [d for d in data["doorways"] if d["name"] == change.target]
        sides = _side_points(spec, door_entry)
        assert _in_one_part(closed, spec, [world.start.xy_m, world.goal_m, *sides])


@pytest.mark.parametrize(("spec", "index"), CASES, ids=IDS)
def test_unforeseen_obstacles_lie_on_or_near_the_route(spec: FloorPlanSpec, index: int) -> None:
    data, world = generated(spec, index)
    route = _route(data)
    unknown = [o for o in world.obstacles if not o.known]
    assert spec.unforeseen[0] <= len(unknown) <= spec.unforeseen[1]
    for obstacle in unknown:
        assert obstacle.name.startswith("unforeseen")
        xy = obstacle.center_m
        assert shapely.distance(route, shapely.Point(xy)) <= spec.unforeseen_route_offset_m + TOL_M
        for end in (world.start.xy_m, world.goal_m):
            assert math.dist(xy, end) >= spec.unforeseen_endpoint_clearance_m - TOL_M
        for door in world.doorways:
            assert math.dist(xy, door.center_m) >= spec.unforeseen_door_clearance_m - TOL_M


@pytest.mark.parametrize(("spec", "index"), CASES, ids=IDS)
def test_furniture_is_known_and_off_the_doorways(spec: FloorPlanSpec, index: int) -> None:
    data, world = generated(spec, index)
    furniture = [o for o in world.obstacles if o.known]
    assert all(o.name.startswith("furniture") for o in furniture)
    xs, ys = _grid_lines(data)
    rooms = (len(xs) - 1) * (len(ys) - 1)
    assert rooms * spec.furniture_per_room[0] <= len(furniture)
    assert len(furniture) <= rooms * spec.furniture_per_room[1]
    gaps = [shapely.LineString([d["from_m"], d["to_m"]]) for d in data["doorways"]]
    for o in furniture:
        if o.shape == "circle":
            solid, radius = shapely.Point(o.center_m), o.radius_m
        else:
            solid, radius = shapely.Polygon(o.polygon_m), 0.0
        nearest = min(shapely.distance(solid, gap) for gap in gaps) - radius
        assert nearest >= spec.furniture_door_clearance_m - TOL_M


@pytest.mark.parametrize(("spec", "index"), CASES, ids=IDS)
def test_moving_discs_never_touch_a_static_solid(spec: FloorPlanSpec, index: int) -> None:
    data, world = generated(spec, index)
    assert spec.moving[0] <= len(world.moving_obstacles) <= spec.moving[1]
    states = [world] + [world.at(change.t_ms) for change in world.changes]
    rooms = []
    for mover in world.moving_obstacles:
        path = mover.path
        t_ms = np.linspace(0.0, path.period_s * 1000.0, 721)
        xy = np.asarray(path.position_m(t_ms))
        for state in states:
            geometry = solid_geometry(state)
            assert not inside_solid(xy, geometry, _bounds_xy(state)).any()
            assert clearance(xy, geometry).min() > mover.radius_m
        for end in (world.start.xy_m, world.goal_m):
            gap = np.hypot(*(xy - end).T).min() - mover.radius_m
            assert gap >= spec.moving_endpoint_clearance_m - 1e-3  # sampled: a little slack
        inside = {_room_of(data, p) for p in xy}
        assert len(inside) == 1  # it circles inside one room
        rooms.append(inside.pop())
        assert spec.moving_radius_m[0] - TOL_M <= mover.radius_m <= spec.moving_radius_m[1] + TOL_M
        speed = path.angular_speed_rad_s * path.radius_m
        assert spec.moving_speed_mps[0] - 1e-4 <= speed <= spec.moving_speed_mps[1] + 1e-4
    assert len(set(rooms)) == len(rooms)  # one disc per room: two never collide


@pytest.mark.parametrize(("spec", "index"), [(SUITE, i) for i in range(SUITE.count)])
def test_the_cells_planner_finds_a_way_in_every_world_and_after_its_closing(
    spec: FloorPlanSpec, index: int
) -> None:
    """What the benchmarks run: a plan exists with everything known, and after the closing
    from the start and from both sides of the closed doorway."""
    data, world = generated(spec, index)
    planner = CellsPlanner(spec.robot_radius_m, spec.clearance_margin_m)
    full = _all_known(world)
    assert len(planner.plan(full.known(), world.start, world.goal_m)) > 0
    for change in world.changes:
        closed = full.apply(change).known()
        (door,) = [d for d in data["doorways"] if d["name"] == change.target]
        for xy in [world.start.xy_m, *_side_points(spec, door)]:
            assert len(planner.plan(closed, Pose(*xy, 0.0), world.goal_m)) > 0


def test_the_suite_holds_closings_moving_discs_and_both_announcements() -> None:
    worlds = [generated(SUITE, i)[1] for i in range(SUITE.count)]
    changes = [c for w in worlds for c in w.changes]
    assert len(changes) >= 50
    assert {c.announced for c in changes} == {True, False}
    assert sum(len(w.moving_obstacles) for w in worlds) >= 50
    assert len({len(w.doorways) for w in worlds}) > 3


# -- determinism --------------------------------------------------------------------------------


def test_the_same_seed_and_index_give_the_same_world_whatever_the_count() -> None:
    for index in (0, 5, 9):
        first = floor_plan_data(SUITE, index)
        assert floor_plan_data(SUITE, index) == first
        assert floor_plan_data(replace(SUITE, count=10), index) == first
    layouts = {yaml.safe_dump(floor_plan_data(SUITE, i)["walls"]) for i in range(20)}
    assert len(layouts) == 20  # every index its own floor plan, not only its own name
    other = floor_plan_data(replace(SUITE, seed=1), 0)
    assert other["walls"] != floor_plan_data(SUITE, 0)["walls"]


def test_suite_yields_count_worlds() -> None:
    worlds = list(suite(load_suite("floorplans_ci")))
    assert [w.name for w in worlds] == [f"floorplans-{i:03d}" for i in range(10)]
    assert worlds[3].source == "floorplans/3"


# -- the suite configs and bad specs ----------------------------------------------------------


def test_the_shipped_suites_state_the_specs_defaults() -> None:
    """floorplans.yaml lists every field at its default (the one place it is written);
    floorplans_ci.yaml states only what differs."""
    folder = data_dir("conf") / "suite"
    full = yaml.safe_load((folder / "floorplans.yaml").read_text())
    assert spec_from_mapping(full, "floorplans.yaml") == SUITE
    assert set(full) == set(SUITE.__dataclass_fields__)
    ci = yaml.safe_load((folder / "floorplans_ci.yaml").read_text())
    assert ci == {"count": 10}
    assert load_suite("floorplans_ci") == replace(SUITE, count=10)
    assert load_suite(str(folder / "floorplans.yaml")) == SUITE


BAD_SUITES = [
    ("door_width_m: [0.05, 0.12]", r"door_width_m: expected a low end >= 0\.08 m"),
    ("door_widht_m: [0.1, 0.12]", r"door_widht_m: unknown key \(did you mean 'door_width_m'\?\)"),
    ("rows: [3, 2]", r"rows: expected a range \[low, high\] of 2 integers .*got \[3, 2\]"),
    ("rows: [2, 2.5]", r"rows: expected a range \[low, high\] of 2 integers"),
    ("count: 0", r"count: expected an integer in \[1, 100000\], got 0"),
    ("seed: 1.5", r"seed: expected an integer in \[0, "),
    ("closing_probability: true", r"closing_probability: expected a number in \[0.0, 1.0\]"),
    ("room_size_m: [0.2, 0.3]", r"room_size_m: expected a low end >= 0\.25 m"),
    (
        "closing_time_s: [0.1, 0.5]",
        r"closing_time_s: expected a window holding a multiple of 1024 ms",
    ),
    ("start_goal_clearance_m: 0.02", r"start_goal_clearance_m: expected > robot_radius_m"),
    ("rows: [1, 1]\ncols: [1, 2]", r"rows: expected at least two rooms"),
    ("name: ''", r"name: expected a non-empty string"),
    ("- 1", r"top level: expected a mapping, got \[1\]"),
    ("", r"top level: expected a mapping, got an empty file"),
    ("count: 1\ncount: 2", r"line 2: malformed YAML \(duplicate key 'count'\)"),
]


@pytest.mark.parametrize(("text", "message"), BAD_SUITES, ids=[t for t, _ in BAD_SUITES])
def test_a_bad_suite_file_is_one_line_naming_the_field(
    tmp_path: Path, text: str, message: str
) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text + "\n")
    with pytest.raises(HybridNavError) as info:
        load_suite(str(path))
    error = str(info.value)
    assert "\n" not in error
    assert error.startswith(f"{path}: ")
    assert re.search(message, error), error


def test_a_spec_built_in_python_is_checked_alike() -> None:
    with pytest.raises(HybridNavError, match=r"^mine: door_width_m: expected a low end >= 0.08"):
        FloorPlanSpec(door_width_m=(0.06, 0.1)).check("mine")
    with pytest.raises(HybridNavError, match=r"^<spec>: furniture_per_room: expected a range"):
        floor_plan_data(FloorPlanSpec(furniture_per_room=(2, 1)), 0)


def test_an_unknown_suite_or_index_is_refused() -> None:
    with pytest.raises(
        HybridNavError, match=r"^floorplan: unknown suite \(did you mean 'floorplans'"
    ):
        load_suite("floorplan")
    outside = r"^floorplans/200: index: expected an integer in \[0, 199\]"
    with pytest.raises(HybridNavError, match=outside):
        floor_plan_data(SUITE, 200)


def test_a_spec_too_tight_to_keep_fails_after_its_attempts() -> None:
    crowded = FloorPlanSpec(
        furniture_per_room=(20, 20), furniture_size_m=(0.1, 0.1), max_attempts=3
    )
    with pytest.raises(HybridNavError, match=r"^floorplans/0: no valid floor plan in 3 attempts"):
        floor_plan_data(crowded, 0)


# -- the command ------------------------------------------------------------------------------


def test_hnav_worlds_generate_writes_files_hnav_worlds_validate_accepts(tmp_path: Path) -> None:
    done = hnav("worlds", "generate", "--suite", "floorplans_ci", "--first", "7", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    folder = Path("worlds_generated", "floorplans")
    names = [f"floorplans-{i:03d}.yaml" for i in (7, 8, 9)]
    assert done.stdout.splitlines() == [f"wrote {folder / name}" for name in names]
    assert sorted(p.name for p in (tmp_path / folder).iterdir()) == names  # no temporary files
    assert (tmp_path / folder / names[0]).read_text() == floor_plan_text(SUITE, 7)
    checked = hnav("worlds", "validate", *(str(folder / n) for n in names), cwd=tmp_path)
    assert checked.returncode == 0, checked.stderr
    assert checked.stdout.count("ok: ") == 3

    (tmp_path / "bad.yaml").write_text("door_width_m: [0.05, 0.12]\n")
    bad = hnav("worlds", "generate", "--suite", "bad.yaml", "-i", "1", "-o", "x", cwd=tmp_path)
    assert bad.returncode == 2
    assert bad.stderr.startswith("hnav: error: bad.yaml: door_width_m: expected a low end")
    assert len(bad.stderr.splitlines()) == 1
    assert not (tmp_path / "x").exists()
