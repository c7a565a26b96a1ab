"""Hostile and huge world files (issue 14): each is refused with one short line, fast.

An alias bomb, a file past the size limit, values of any size in a message, YAML that PyYAML
turns into a plain ``ValueError``; and the fast paths that make a large valid world load
quickly (the C loader, the plain builder, the vectorised walls and checks) give exactly what
the slow ones give.  Timings are in ``benchmarks/bench_world_load.py``; the one time bound
here is a generous guard on a subprocess.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from world_helpers import error_of

from hybridnav.errors import HybridNavError
from hybridnav.world import files, reader
from hybridnav.world.files import list_worlds, load_world, world_from_dict, world_from_text
from hybridnav.world.geometry import (
    point_in_polygon,
    polygon_edges,
    polygon_self_intersects,
    segments_intersect,
)
from hybridnav.world.reader import FieldReader

HEAD = """\
schema: hybridnav.world
schema_version: 1
bounds_m: {x_min: 0.0, y_min: 0.0, x_max: 1.0, y_max: 1.0}
start: {xy_m: [0.1, 0.1]}
"""
GOAL = "goal_m: [0.9, 0.9]\n"

LOADERS = [reader.PyStrictLoader]
if yaml.__with_libyaml__:
    LOADERS.append(reader.CStrictLoader)


@pytest.fixture(params=LOADERS, ids=lambda loader: loader.__name__)
def loader(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> type:
    """Each test that takes it runs with the C loader and with the pure-Python one."""
    monkeypatch.setattr(reader, "StrictLoader", request.param)
    loader: type = request.param
    return loader


def write(tmp_path: Path, text: str, name: str = "bad.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def billion_laughs() -> str:
    """Issue 14's bomb: nine anchors of nine aliases each, 9**9 strings once expanded."""
    parts = ["&a [x,x,x,x,x,x,x,x,x]"]
    for prev, name in zip("abcdefgh", "bcdefghi", strict=True):
        parts.append(f"&{name} [" + ",".join([f"*{prev}"] * 9) + "]")
    return HEAD + f"goal_m: [{', '.join(parts)}]\n"


# ---------------------------------------------------------------- aliases


def test_alias_bomb_is_one_line_from_hnav_within_the_guard(tmp_path: Path) -> None:
    path = write(tmp_path, billion_laughs(), "bomb.yaml")
    assert len(path.read_bytes()) < 500
    done = subprocess.run(
        [sys.executable, "-m", "hybridnav", "worlds", "validate", str(path)],
        capture_output=True,
        text=True,
        timeout=20,  # a guard only (it took minutes before); the time is in the benchmark
    )
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith(f"hnav: error: {path}: line 5: ")
    assert "more than 100000 values with its YAML aliases expanded" in lines[0]


def test_alias_bomb_is_refused_by_both_loaders(tmp_path: Path, loader: type) -> None:
    message = error_of(write(tmp_path, billion_laughs()))
    assert message == (
        f"{tmp_path / 'bad.yaml'}: line 5: this value holds more than 100000 values with its "
        "YAML aliases expanded, the most a file may hold (see Limits in docs/worlds.md)"
    )


def test_merge_key_bomb_is_refused(tmp_path: Path, loader: type) -> None:
    lines = ["  m0: &m0 {k0: 1}"]
    for i in range(1, 9):
        lines.append(f"  m{i}: &m{i} {{<<: [{', '.join([f'*m{i - 1}'] * 9)}], k{i}: 1}}")
    text = HEAD.replace("start: {xy_m: [0.1, 0.1]}\n", "start:\n  xy_m: [0.1, 0.1]\n")
    message = error_of(write(tmp_path, text + "\n".join(lines) + "\n" + GOAL))
    assert "more than 100000 values with its YAML aliases expanded" in message


def test_recursive_alias_is_refused(tmp_path: Path, loader: type) -> None:
    message = error_of(write(tmp_path, HEAD + "goal_m: &a [1, *a]\n"))
    assert message.endswith(": line 5: a YAML alias inside the value it refers to")


def test_many_aliases_within_the_bound_still_load(tmp_path: Path, loader: type) -> None:
    walls = "".join("  - *w\n" for _ in range(999))
    text = HEAD + GOAL + "walls:\n  - &w {center_m: [0.5, 0.5], size_m: [0.1, 0.1]}\n" + walls
    world = load_world(write(tmp_path, text, "good.yaml"))
    assert len(world.walls) == 1000
    np.testing.assert_array_equal(world.walls[999].polygon_m, world.walls[0].polygon_m)


def test_anchors_and_merge_keys_work_with_both_loaders(tmp_path: Path, loader: type) -> None:
    text = (
        HEAD
        + GOAL
        + (
            "walls:\n"
            "  - &thin {from_m: [0.5, 0.0], to_m: [0.5, 0.2], thickness_m: 1e-2}\n"
            "  - {<<: *thin, from_m: [0.5, 0.3], to_m: [0.5, 0.5]}\n"
        )
    )
    world = load_world(write(tmp_path, text, "good.yaml"))
    np.testing.assert_allclose(world.walls[1].polygon_m[:, 0], [0.505, 0.505, 0.495, 0.495])


@pytest.mark.parametrize("depth", [40, 2000])
def test_deep_nesting_is_refused(tmp_path: Path, loader: type, depth: int) -> None:
    message = error_of(write(tmp_path, HEAD + GOAL + f"description: {'[' * depth}{']' * depth}\n"))
    assert ": line 6: " in message
    assert "nested deeper than 32 levels" in message or "maximum nesting depth" in message


# ---------------------------------------------------------------- the size limit


def test_a_file_over_the_limit_is_refused_before_it_is_read(tmp_path: Path) -> None:
    path = tmp_path / "big.yaml"
    # not even UTF-8: reading or parsing it would fail otherwise
    path.write_bytes(b"\xff" * (files.MAX_WORLD_BYTES + 1))
    assert error_of(path) == (
        f"{path}: the world file is {files.MAX_WORLD_BYTES + 1} bytes, over the limit of "
        f"{files.MAX_WORLD_BYTES} bytes ({files.MAX_WORLD_BYTES // 1024} KiB) for a world file "
        "(see Limits in docs/worlds.md)"
    )


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="needs /dev/zero")
def test_a_device_that_never_ends_is_refused() -> None:
    assert "the world file is over the limit of" in error_of(Path("/dev/zero"))


def test_a_text_over_the_limit_is_refused() -> None:
    text = HEAD + GOAL + "#" * files.MAX_WORLD_BYTES + "\n"
    with pytest.raises(HybridNavError, match=r"^copy: the world file is \d+ bytes, over the"):
        world_from_text(text, "copy")


def big_world(limit: int) -> str:
    """A valid world of segment and box walls, as large as fits in ``limit`` bytes."""
    lines = [HEAD + GOAL + "walls:"]
    size, i = len(lines[0]) + 1, 0
    while True:
        x, y = 1.0 + (i % 100) * 0.01, 1.0 + (i // 100) * 0.01  # outside the bounds: fine
        line = (
            f"  - {{from_m: [{x:.2f}, {y:.2f}], to_m: [{x + 0.005:.3f}, {y:.2f}], thickness_m: 1e-3}}"
            if i % 2
            else f"  - {{center_m: [{x:.2f}, {y:.2f}], size_m: [0.004, 0.004], angle_rad: {i}}}"
        )
        if size + len(line) + 1 > limit:
            return "\n".join(lines) + "\n"
        lines.append(line)
        size += len(line) + 1
        i += 1


def test_a_world_at_the_limit_loads(tmp_path: Path) -> None:
    path = write(tmp_path, big_world(files.MAX_WORLD_BYTES), "big.yaml")
    assert files.MAX_WORLD_BYTES - 100 < path.stat().st_size <= files.MAX_WORLD_BYTES
    world = load_world(path)
    assert len(world.walls) > 3000


# ---------------------------------------------------------------- bounded messages

HUGE = 200_000
NAME = "n" * HUGE
DOOR = "doorways: [{name: d, from_m: [0.5, 0.0], to_m: [0.5, 0.2], thickness_m: 0.01}]\n"
MESSAGES = [
    ("huge-list", HEAD + "goal_m: [" + ", ".join(["1"] * 50_000) + "]\n", "goal_m: expected a"),
    ("huge-key", HEAD + GOAL + f"? {NAME}\n: 1\n", ": unknown key (expected one of schema"),
    (
        "huge-target",
        HEAD + GOAL + DOOR + f"changes: [{{t_ms: 1, action: close, doorway: {NAME}}}]\n",
        "changes[0].doorway: expected the name of a doorway, got 'nnnn",
    ),
    (
        "huge-names",
        HEAD + GOAL + f"obstacles: [{{name: {NAME[:100_000]}, shape: circle, center_m: [0.5, 0.5],"
        f" radius_m: 0.01}}, {{name: {NAME[:100_000]}, shape: circle, center_m: [0.6, 0.6],"
        " radius_m: 0.01}]\n",
        "obstacles[1].name: expected a unique name, got 'nnnn",
    ),
    (
        "huge-choice",
        HEAD + GOAL + "obstacles: [{shape: [" + ", ".join(["x"] * 30_000) + "]}]\n",
        "obstacles[0].shape: expected one of 'circle', 'box', 'polygon', got ['x', 'x'",
    ),
    (
        "huge-int",
        HEAD + GOAL + DOOR + "changes: [{t_ms: -" + "9" * 3000 + ", action: close, doorway: d}]\n",
        "changes[0].t_ms: expected an integer >= 0 (milliseconds), got an integer of about 3000",
    ),
    (
        "float-overflow",
        HEAD + "goal_m: [" + "9" * 400 + ", 0.5]\n",
        "goal_m: expected a point [x, y] of 2 finite numbers, got [9999",
    ),
    ("huge-alias-name", HEAD + GOAL + "name: *" + "a" * HUGE + "\n", "malformed YAML (found"),
    ("huge-tag", HEAD + GOAL + "name: !" + "t" * HUGE + " x\n", "could not determine a construc"),
    (
        "huge-duplicate",
        HEAD + GOAL + f"description:\n  ? {NAME[:100_000]}\n  : 1\n  ? {NAME[:100_000]}\n  : 2\n",
        "line 9: malformed YAML (duplicate key 'nnnn",
    ),
]


@pytest.mark.parametrize(
    ("text", "expected"), [m[1:] for m in MESSAGES], ids=[m[0] for m in MESSAGES]
)
def test_a_huge_value_in_a_message_is_cut(
    tmp_path: Path, loader: type, text: str, expected: str
) -> None:
    message = error_of(write(tmp_path, text))
    assert expected in message
    assert len(message) < len(str(tmp_path)) + 400


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        (
            list(range(1_000_000)),
            "[0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18,",
        ),
        ("x" * 1_000_000, "'xxxxxxxxxx"),
        (10**5000, "an integer of about 5000 digits"),
        (np.zeros((100_000, 2)), "[[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0],"),
        (b"a" * 1_000_000, "b'aaaa"),
        ({"k": 1}, "a mapping"),
        ([1.35], "[1.35]"),
        (np.float64(2.5), "2.5"),
        (np.array(3.0), "3.0"),
    ],
    ids=["list", "str", "int", "array", "bytes", "mapping", "short", "np-float", "0-d"],
)
def test_show_renders_at_most_80_characters(value: Any, expected: str) -> None:
    text = reader.show(value)
    assert text.startswith(expected)
    assert len(text) <= 80


def test_show_of_a_recursive_list_ends() -> None:
    value: list[Any] = [1]
    value.append(value)
    assert reader.show(value).startswith("[1, [1, [1, ")
    assert len(reader.show(value)) == 80


# ---------------------------------------------------------------- what PyYAML raises plainly


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("name: !!bool maybe\n", "line 6: malformed YAML (cannot read 'maybe' as bool"),
        ("name: 2002-13-01\n", "line 6: malformed YAML (cannot read '2002-13-01' as timestamp"),
        ("name: " + "1" * 5000 + "\n", "line 6: malformed YAML (cannot read '1111"),
        ("name: a\x00b\n", "line 6: malformed YAML (character #x0000: "),
        ("name: !!python/object/apply:os.system ['true']\n", "could not determine a constructor"),
        ("name: !!python/name:os.system\n", "could not determine a constructor"),
    ],
    ids=["bool", "date", "long-int", "nul", "python-object", "python-name"],
)
def test_yaml_value_errors_are_one_line(
    tmp_path: Path, loader: type, text: str, expected: str
) -> None:
    assert expected in error_of(write(tmp_path, HEAD + GOAL + text))


# ---------------------------------------------------------------- the C loader and fast paths


@pytest.mark.skipif(not yaml.__with_libyaml__, reason="PyYAML without libyaml")
def test_the_c_loader_is_used_when_available(monkeypatch: pytest.MonkeyPatch) -> None:
    assert issubclass(reader.StrictLoader, yaml.CSafeLoader)
    used: list[type] = []

    class Spy(reader.StrictLoader):  # type: ignore[misc,valid-type]
        def __init__(self, stream: str) -> None:
            used.append(type(self).__mro__[1])
            super().__init__(stream)

    monkeypatch.setattr(reader, "StrictLoader", Spy)
    load_world(list_worlds()[0])
    assert used == [reader.CStrictLoader]


SCALARS = """\
floats: [1e-3, 1.5e+3, -0.0, +2.5, 1_000.5, .5, .inf, -.inf, 1:30.5, 3., !!float 1]
ints: [0, 7, -7, +7, 012, 0o7, 0x1F, 0b101, 1_000, 1:30, 190, 99999999999999999999, !!int '7']
other: [yes, no, on, off, true, False, ~, null, '', "5", !!str 5, x, "1e-3"]
keys: {1: a, 1.5: b, true: c, ~: d, "s": e}
"""


@pytest.mark.parametrize("name", ["scalars", *(p.stem for p in list_worlds())])
def test_both_loaders_and_both_builders_read_the_same(loader: type, name: str) -> None:
    """The plain builder (most files) gives what PyYAML's constructor gives, and the C loader
    what the Python one gives."""
    paths = {p.stem: p for p in list_worlds()}
    text = SCALARS if name == "scalars" else paths[name].read_text(encoding="utf-8")
    builder = loader(text)
    plain, count = reader._build_plain(builder, builder.get_single_node())
    parser = loader(text)
    constructed = parser.construct_document(parser.get_single_node())
    reference = yaml.load(text, Loader=reader.PyStrictLoader)
    assert repr(plain) == repr(constructed) == repr(reference)
    assert repr(reader.load_yaml(text, "x", count)) == repr(reference)
    if name == "scalars":
        assert plain["floats"][0] == 0.001
        assert math.copysign(1.0, plain["floats"][2]) == -1.0
        assert plain["other"][-1] == "1e-3"


def test_dates_and_other_tags_go_through_the_constructor(loader: type) -> None:
    text = "when: [2002-12-14, 2001-12-14t21:59:43.10-05:00]\nset: !!set {a, b}\n"
    assert repr(reader.load_yaml(text, "x", 100)) == repr(yaml.load(text, Loader=loader))


def test_duplicate_keys_are_refused_by_both_builders(tmp_path: Path, loader: type) -> None:
    plain = HEAD + GOAL + "walls: []\nwalls: []\n"
    assert error_of(write(tmp_path, plain)).endswith(
        "line 7: malformed YAML (duplicate key 'walls')"
    )
    anchored = HEAD + "goal_m: &g [0.9, 0.9]\nx: *g\nwalls: []\nwalls: []\n"
    message = error_of(write(tmp_path, anchored))
    assert message.endswith("line 8: malformed YAML (duplicate key 'walls')")


def random_walls(rng: np.random.Generator, count: int) -> list[dict[str, Any]]:
    walls: list[dict[str, Any]] = []
    for i in range(count):
        scale = float(10.0 ** rng.integers(-4, 4))
        if i % 2:
            a = [float(rng.normal() * scale), float(rng.normal() * scale)]
            b = [float(rng.normal() * scale), int(rng.integers(-50, 50))]
            wall: dict[str, Any] = {"from_m": a, "to_m": b, "thickness_m": float(rng.random())}
        else:
            center = [float(rng.normal() * scale), int(rng.integers(-9, 9))]
            size = [float(rng.random() * scale + 1e-6), 1]
            wall = {"center_m": center, "size_m": size, "angle_rad": float(rng.normal() * 4)}
        if i % 5 == 0:
            wall["ir_reflectance"] = float(rng.uniform(0.01, 1.0))
        walls.append(wall)
    return walls


def test_the_vectorised_walls_are_the_one_wall_ones_bit_for_bit() -> None:
    walls = random_walls(np.random.default_rng(3), 4000)
    walls += [
        {"from_m": [0.0, 0.0], "to_m": [3e-12, 0.0], "thickness_m": 0.01},  # slow path, valid
        {"from_m": (0.0, 0.0), "to_m": (1, 2), "thickness_m": np.float64(0.1)},  # not YAML's
    ]
    readers = [FieldReader(w, f"walls[{i}]", "x") for i, w in enumerate(walls)]
    fast = files._walls(readers, 0.7)
    slow = [files._wall(r, 0.7) for r in readers]
    for one, other in zip(fast, slow, strict=True):
        np.testing.assert_array_equal(one.polygon_m, other.polygon_m)
        assert one.ir_reflectance == other.ir_reflectance


@pytest.mark.parametrize(
    ("bad", "expected"),
    [
        (
            {"from_m": [0.5, 0.5], "to_m": [0.5, 0.5], "thickness_m": 0.01},
            "walls[3].to_m: expected",
        ),
        ({"from_m": [0.5, 0.5], "to_m": [0.6, 0.5], "thickness_m": 0}, "walls[3].thickness_m"),
        ({"center_m": [0.5, 0.5], "size_m": [0, 1]}, "walls[3].size_m: expected a size"),
        ({"center_m": [0.5, 0.5], "size_m": [1, 1], "ir_reflectance": 2}, "walls[3].ir_reflec"),
        ({"center_m": [0.5, 0.5], "size_m": [1, 1], "angel_rad": 0}, "walls[3].angel_rad: unk"),
        ({"center_m": [0.5, True], "size_m": [1, 1]}, "walls[3].center_m: expected a point"),
    ],
)
def test_the_first_wrong_wall_is_named(bad: dict[str, Any], expected: str) -> None:
    before, after = (random_walls(np.random.default_rng(seed), 3) for seed in (1, 2))
    walls = [*before, bad, *after]
    walls[-1] = {"from_m": [0.5, 0.5], "to_m": [0.5, 0.5], "thickness_m": 0.01}  # wrong too, later
    data = {
        "schema": "hybridnav.world",
        "schema_version": 1,
        "bounds_m": {"x_min": -1e6, "y_min": -1e6, "x_max": 1e6, "y_max": 1e6},
        "walls": walls,
        "start": {"xy_m": [9e5, 9e5]},
        "goal_m": [9.1e5, 9e5],
    }
    with pytest.raises(HybridNavError) as info:
        world_from_dict(data, "w.yaml")
    assert str(info.value).startswith(f"w.yaml: {expected}")


def test_the_free_space_test_is_point_in_polygon_everywhere() -> None:
    rng = np.random.default_rng(5)
    polygons = [rng.random((int(rng.integers(3, 9)), 2)) for _ in range(300)]
    polygons += [np.round(rng.random((4, 2)) * 4) / 4 for _ in range(100)]  # edges on the grid
    points = np.vstack([rng.random((200, 2)), np.round(rng.random((200, 2)) * 4) / 4])
    inside = files._inside_polygons(points, polygons)
    for k, polygon in enumerate(polygons):
        np.testing.assert_array_equal(inside[:, k], point_in_polygon(points, polygon))


def _crossing_pair(polygon: np.ndarray) -> bool:
    """The reference: :func:`segments_intersect` on each pair of non-adjacent edges in turn."""
    edges = polygon_edges(polygon)
    n = len(edges)
    pairs = ((i, j) for i in range(n) for j in range(i + 2, n) if not (i == 0 and j == n - 1))
    return any(segments_intersect(edges[i], edges[j]) for i, j in pairs)


def test_the_crossing_test_is_the_pairwise_one() -> None:
    rng = np.random.default_rng(0)
    for trial in range(1500):
        n = int(rng.integers(3, 12))
        if trial % 3 == 0:
            polygon = rng.random((n, 2))
        elif trial % 3 == 1:  # star-shaped: mostly simple
            angle = np.sort(rng.random(n)) * 2 * np.pi
            polygon = np.stack([np.cos(angle), np.sin(angle)], 1) * rng.random((n, 1))
        else:  # collinear and repeated points
            polygon = np.round(rng.random((n, 2)) * 3) / 3
        assert polygon_self_intersects(polygon) == _crossing_pair(polygon)


def test_polygon_and_checkpoint_limits(tmp_path: Path) -> None:
    n = files.MAX_POLYGON_POINTS + 1
    ring = ", ".join(
        f"[{0.5 + 0.1 * math.cos(k / n * 6.28)}, {0.5 + 0.1 * math.sin(k / n * 6.28)}]"
        for k in range(n)
    )
    text = HEAD + GOAL + f"obstacles: [{{shape: polygon, points_m: [{ring}]}}]\n"
    assert error_of(write(tmp_path, text)).endswith(
        f"obstacles[0].points_m: expected at most {files.MAX_POLYGON_POINTS} points "
        f"(see Limits in docs/worlds.md), got {n}"
    )
    points = ", ".join(["[0.5, 0.5]"] * (files.MAX_CHECKPOINTS + 1))
    assert error_of(write(tmp_path, HEAD + GOAL + f"checkpoints_m: [{points}]\n")).endswith(
        f"checkpoints_m: expected at most {files.MAX_CHECKPOINTS} points "
        f"(see Limits in docs/worlds.md), got {files.MAX_CHECKPOINTS + 1}"
    )


def test_a_polygon_at_the_limit_is_checked_and_loads(tmp_path: Path) -> None:
    n = files.MAX_POLYGON_POINTS
    ring = ", ".join(
        f"[{0.5 + 0.1 * math.cos(k / n * 6.28)}, {0.5 + 0.1 * math.sin(k / n * 6.28)}]"
        for k in range(n)
    )
    world = load_world(
        write(
            tmp_path,
            HEAD + GOAL + f"obstacles: [{{shape: polygon, points_m: [{ring}]}}]\n",
            "ok.yaml",
        )
    )
    assert world.obstacles[0].polygon_m.shape == (n, 2)
