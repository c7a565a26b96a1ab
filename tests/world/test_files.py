"""World files: the shipped worlds load, and every kind of bad input is one clear error."""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from world_helpers import error_of

from hybridnav.errors import HybridNavError
from hybridnav.resources import data_dir
from hybridnav.world.files import list_worlds, load_world, resolve_world, world_from_dict
from hybridnav.world.geometry import signed_area

SHIPPED = ["open_field", "open_field_large", "three_rooms", "three_rooms_changing"]
SHIPPED += ["three_rooms_moving_obstacle"]
SHIPPED += ["three_rooms_static_obstacle", "three_rooms_u_trap"]
THREE_ROOMS = [name for name in SHIPPED if name.startswith("three_rooms")]
DELETE = object()


def base_world() -> dict[str, Any]:
    """A valid world using every section, which each bad case changes in one place."""
    return {
        "schema": "hybridnav.world",
        "schema_version": 1,
        "bounds_m": {"x_min": 0.0, "y_min": 0.0, "x_max": 1.5, "y_max": 0.5},
        "walls": [
            {"from_m": [0.5, 0.0], "to_m": [0.5, 0.29], "thickness_m": 0.01},
            {"from_m": [0.5, 0.41], "to_m": [0.5, 0.5], "thickness_m": 0.01, "ir_reflectance": 0.8},
            {"center_m": [1.2, 0.45], "size_m": [0.1, 0.05]},
        ],
        "doorways": [
            {"name": "west", "from_m": [0.5, 0.29], "to_m": [0.5, 0.41], "thickness_m": 0.01}
        ],
        "start": {"xy_m": [0.12, 0.12], "heading_rad": 0.0},
        "goal_m": [1.35, 0.15],
        "checkpoints_m": [[0.5, 0.35]],
        "obstacles": [
            {"name": "crate", "shape": "circle", "center_m": [0.75, 0.24], "radius_m": 0.03},
            {"name": "b1", "shape": "box", "center_m": [0.3, 0.4], "size_m": [0.05, 0.05]},
            {
                "name": "trap",
                "shape": "polygon",
                "points_m": [[1.1, 0.1], [1.2, 0.2], [1.2, 0.1]],  # clockwise on purpose
                "present": False,
            },
        ],
        "moving_obstacles": [
            {
                "name": "rover",
                "radius_m": 0.025,
                "path": {
                    "shape": "circle",
                    "center_m": [0.75, 0.25],
                    "radius_m": 0.1,
                    "angular_speed_rad_s": 0.5,
                },
            }
        ],
        "changes": [
            {"t_ms": 5000, "action": "add", "obstacle": "trap"},
            {"t_ms": 2000, "action": "close", "doorway": "west"},
        ],
    }


def edit(data: dict[str, Any], path: tuple[Any, ...], value: Any) -> dict[str, Any]:
    """A copy of ``data`` with the item at ``path`` set to ``value`` (or deleted)."""
    data = copy.deepcopy(data)
    parent = data
    for key in path[:-1]:
        parent = parent[key]
    if value is DELETE:
        del parent[path[-1]]
    else:
        parent[path[-1]] = value
    return data


def write(tmp_path: Path, data: Any, name: str = "bad.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path


# ---------------------------------------------------------------- the shipped worlds


def test_list_worlds_is_the_sorted_shipped_set() -> None:
    worlds = list_worlds()
    assert [p.stem for p in worlds] == SHIPPED
    assert worlds == sorted(worlds)


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_world_loads_by_path_and_by_name(name: str) -> None:
    path = data_dir("worlds") / f"{name}.yaml"
    assert resolve_world(name) == path
    world = load_world(resolve_world(name))
    assert world.name == name
    assert world.source == str(path)
    assert load_world(path).description == world.description != ""


@pytest.mark.parametrize("name", THREE_ROOMS)
def test_three_room_worlds_have_the_papers_doorways(name: str) -> None:
    world = load_world(resolve_world(name))
    assert [d.name for d in world.doorways] == ["west", "lower", "upper"]
    np.testing.assert_allclose(world.doorway("west").center_m, [0.5, 0.35])
    np.testing.assert_allclose(world.doorway("lower").center_m, [1.0, 0.13])
    np.testing.assert_allclose(world.doorway("upper").center_m, [1.0, 0.39])
    assert all(d.width_m == pytest.approx(0.12) and d.is_open for d in world.doorways)
    # the plan of Figs. 7-9: through the west doorway, then the lower one, then the goal
    np.testing.assert_allclose(
        world.checkpoints_m, [world.doorway("west").center_m, world.doorway("lower").center_m]
    )
    np.testing.assert_allclose(world.fixed_checkpoints()[-1], [1.35, 0.15])
    assert (world.bounds.x_max_m, world.bounds.y_max_m) == (1.5, 0.5)
    assert world.start.xy_m.tolist() == [0.12, 0.12]


def test_three_room_variants_differ_only_as_the_figures_say() -> None:
    static = load_world(resolve_world("three_rooms_static_obstacle"))
    (crate,) = static.obstacles
    assert (crate.shape, crate.radius_m, crate.known) == ("circle", 0.03, False)
    # on the straight line between the two checkpoints
    (a, b) = static.checkpoints_m
    cross = (b - a)[0] * (crate.center_m - a)[1] - (b - a)[1] * (crate.center_m - a)[0]
    assert abs(cross) / np.linalg.norm(b - a) < 1e-3
    moving = load_world(resolve_world("three_rooms_moving_obstacle"))
    (rover,) = moving.moving_obstacles
    assert (rover.radius_m, rover.known, rover.path.anticlockwise) == (0.025, False, True)
    assert rover.path.center_m == (0.75, 0.25)
    assert rover.path.radius_m == 0.1
    changing = load_world(resolve_world("three_rooms_changing"))
    assert [(c.t_ms, c.action, c.target) for c in changing.changes] == [(8192, "close", "lower")]
    assert not changing.obstacles
    assert not changing.moving_obstacles
    plain = load_world(resolve_world("three_rooms"))
    for world in (static, moving, changing):
        assert len(world.walls) == len(plain.walls) == 5
        for wall, same in zip(world.walls, plain.walls, strict=True):
            np.testing.assert_array_equal(wall.polygon_m, same.polygon_m)


def test_open_field_is_empty() -> None:
    world = load_world(resolve_world("open_field"))
    assert not world.walls
    assert not world.doorways
    assert not world.obstacles
    assert (world.bounds.x_min_m, world.bounds.x_max_m) == (-2.0, 2.0)
    assert (world.bounds.y_min_m, world.bounds.y_max_m) == (-2.0, 2.0)
    assert world.start.as_array().tolist() == [0.0, 0.0, 0.0]
    assert world.goal_m.tolist() == [0.5, 0.0]
    assert world.checkpoints_m.shape == (0, 2)


# ---------------------------------------------------------------- building from a dict


def test_world_from_dict_builds_every_section() -> None:
    world = world_from_dict(base_world(), "memory/base.yaml")
    assert world.name == "base"
    assert [w.ir_reflectance for w in world.walls] == [1.0, 0.8, 1.0]
    np.testing.assert_allclose(
        world.walls[2].polygon_m, [[1.15, 0.425], [1.25, 0.425], [1.25, 0.475], [1.15, 0.475]]
    )
    west = world.doorway("west")
    np.testing.assert_allclose(west.center_m, [0.5, 0.35])
    assert west.width_m == pytest.approx(0.12)
    crate, box, trap = world.obstacles
    assert (crate.known, crate.present) == (False, True)
    assert box.shape == "polygon"
    assert box.polygon_m.shape == (4, 2)
    assert signed_area(trap.polygon_m) > 0  # stored anticlockwise
    np.testing.assert_allclose(trap.center_m, [(1.1 + 1.2 + 1.2) / 3, (0.1 + 0.2 + 0.1) / 3])
    assert not trap.present
    (rover,) = world.moving_obstacles
    assert rover.path.anticlockwise
    assert rover.path.phase_rad == 0.0
    assert [c.t_ms for c in world.changes] == [2000, 5000]  # sorted


def test_name_and_reflectance_defaults_and_exponent_floats(tmp_path: Path) -> None:
    data = edit(base_world(), ("ir_reflectance",), 0.5)
    data["walls"][0]["thickness_m"] = "PLACEHOLDER"
    text = yaml.safe_dump(data, sort_keys=False).replace("PLACEHOLDER", "1e-2")
    path = tmp_path / "exp.yaml"
    path.write_text(text, encoding="utf-8")
    world = load_world(path)
    assert world.name == "exp"
    assert world.walls[0].ir_reflectance == 0.5
    assert world.walls[1].ir_reflectance == 0.8
    assert world.doorways[0].ir_reflectance == 0.5
    width = np.linalg.norm(world.walls[0].polygon_m[1] - world.walls[0].polygon_m[2])
    assert width == pytest.approx(0.01)


def test_resolve_world_uses_an_existing_file_as_is(tmp_path: Path) -> None:
    path = write(tmp_path, base_world(), "mine.yaml")
    assert resolve_world(str(path)) == path
    assert resolve_world("three_rooms.yaml") == data_dir("worlds") / "three_rooms.yaml"


def test_resolve_world_unknown_name_lists_shipped_worlds() -> None:
    with pytest.raises(HybridNavError) as info:
        resolve_world("three_room")
    message = str(info.value)
    assert "three_room: unknown world (did you mean 'three_rooms'?)" in message
    assert all(name in message for name in SHIPPED)


def test_resolve_world_missing_path() -> None:
    with pytest.raises(HybridNavError, match="no such world file"):
        resolve_world("some/dir/three_rooms.yaml")


# ---------------------------------------------------------------- files that cannot be read


def test_missing_file(tmp_path: Path) -> None:
    assert "no such world file" in error_of(tmp_path / "nope.yaml")


def test_unreadable_file(tmp_path: Path) -> None:
    (tmp_path / "dir.yaml").mkdir()
    assert "cannot read the world file" in error_of(tmp_path / "dir.yaml")


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("schema: hybridnav.world\nwalls: [1, 2\nstart: {\n", "line "),
        ("schema: a\n  bad: indent\n", "line 2: malformed YAML"),
        ("schema: hybridnav.world\nschema: hybridnav.world\n", "line 2: malformed YAML"),
        ("- 1\n- 2\n", "top level: expected a mapping, got [1, 2]"),
        ("", "top level: expected a mapping, got an empty file"),
        ("just a string\n", "top level: expected a mapping"),
    ],
    ids=["unclosed", "indent", "duplicate-key", "list", "empty", "scalar"],
)
def test_malformed_yaml(tmp_path: Path, text: str, expected: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text, encoding="utf-8")
    assert expected in error_of(path)


# ---------------------------------------------------------------- one bad field each

NAN, INF = math.nan, math.inf
BAD = [
    # schema and version
    ("schema", ("schema",), "hybridnav.config", "schema: expected 'hybridnav.world'"),
    ("schema-missing", ("schema",), DELETE, "schema: missing required field"),
    (
        "version-2",
        ("schema_version",),
        2,
        "schema_version 2 is not supported (this hybridnav reads 1)",
    ),
    ("version-missing", ("schema_version",), DELETE, "schema_version: missing required field"),
    ("version-string", ("schema_version",), "1", "schema_version: expected 1, got '1'"),
    # unknown keys, with the nearest valid one
    ("top-key", ("wals",), [], "wals: unknown key (did you mean 'walls'?)"),
    ("obstacle-key", ("obstacles", 0, "raduis_m"), 0.03, "obstacles[0].raduis_m: unknown key"),
    ("bounds-key", ("bounds_m", "xmax"), 1.0, "bounds_m.xmax: unknown key (did you mean 'x_max'?)"),
    ("start-key", ("start", "heading"), 0.0, "start.heading: unknown key (did you mean"),
    ("path-key", ("moving_obstacles", 0, "path", "radius"), 1, "path.radius: unknown key"),
    ("change-key", ("changes", 1, "doorwy"), "west", "changes[1].doorwy: unknown key"),
    ("wall-key", ("walls", 0, "thickness"), 0.01, "walls[0].thickness: unknown key"),
    ("shape-key", ("obstacles", 1, "radius_m"), 0.1, "obstacles[1].radius_m: not used by a box"),
    ("wall-mixed", ("walls", 0, "size_m"), [1, 1], "walls[0].size_m: not used by a segment wall"),
    # missing required fields
    ("no-bounds", ("bounds_m",), DELETE, "bounds_m: missing required field"),
    ("no-start", ("start",), DELETE, "start: missing required field"),
    ("no-xy", ("start", "xy_m"), DELETE, "start.xy_m: missing required field"),
    ("no-goal", ("goal_m",), DELETE, "goal_m: missing required field"),
    ("no-thickness", ("walls", 0, "thickness_m"), DELETE, "walls[0].thickness_m: missing"),
    ("no-door-name", ("doorways", 0, "name"), DELETE, "doorways[0].name: missing"),
    ("no-shape", ("obstacles", 0, "shape"), DELETE, "obstacles[0].shape: missing"),
    ("no-radius", ("obstacles", 0, "radius_m"), DELETE, "obstacles[0].radius_m: missing"),
    ("no-path", ("moving_obstacles", 0, "path"), DELETE, "moving_obstacles[0].path: missing"),
    ("no-t", ("changes", 0, "t_ms"), DELETE, "changes[0].t_ms: missing"),
    ("no-target", ("changes", 1, "doorway"), DELETE, "changes[1].doorway: missing"),
    ("empty-wall", ("walls", 0), {}, "walls[0]: expected a segment"),
    # wrong types
    ("str-number", ("bounds_m", "x_max"), "1.5", "bounds_m.x_max: expected a finite number, got"),
    ("short-point", ("goal_m",), [1.35], "goal_m: expected a point [x, y] of 2 finite numbers"),
    ("long-point", ("goal_m",), [1.0, 0.1, 0.0], "goal_m: expected a point"),
    ("str-point", ("start", "xy_m"), "origin", "start.xy_m: expected a point"),
    ("str-in-point", ("goal_m",), [1.0, "a"], "goal_m: expected a point"),
    ("bool-in-point", ("goal_m",), [True, 0.1], "goal_m: expected a point"),
    ("str-bool", ("obstacles", 0, "known"), "yes", "obstacles[0].known: expected true or false"),
    ("walls-mapping", ("walls",), {"a": 1}, "walls: expected a list"),
    ("wall-not-mapping", ("walls", 0), [0.5, 0.0], "walls[0]: expected a mapping"),
    ("start-list", ("start",), [0.1, 0.1], "start: expected a mapping"),
    ("bad-checkpoint", ("checkpoints_m",), [[0.5]], "checkpoints_m: expected a list of points"),
    ("name-number", ("obstacles", 0, "name"), 3, "obstacles[0].name: expected a non-empty string"),
    ("bool-number", ("obstacles", 0, "radius_m"), True, "obstacles[0].radius_m: expected a"),
    # NaN and infinity
    ("nan-goal", ("goal_m",), [NAN, 0.1], "goal_m: expected a point"),
    ("inf-thickness", ("walls", 0, "thickness_m"), INF, "walls[0].thickness_m: expected a"),
    ("nan-heading", ("start", "heading_rad"), NAN, "start.heading_rad: expected a finite"),
    ("inf-bounds", ("bounds_m", "x_max"), INF, "bounds_m.x_max: expected a finite number"),
    ("nan-phase", ("moving_obstacles", 0, "path", "phase_rad"), NAN, "path.phase_rad: expected"),
    # sizes and reflectances
    ("zero-radius", ("obstacles", 0, "radius_m"), 0.0, "obstacles[0].radius_m: expected a finite"),
    ("neg-radius", ("obstacles", 0, "radius_m"), -0.03, "obstacles[0].radius_m: expected"),
    ("zero-size", ("obstacles", 1, "size_m"), [0.05, 0.0], "obstacles[1].size_m: expected a size"),
    ("neg-wall-size", ("walls", 2, "size_m"), [-0.1, 0.05], "walls[2].size_m: expected a size"),
    ("zero-thickness", ("walls", 1, "thickness_m"), 0, "walls[1].thickness_m: expected"),
    ("door-thickness", ("doorways", 0, "thickness_m"), -0.01, "doorways[0].thickness_m"),
    ("flat-x", ("bounds_m", "x_max"), 0.0, "bounds_m.x_max: expected a number > x_min (0.0)"),
    ("flat-y", ("bounds_m", "y_max"), -1.0, "bounds_m.y_max: expected a number > y_min"),
    ("refl-zero", ("ir_reflectance",), 0.0, "ir_reflectance: expected a reflectance in (0, 1]"),
    ("refl-high", ("walls", 0, "ir_reflectance"), 1.5, "walls[0].ir_reflectance: expected a ref"),
    ("refl-obs", ("obstacles", 0, "ir_reflectance"), -1, "obstacles[0].ir_reflectance"),
    # polygons
    ("two-points", ("obstacles", 2, "points_m"), [[1.1, 0.1], [1.2, 0.2]], "at least 3 points"),
    (
        "bow-tie",
        ("obstacles", 2, "points_m"),
        [[1.1, 0.1], [1.2, 0.2], [1.2, 0.1], [1.1, 0.2]],
        "obstacles[2].points_m: expected a simple polygon",
    ),
    (
        "collinear",
        ("obstacles", 2, "points_m"),
        [[1.1, 0.1], [1.15, 0.1], [1.2, 0.1]],
        "obstacles[2].points_m: expected a polygon with an area",
    ),
    ("bad-shape", ("obstacles", 0, "shape"), "disc", "obstacles[0].shape: expected one of"),
    # places that must be free
    ("start-outside", ("start", "xy_m"), [-0.1, 0.1], "start.xy_m: expected a point inside"),
    ("goal-outside", ("goal_m",), [1.35, 0.6], "goal_m: expected a point inside bounds_m"),
    ("goal-in-wall", ("goal_m",), [0.5, 0.1], "goal_m: expected a point in free space"),
    ("goal-in-box-wall", ("goal_m",), [1.2, 0.45], "inside walls[2]"),
    ("start-in-disc", ("start", "xy_m"), [0.75, 0.25], "start.xy_m: expected a point in free"),
    ("goal-in-box", ("goal_m",), [0.3, 0.4], "inside the obstacle 'b1'"),
    ("checkpoint-out", ("checkpoints_m",), [[2.0, 0.3]], "checkpoints_m[0]: expected a point"),
    ("checkpoint-in", ("checkpoints_m",), [[0.73, 0.24]], "inside the obstacle 'crate'"),
    ("closed-door", ("doorways", 0, "open"), False, "checkpoints_m[0]: expected a point in free"),
    ("zero-wall", ("walls", 0, "to_m"), [0.5, 0.0], "walls[0].to_m: expected a point other than"),
    ("zero-door", ("doorways", 0, "to_m"), [0.5, 0.29], "doorways[0].to_m: expected a point"),
    # changes
    ("unknown-door", ("changes", 1, "doorway"), "wset", "changes[1].doorway: expected the name"),
    ("unknown-obstacle", ("changes", 0, "obstacle"), "trapp", "(did you mean 'trap'?)"),
    ("moving-target", ("changes", 0, "obstacle"), "rover", "the name of a static obstacle"),
    ("bad-action", ("changes", 0, "action"), "shut", "changes[0].action: expected one of"),
    ("float-t", ("changes", 0, "t_ms"), 5000.0, "changes[0].t_ms: expected an integer"),
    ("neg-t", ("changes", 0, "t_ms"), -8, "changes[0].t_ms: expected an integer >= 0"),
    ("bool-t", ("changes", 0, "t_ms"), True, "changes[0].t_ms: expected an integer"),
    ("wrong-target", ("changes", 1, "obstacle"), "crate", "changes[1].obstacle: not used by"),
    # moving obstacles
    ("moving-radius", ("moving_obstacles", 0, "radius_m"), 0.0, "moving_obstacles[0].radius_m"),
    ("path-radius", ("moving_obstacles", 0, "path", "radius_m"), -0.1, "path.radius_m: expected"),
    (
        "zero-speed",
        ("moving_obstacles", 0, "path", "angular_speed_rad_s"),
        0.0,
        "moving_obstacles[0].path.angular_speed_rad_s: expected a number > 0, got 0.0",
    ),
    (
        "neg-speed",
        ("moving_obstacles", 0, "path", "angular_speed_rad_s"),
        -0.5,
        "use direction: clockwise",
    ),
    ("path-shape", ("moving_obstacles", 0, "path", "shape"), "ellipse", "path.shape: expected"),
    ("direction", ("moving_obstacles", 0, "path", "direction"), "ccw", "path.direction: expected"),
]


@pytest.mark.parametrize(
    ("path", "value", "expected"), [b[1:] for b in BAD], ids=[b[0] for b in BAD]
)
def test_bad_field(tmp_path: Path, path: tuple[Any, ...], value: Any, expected: str) -> None:
    message = error_of(write(tmp_path, edit(base_world(), path, value)))
    assert expected in message


def test_duplicate_names(tmp_path: Path) -> None:
    data = base_world()
    data["doorways"].append(dict(data["doorways"][0]))
    assert "doorways[1].name: expected a unique name, got 'west' again" in error_of(
        write(tmp_path, data)
    )
    data = base_world()
    data["moving_obstacles"][0]["name"] = "crate"
    assert "moving_obstacles[0].name: expected a unique name" in error_of(write(tmp_path, data))


def test_present_polygon_obstacle_blocks_the_goal(tmp_path: Path) -> None:
    data = edit(base_world(), ("obstacles", 2, "present"), True)
    data = edit(data, ("goal_m",), [1.18, 0.12])
    assert (
        "goal_m: expected a point in free space, got [1.18, 0.12] inside the obstacle 'trap'"
        in (error_of(write(tmp_path, data)))
    )


def test_base_world_is_valid(tmp_path: Path) -> None:
    assert load_world(write(tmp_path, base_world(), "good.yaml")).name == "good"


def test_the_documented_example_loads(tmp_path: Path) -> None:
    doc = (Path(__file__).resolve().parents[2] / "docs" / "worlds.md").read_text(encoding="utf-8")
    example = doc.split("```yaml\n", 1)[1].split("```", 1)[0]
    path = tmp_path / "two_rooms.yaml"
    path.write_text(example, encoding="utf-8")
    world = load_world(path)
    assert world.name == "two_rooms"
    assert [c.t_ms for c in world.changes] == [4000, 10000]
    assert [o.shape for o in world.obstacles] == ["circle", "polygon", "polygon"]


def test_anchors_merge_keys_and_exponents(tmp_path: Path) -> None:
    text = """\
schema: hybridnav.world
schema_version: 1
bounds_m: {x_min: 0.0, y_min: 0.0, x_max: 1.0, y_max: 5e-1}
walls:
  - &thin {from_m: [0.5, 0.0], to_m: [0.5, 0.2], thickness_m: 1e-2}
  - {<<: *thin, from_m: [0.5, 0.3], to_m: [0.5, 0.5]}
start: {xy_m: [0.1, 0.1]}
goal_m: [0.9, 0.1]
"""
    path = tmp_path / "anchors.yaml"
    path.write_text(text, encoding="utf-8")
    world = load_world(path)
    assert world.bounds.y_max_m == 0.5
    np.testing.assert_allclose(world.walls[1].polygon_m[:, 0], [0.505, 0.505, 0.495, 0.495])
    assert world.start.heading_rad == 0.0
