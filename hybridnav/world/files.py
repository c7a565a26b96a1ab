"""World files: YAML in SI units, versioned, validated into a :class:`World` (see docs/worlds.md).

Every problem with a file is a :class:`HybridNavError` of one line,
``<file>: <field path>: <what was expected, got what>``, so a user can fix it without reading
this code.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any, cast

import numpy as np
import numpy.typing as npt
import yaml

from hybridnav.errors import HybridNavError, closest
from hybridnav.resources import data_dir
from hybridnav.signals import FloatArray, Pose
from hybridnav.world.geometry import (
    box_polygon,
    inside_solid,
    point_in_polygon,
    polygon_self_intersects,
    signed_area,
    solid_geometry,
    thick_segment_polygon,
)
from hybridnav.world.model import (
    Bounds,
    ChangeAction,
    CircularPath,
    Doorway,
    MovingObstacle,
    Obstacle,
    Wall,
    World,
    WorldChange,
)
from hybridnav.world.reader import REQUIRED, FieldReader, load_yaml, show, suggest

SCHEMA = "hybridnav.world"
SCHEMA_VERSION = 1

MAX_WORLD_BYTES = 256 * 1024
"""The largest world file (or trajectory copy of one) that is read, checked before parsing: the
shipped worlds have 2 KB, 256 KiB holds about 4000 walls, and a file at the limit loads in well
under a second (``benchmarks/bench_world_load.py``)."""
MAX_WORLD_VALUES = 100_000
"""The most values (numbers, strings, lists, mappings) a world file may hold, counting each
YAML alias as a copy of its anchor's value: bounds an alias bomb as the size bounds a file."""
MAX_POLYGON_POINTS = 1000
"""The most points of a polygon obstacle: its edges are checked pairwise for crossings."""
MAX_CHECKPOINTS = 1000
"""The most fixed checkpoints: each is checked against every edge of every solid."""

_TOP_KEYS = (
    "schema", "schema_version", "name", "description", "bounds_m", "ir_reflectance", "walls",
    "doorways", "start", "goal_m", "checkpoints_m", "obstacles", "moving_obstacles", "changes",
)  # fmt: skip
_SEGMENT_KEYS = ("from_m", "to_m", "thickness_m", "ir_reflectance")
_BOX_KEYS = ("center_m", "size_m", "angle_rad", "ir_reflectance")
_OBSTACLE_KEYS = ("name", "shape", "known", "present", "ir_reflectance")
_SHAPE_KEYS = {
    "circle": ("center_m", "radius_m"),
    "box": ("center_m", "size_m", "angle_rad"),
    "polygon": ("points_m",),
}
_ALL_OBSTACLE_KEYS = tuple(
    dict.fromkeys(_OBSTACLE_KEYS + tuple(k for v in _SHAPE_KEYS.values() for k in v))
)
_PATH_KEYS = ("shape", "center_m", "radius_m", "angular_speed_rad_s", "direction", "phase_rad")
_CHANGE_TARGET = {"close": "doorway", "open": "doorway", "add": "obstacle", "remove": "obstacle"}
_TINY = 1e-12


def _segment(r: FieldReader) -> tuple[FloatArray, FloatArray, FloatArray]:
    a, b = r.point("from_m"), r.point("to_m")
    if np.linalg.norm(b - a) < _TINY:
        raise r.error(f"expected a point other than from_m, got {show(b)} (zero length)", "to_m")
    return a, b, thick_segment_polygon(a, b, r.number("thickness_m", positive=True))


def _wall(r: FieldReader, reflectance: float) -> Wall:
    r.check_keys(dict.fromkeys(_SEGMENT_KEYS + _BOX_KEYS))
    if "from_m" in r or "to_m" in r:
        r.check_keys(_SEGMENT_KEYS, "a segment wall")
        polygon = _segment(r)[2]
    elif "center_m" in r or "size_m" in r:
        r.check_keys(_BOX_KEYS, "a box wall")
        polygon = box_polygon(
            r.point("center_m"), r.point("size_m", positive=True), r.number("angle_rad", 0.0)
        )
    else:
        raise r.error("expected a segment {from_m, to_m, thickness_m} or a box {center_m, size_m}")
    return Wall(polygon, r.number("ir_reflectance", reflectance, unit=True))


_SEGMENT_SET, _BOX_SET = frozenset(_SEGMENT_KEYS), frozenset(_BOX_KEYS)
_SEGMENT_NEEDS, _BOX_NEEDS = frozenset(_SEGMENT_KEYS[:3]), frozenset(_BOX_KEYS[:2])
_BIG = 2.0**1000  # an int beyond this goes the slow way (float() of 10**400 overflows)


def _plain(value: Any) -> bool:
    """A finite int or float, of the types YAML makes (no bool, no numpy scalar)."""
    kind = type(value)
    return (kind is float and math.isfinite(value)) or (kind is int and -_BIG < value < _BIG)


def _plain_pair(value: Any) -> bool:
    return type(value) is list and len(value) == 2 and _plain(value[0]) and _plain(value[1])


def _box_polygons(center_m: FloatArray, size_m: FloatArray, angle_rad: FloatArray) -> FloatArray:
    """:func:`box_polygon` of ``N`` boxes at once, ``(N, 4, 2)``: the same arithmetic (the
    rotation is a batched matmul, which rounds as the single one does)."""
    w, h = size_m[:, 0] / 2.0, size_m[:, 1] / 2.0
    corners = np.stack([np.stack(xy, axis=1) for xy in ((-w, -h), (w, -h), (w, h), (-w, h))], 1)
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    rotation = np.stack([np.stack([c, s], axis=1), np.stack([-s, c], axis=1)], axis=1)
    return np.asarray(corners @ rotation + center_m[:, None, :], dtype=np.float64)


def _plain_wall(d: Mapping[Any, Any], reflectance: float) -> tuple[str, Any, Any, Any] | None:
    """``(form, *values)`` of a wall :func:`_wall` surely accepts as it is, else ``None``: the
    keys of one form, lists of two finite numbers, sizes > 0, a length well above zero."""
    keys = d.keys()
    if "ir_reflectance" in keys:
        own = d["ir_reflectance"]
        if not (_plain(own) and 0 < own <= 1):
            return None
    if _SEGMENT_NEEDS <= keys <= _SEGMENT_SET:
        a, b, t = d["from_m"], d["to_m"], d["thickness_m"]
        if not (_plain_pair(a) and _plain_pair(b) and _plain(t) and t > 0):
            return None
        dx, dy = float(b[0]) - float(a[0]), float(b[1]) - float(a[1])
        # far from _wall's zero length (< 1e-12); a shorter one gets its exact test and message
        return ("segment", a, b, t) if abs(dx) >= 1e-11 or abs(dy) >= 1e-11 else None
    if _BOX_NEEDS <= keys <= _BOX_SET:
        c, size, angle = d["center_m"], d["size_m"], d.get("angle_rad", 0.0)
        if _plain_pair(c) and _plain_pair(size) and size[0] > 0 and size[1] > 0 and _plain(angle):
            return ("box", c, size, angle)
    return None


def _walls(readers: list[FieldReader], reflectance: float) -> tuple[Wall, ...]:
    """Every wall, as :func:`_wall` builds it.

    A plainly valid wall (:func:`_plain_wall`) joins the others of its form in one numpy pass;
    any other goes through :func:`_wall` in file order, so an error is still the one-wall
    message of the first wrong wall.  Thousands of walls then take milliseconds, not a second.
    """
    walls: list[Wall | None] = []
    plain: dict[str, list[tuple[int, Any, Any, Any, float]]] = {"segment": [], "box": []}
    for i, r in enumerate(readers):
        found = _plain_wall(r.data, reflectance)
        if found is None:
            walls.append(_wall(r, reflectance))
            continue
        form, first, second, third = found
        plain[form].append(
            (i, first, second, third, float(r.data.get("ir_reflectance", reflectance)))
        )
        walls.append(None)
    for form, rows in plain.items():
        if not rows:
            continue
        first = np.array([row[1] for row in rows], dtype=np.float64)
        second = np.array([row[2] for row in rows], dtype=np.float64)
        third = np.array([row[3] for row in rows], dtype=np.float64)
        if form == "segment":  # thick_segment_polygon
            a, b = first, second
            length = np.linalg.norm(b - a, axis=1)
            angle = np.arctan2(b[:, 1] - a[:, 1], b[:, 0] - a[:, 0])
            polygons = _box_polygons((a + b) / 2.0, np.stack([length, third], axis=1), angle)
        else:
            polygons = _box_polygons(first, second, third)
        for row, polygon in zip(rows, polygons, strict=True):
            walls[row[0]] = Wall(polygon.copy(), row[4])
    return tuple(cast(list[Wall], walls))


def _doorway(r: FieldReader, reflectance: float) -> Doorway:
    r.check_keys(("name", "open", *_SEGMENT_KEYS))
    a, b, polygon = _segment(r)
    return Doorway(
        name=r.string("name"),
        polygon_m=polygon,
        center_m=(a + b) / 2.0,
        width_m=float(np.linalg.norm(b - a)),
        is_open=r.boolean("open", True),
        ir_reflectance=r.number("ir_reflectance", reflectance, unit=True),
    )


def _polygon(r: FieldReader) -> FloatArray:
    polygon = r.points("points_m", minimum=3)
    if len(polygon) > MAX_POLYGON_POINTS:
        raise r.error(
            f"expected at most {MAX_POLYGON_POINTS} points (see Limits in docs/worlds.md), "
            f"got {len(polygon)}",
            "points_m",
        )
    if polygon_self_intersects(polygon):
        raise r.error(f"expected a simple polygon, got {show(polygon)} (edges cross)", "points_m")
    area = signed_area(polygon)
    if abs(area) < _TINY:
        raise r.error(f"expected a polygon with an area, got {show(polygon)}", "points_m")
    return polygon if area > 0 else polygon[::-1].copy()


def _obstacle(r: FieldReader, index: int, reflectance: float) -> Obstacle:
    r.check_keys(_ALL_OBSTACLE_KEYS)
    shape = r.choice("shape", tuple(_SHAPE_KEYS))
    r.check_keys(_OBSTACLE_KEYS + _SHAPE_KEYS[shape], f"a {shape} obstacle")
    common: dict[str, Any] = {
        "name": r.string("name", f"obstacle{index}"),
        "known": r.boolean("known", False),
        "present": r.boolean("present", True),
        "ir_reflectance": r.number("ir_reflectance", reflectance, unit=True),
    }
    if shape == "circle":
        center = r.point("center_m")
        return Obstacle(
            shape="circle", center_m=center, radius_m=r.number("radius_m", positive=True), **common
        )
    if shape == "box":
        center = r.point("center_m")
        size = r.point("size_m", positive=True)
        polygon = box_polygon(center, size, r.number("angle_rad", 0.0))
    else:
        polygon = _polygon(r)
        # the area centroid, not the vertex mean, so uneven vertex spacing does not skew it
        x, y = polygon[:, 0], polygon[:, 1]
        cross = x * np.roll(y, -1) - np.roll(x, -1) * y
        center = (polygon + np.roll(polygon, -1, axis=0)).T @ cross / (6.0 * signed_area(polygon))
    return Obstacle(shape="polygon", center_m=center, polygon_m=polygon, **common)


def _moving(r: FieldReader, index: int, reflectance: float) -> MovingObstacle:
    r.check_keys(("name", "radius_m", "known", "ir_reflectance", "path"))
    p = r.child("path")
    p.check_keys(_PATH_KEYS)
    p.choice("shape", ("circle",))
    speed = p.number("angular_speed_rad_s")
    if speed <= 0:
        hint = "0 would never move" if speed == 0 else "use direction: clockwise to reverse"
        raise p.error(f"expected a number > 0, got {show(speed)} ({hint})", "angular_speed_rad_s")
    center = p.point("center_m")
    path = CircularPath(
        center_m=(float(center[0]), float(center[1])),
        radius_m=p.number("radius_m", positive=True),
        angular_speed_rad_s=speed,
        anticlockwise=p.choice("direction", ("anticlockwise", "clockwise"), "anticlockwise")
        == "anticlockwise",
        phase_rad=p.number("phase_rad", 0.0),
    )
    return MovingObstacle(
        name=r.string("name", f"moving{index}"),
        radius_m=r.number("radius_m", positive=True),
        path=path,
        known=r.boolean("known", False),
        ir_reflectance=r.number("ir_reflectance", reflectance, unit=True),
    )


def _change(r: FieldReader, doorways: list[str], obstacles: list[str]) -> WorldChange:
    r.check_keys(("t_ms", "action", "doorway", "obstacle", "announced"))
    t_ms = r.integer("t_ms", expected="an integer >= 0 (milliseconds)")
    if t_ms < 0:
        raise r.error(f"expected an integer >= 0 (milliseconds), got {show(t_ms)}", "t_ms")
    action = r.choice("action", tuple(_CHANGE_TARGET))
    key = _CHANGE_TARGET[action]
    r.check_keys(("t_ms", "action", key, "announced"), f"a {action!r} change")
    target = r.string(key)
    names = doorways if key == "doorway" else obstacles
    if target not in names:
        noun = "a doorway" if key == "doorway" else "a static obstacle"
        hint = suggest(target, names)
        raise r.error(f"expected the name of {noun}, got {show(target)}{hint}", key)
    announced = r.boolean("announced", True)
    return WorldChange(t_ms, cast(ChangeAction, action), target, announced)


def _checkpoints(top: FieldReader) -> FloatArray:
    checkpoints = top.points("checkpoints_m", [])
    if len(checkpoints) > MAX_CHECKPOINTS:
        raise top.error(
            f"expected at most {MAX_CHECKPOINTS} points (see Limits in docs/worlds.md), "
            f"got {len(checkpoints)}",
            "checkpoints_m",
        )
    return checkpoints


def _check_unique(readers: list[FieldReader], names: list[str], seen: dict[str, str]) -> None:
    for reader, name in zip(readers, names, strict=True):
        if name in seen:
            message = f"expected a unique name, got {show(name)} again ({seen[name]})"
            raise reader.error(message, "name")
        seen[name] = reader.path


def _inside_polygons(points_m: FloatArray, polygons: list[FloatArray]) -> npt.NDArray[np.bool_]:
    """:func:`point_in_polygon` of every point ``(P, 2)`` in every polygon at once: ``(P, K)``.

    The same even-odd test with the same arithmetic, edge by edge, so the same answers; but one
    pass over all the edges instead of a numpy call per polygon (a world of 3000 walls).
    """
    points = np.asarray(points_m, dtype=np.float64).reshape(-1, 2)
    if not polygons:
        return np.zeros((len(points), 0), dtype=bool)
    a = np.concatenate(polygons).astype(np.float64, copy=False)
    counts = np.array([len(p) for p in polygons])
    starts = np.cumsum(counts) - counts
    after = np.arange(1, len(a) + 1)
    after[starts + counts - 1] = starts  # each polygon's last vertex joins its first
    b = a[after]
    dy = np.where(np.abs(b[:, 1] - a[:, 1]) < _TINY, _TINY, b[:, 1] - a[:, 1])
    inside = np.empty((len(points), len(polygons)), dtype=bool)
    rows = max(1, 1_000_000 // len(a))  # points per pass, to bound the (rows, edges) arrays
    for first in range(0, len(points), rows):
        p = points[first : first + rows, None, :]
        straddles = (a[:, 1] > p[..., 1]) != (b[:, 1] > p[..., 1])
        x_cross = a[:, 0] + (p[..., 1] - a[:, 1]) * (b[:, 0] - a[:, 0]) / dy
        crossings = np.add.reduceat(straddles & (p[..., 0] < x_cross), starts, axis=1, dtype=int)
        inside[first : first + rows] = crossings % 2 == 1
    return inside


def _solid_at(world: World, xy: FloatArray) -> str:
    """Which solid contains ``xy``, for the message."""
    walls = _inside_polygons(xy, [w.polygon_m for w in world.walls])[0]
    if walls.any():
        return f"walls[{int(np.argmax(walls))}]"
    closed = [door for door in world.doorways if not door.is_open]
    doors = _inside_polygons(xy, [door.polygon_m for door in closed])[0]
    if doors.any():
        return f"the closed doorway {show(closed[int(np.argmax(doors))].name)}"
    for o in world.obstacles:
        if o.present and o.shape == "circle" and np.linalg.norm(xy - o.center_m) < o.radius_m:
            return f"the obstacle {show(o.name)}"
        if o.present and o.shape == "polygon" and point_in_polygon(xy, o.polygon_m)[0]:
            return f"the obstacle {show(o.name)}"
    return "a solid"


def _check_free(world: World) -> None:
    """Start, goal and checkpoints must be inside the bounds and outside every solid at t = 0."""
    places = [("start.xy_m", world.start.xy_m), ("goal_m", world.goal_m)]
    places += [(f"checkpoints_m[{i}]", c) for i, c in enumerate(world.checkpoints_m)]
    b = world.bounds
    points = np.array([xy for _, xy in places], dtype=np.float64)
    # inside_solid tests the bounds and the discs; every polygon is tested in one pass
    others = solid_geometry(replace(world, walls=()))
    bounds_xy = np.array([b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m])
    blocked = np.asarray(inside_solid(points, replace(others, polygons=()), bounds_xy), dtype=bool)
    polygons = [w.polygon_m for w in world.walls] + list(others.polygons)
    blocked |= _inside_polygons(points, polygons).any(axis=1)
    for (where, xy), is_blocked in zip(places, blocked, strict=True):
        prefix = f"{world.source}: {where}: expected a point"
        if not b.contains(xy):
            raise HybridNavError(f"{prefix} inside bounds_m, got {show(xy)}")
        if is_blocked:
            raise HybridNavError(
                f"{prefix} in free space, got {show(xy)} inside {_solid_at(world, xy)}"
            )


def world_from_dict(data: Mapping[str, Any], source: str = "<memory>") -> World:
    """Validate a parsed world file and build the :class:`World`.

    Args:
        data: the file's top-level mapping.
        source: the file name, for error messages; its stem is the default world name.

    Returns:
        The world, with changes sorted by time.

    Raises:
        HybridNavError: anything wrong with ``data``, naming ``source`` and the field.
    """
    if data is None:
        raise HybridNavError(f"{source}: top level: expected a mapping, got an empty file")
    top = FieldReader(data, "", source)
    top._get("schema", REQUIRED, repr(SCHEMA), lambda v: v == SCHEMA)
    version = top.integer("schema_version", expected=str(SCHEMA_VERSION))
    if version != SCHEMA_VERSION:
        raise HybridNavError(
            f"{source}: schema_version {show(version)} is not supported "
            f"(this hybridnav reads {SCHEMA_VERSION})"
        )
    top.check_keys(_TOP_KEYS)

    r = top.child("bounds_m")
    r.check_keys(("x_min", "y_min", "x_max", "y_max"))
    x_min, y_min = r.number("x_min"), r.number("y_min")
    x_max, y_max = r.number("x_max"), r.number("y_max")
    for key, low, high in (("x_max", x_min, x_max), ("y_max", y_min, y_max)):
        if high <= low:
            raise r.error(f"expected a number > {key[0]}_min ({show(low)}), got {show(high)}", key)

    reflectance = top.number("ir_reflectance", 1.0, unit=True)
    walls = _walls(top.items("walls"), reflectance)
    door_readers = top.items("doorways")
    doorways = [_doorway(d, reflectance) for d in door_readers]
    _check_unique(door_readers, [d.name for d in doorways], {})
    obstacle_readers = top.items("obstacles")
    obstacles = [_obstacle(o, i, reflectance) for i, o in enumerate(obstacle_readers)]
    moving_readers = top.items("moving_obstacles")
    moving = [_moving(m, i, reflectance) for i, m in enumerate(moving_readers)]
    # one namespace for both kinds, so a change or a log line names exactly one obstacle
    _check_unique(
        obstacle_readers + moving_readers,
        [o.name for o in obstacles] + [m.name for m in moving],
        {},
    )
    door_names, obstacle_names = [d.name for d in doorways], [o.name for o in obstacles]
    changes = [_change(c, door_names, obstacle_names) for c in top.items("changes")]

    start = top.child("start")
    start.check_keys(("xy_m", "heading_rad"))
    xy = start.point("xy_m")
    world = World(
        name=top.string("name", Path(source).stem),
        bounds=Bounds(x_min, y_min, x_max, y_max),
        start=Pose(float(xy[0]), float(xy[1]), start.number("heading_rad", 0.0)),
        goal_m=top.point("goal_m"),
        walls=walls,
        doorways=tuple(doorways),
        obstacles=tuple(obstacles),
        moving_obstacles=tuple(moving),
        changes=tuple(sorted(changes, key=lambda c: c.t_ms)),
        checkpoints_m=_checkpoints(top),
        description=top.string("description", ""),
        source=source,
    )
    _check_free(world)
    return world


def load_world(path: str | Path) -> World:
    """Read and validate a world file.

    Raises:
        HybridNavError: the file is missing, unreadable, larger than :data:`MAX_WORLD_BYTES`,
            not YAML, or not a valid world.
    """
    path = Path(path)
    source = str(path)
    try:
        size = path.stat().st_size
        if size > MAX_WORLD_BYTES:  # refused before a byte of it is read
            raise _too_big(source, size)
        with path.open("rb") as file:
            # at most one byte past the limit: a file growing meanwhile, or a device, stops there
            raw = file.read(MAX_WORLD_BYTES + 1)
        if len(raw) > MAX_WORLD_BYTES:
            raise _too_big(source, None)
        text = raw.decode("utf-8")
    except FileNotFoundError:
        raise HybridNavError(f"{source}: no such world file") from None
    except (OSError, UnicodeDecodeError) as err:
        reason = getattr(err, "strerror", None) or str(err)
        raise HybridNavError(f"{source}: cannot read the world file ({reason})") from None
    return world_from_text(text, source)


def _too_big(source: str, size: int | None) -> HybridNavError:
    what = f"is {size} bytes, over" if size is not None else "is over"
    return HybridNavError(
        f"{source}: the world file {what} the limit of {MAX_WORLD_BYTES} bytes "
        f"({MAX_WORLD_BYTES // 1024} KiB) for a world file (see Limits in docs/worlds.md)"
    )


def world_from_text(text: str, source: str = "<memory>") -> World:
    """Parse and validate a world file's text (e.g. the copy a trajectory file keeps).

    The same limits as a file's apply: at most :data:`MAX_WORLD_BYTES` bytes (as UTF-8) and
    :data:`MAX_WORLD_VALUES` values with YAML aliases expanded.

    Raises:
        HybridNavError: too large, malformed YAML or not a valid world, naming ``source``.
    """
    if len(text) > MAX_WORLD_BYTES // 4:  # 4 bytes at most per character: no need to encode
        size = len(text.encode("utf-8", "surrogatepass"))
        if size > MAX_WORLD_BYTES:
            raise _too_big(source, size)
    return world_from_dict(load_yaml(text, source, MAX_WORLD_VALUES), source)


def list_worlds() -> list[Path]:
    """The shipped world files, sorted."""
    return sorted(data_dir("worlds").glob("*.yaml"))


def resolve_world(name_or_path: str) -> Path:
    """The world file meant by a shipped world's name (``three_rooms``) or a path.

    An existing file is used as is; otherwise a bare name (optionally with ``.yaml``) is looked
    up among the shipped worlds.

    Raises:
        HybridNavError: neither a file nor a shipped world; the message lists the shipped ones.
    """
    given = Path(name_or_path)
    if given.is_file():
        return given
    shipped = {p.stem: p for p in list_worlds()}
    is_bare = given.parent == Path(".") and not name_or_path.startswith(".")
    stem = given.stem if given.suffix in (".yaml", ".yml") else given.name
    if is_bare and stem in shipped:
        return shipped[stem]
    what = "unknown world" if is_bare else "no such world file"
    raise HybridNavError(
        f"{name_or_path}: {what}{closest(stem, shipped)}; shipped worlds: {', '.join(shipped)}"
    )


def with_start_goal(
    world: World, start: Pose | None = None, goal_m: FloatArray | None = None
) -> World:
    """``world`` with another start pose or goal (``start=``/``goal_m=`` of ``hnav run``/``plan``).

    Checked as a world file's are: inside the bounds and outside every solid at t = 0.

    Raises:
        HybridNavError: a place outside the bounds or inside a solid, naming the override.
    """
    if start is None and goal_m is None:
        return world
    moved = replace(
        world,
        start=world.start if start is None else start,
        goal_m=world.goal_m if goal_m is None else np.asarray(goal_m, dtype=np.float64),
    )
    try:
        _check_free(
            replace(moved, source=f"override of {world.source}", checkpoints_m=np.zeros((0, 2)))
        )
    except HybridNavError as err:
        raise HybridNavError(str(err).replace("start.xy_m:", "start:")) from None
    return moved


def world_text(world: World, moved: bool) -> str:
    """The YAML of ``world``'s file, with the start and goal it has now (for a trajectory's copy).

    The file's own text, comments and all; with ``moved`` (the start or goal was set from the
    command line, :func:`with_start_goal`) those two fields are rewritten, so the copy
    rebuilds the world the robot was in.
    """
    source = Path(world.source)
    if not source.is_file():
        return ""
    text = source.read_text(encoding="utf-8")
    if not moved:
        return text
    data = dict(load_yaml(text, world.source, MAX_WORLD_VALUES))  # reads 1e-3 as a number
    heading = {"heading_rad": world.start.heading_rad} if world.start.heading_rad else {}
    data["start"] = {"xy_m": [world.start.x_m, world.start.y_m], **heading}
    data["goal_m"] = [float(v) for v in world.goal_m]
    return yaml.safe_dump(data, sort_keys=False)
