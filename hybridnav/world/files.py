"""World files: YAML in SI units, versioned, validated into a :class:`World` (see docs/worlds.md).

Every problem with a file is a :class:`HybridNavError` of one line,
``<file>: <field path>: <what was expected, got what>``, so a user can fix it without reading
this code.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, cast

import numpy as np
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
from hybridnav.world.reader import REQUIRED, FieldReader, StrictLoader, show

SCHEMA = "hybridnav.world"
SCHEMA_VERSION = 1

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
    r.check_keys(("t_ms", "action", "doorway", "obstacle"))
    t_ms = r.integer("t_ms", expected="an integer >= 0 (milliseconds)")
    if t_ms < 0:
        raise r.error(f"expected an integer >= 0 (milliseconds), got {t_ms}", "t_ms")
    action = r.choice("action", tuple(_CHANGE_TARGET))
    key = _CHANGE_TARGET[action]
    r.check_keys(("t_ms", "action", key), f"a {action!r} change")
    target = r.string(key)
    names = doorways if key == "doorway" else obstacles
    if target not in names:
        noun = "a doorway" if key == "doorway" else "a static obstacle"
        raise r.error(f"expected the name of {noun}, got {target!r}{closest(target, names)}", key)
    return WorldChange(t_ms=t_ms, action=cast(ChangeAction, action), target=target)


def _check_unique(readers: list[FieldReader], names: list[str], seen: dict[str, str]) -> None:
    for reader, name in zip(readers, names, strict=True):
        if name in seen:
            raise reader.error(f"expected a unique name, got {name!r} again ({seen[name]})", "name")
        seen[name] = reader.path


def _solid_at(world: World, xy: FloatArray) -> str:
    """Which solid contains ``xy``, for the message."""
    for i, wall in enumerate(world.walls):
        if point_in_polygon(xy, wall.polygon_m)[0]:
            return f"walls[{i}]"
    for door in world.doorways:
        if not door.is_open and point_in_polygon(xy, door.polygon_m)[0]:
            return f"the closed doorway {door.name!r}"
    for o in world.obstacles:
        if o.present and o.shape == "circle" and np.linalg.norm(xy - o.center_m) < o.radius_m:
            return f"the obstacle {o.name!r}"
        if o.present and o.shape == "polygon" and point_in_polygon(xy, o.polygon_m)[0]:
            return f"the obstacle {o.name!r}"
    return "a solid"


def _check_free(world: World) -> None:
    """Start, goal and checkpoints must be inside the bounds and outside every solid at t = 0."""
    places = [("start.xy_m", world.start.xy_m), ("goal_m", world.goal_m)]
    places += [(f"checkpoints_m[{i}]", c) for i, c in enumerate(world.checkpoints_m)]
    geometry = solid_geometry(world)
    b = world.bounds
    for where, xy in places:
        prefix = f"{world.source}: {where}: expected a point"
        if not b.contains(xy):
            raise HybridNavError(f"{prefix} inside bounds_m, got {show(xy)}")
        if inside_solid(xy, geometry, np.array([b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m]))[0]:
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
            f"{source}: schema_version {version} is not supported "
            f"(this hybridnav reads {SCHEMA_VERSION})"
        )
    top.check_keys(_TOP_KEYS)

    r = top.child("bounds_m")
    r.check_keys(("x_min", "y_min", "x_max", "y_max"))
    x_min, y_min = r.number("x_min"), r.number("y_min")
    x_max, y_max = r.number("x_max"), r.number("y_max")
    for key, low, high in (("x_max", x_min, x_max), ("y_max", y_min, y_max)):
        if high <= low:
            raise r.error(f"expected a number > {key[0]}_min ({low!r}), got {high!r}", key)

    reflectance = top.number("ir_reflectance", 1.0, unit=True)
    walls = tuple(_wall(w, reflectance) for w in top.items("walls"))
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
        checkpoints_m=top.points("checkpoints_m", []),
        description=top.string("description", ""),
        source=source,
    )
    _check_free(world)
    return world


def load_world(path: str | Path) -> World:
    """Read and validate a world file.

    Raises:
        HybridNavError: the file is missing, unreadable, not YAML, or not a valid world.
    """
    path = Path(path)
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise HybridNavError(f"{source}: no such world file") from None
    except (OSError, UnicodeDecodeError) as err:
        reason = getattr(err, "strerror", None) or str(err)
        raise HybridNavError(f"{source}: cannot read the world file ({reason})") from None
    return world_from_text(text, source)


def world_from_text(text: str, source: str = "<memory>") -> World:
    """Parse and validate a world file's text (e.g. the copy a trajectory file keeps).

    Raises:
        HybridNavError: malformed YAML or not a valid world, naming ``source``.
    """
    try:
        data = yaml.load(
            text, Loader=StrictLoader
        )  # StrictLoader is a SafeLoader: no arbitrary objects
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "top level"
        problem = getattr(err, "problem", None) or str(err)
        raise HybridNavError(f"{source}: {where}: malformed YAML ({problem})") from None
    return world_from_dict(data, source)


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
