"""Seeded floor plans: suites of N x M-room worlds for benchmarks (``hnav worlds generate``).

World ``index`` of a suite is drawn from ``np.random.default_rng([seed, index])`` alone, so it
is the same whatever ``count`` is, and a suite of 200 worlds is a config (``conf/suite/``),
not 200 committed files.  The rules every generated world keeps (:class:`FloorPlanSpec`
names the distances):

* a grid of rooms, a column sharing a width and a row a height; doorways on a random
  spanning tree of the grid plus extra ones (loops), each wider than the robot's diameter
  plus both margins and away from the room corners; walls split around each doorway gap;
* start and goal in opposite corner rooms, clear of every solid; the fixed checkpoints are
  the doorway centres of the room graph's shortest route start -> doorways -> goal;
* known furniture off the doorways, and unknown obstacles with their centres on or near
  that route, away from the start, the goal and the doorway centres;
* with every static solid present, start, goal and both sides of every doorway lie in one
  connected part of the free space F of the cells planner (the bounds shrunk by
  ``robot_radius_m + clearance_margin_m``, minus the solids grown by it, mitred): every
  room stays passable and the route has a way round each unforeseen obstacle;
* moving discs circle inside one room each, the annulus they sweep clear of every static
  solid and away from the start and the goal;
* a timed closing of a route doorway only where start, goal and both of its sides stay
  connected with it closed: the alternative route.

A draw that breaks a rule is drawn again from the same generator (so the world stays a
function of ``(seed, index)``); a spec too tight to satisfy fails with a one-line error
after ``max_attempts`` draws instead of ever yielding an invalid world.  This module may not
import the planner (the layers in pyproject.toml), so it builds F with shapely itself, as
``hybridnav.plan.workspace`` does.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterator
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np
import shapely  # type: ignore[import-untyped, unused-ignore]
import yaml

from hybridnav.errors import HybridNavError, closest
from hybridnav.resources import data_dir
from hybridnav.world.files import SCHEMA, SCHEMA_VERSION, world_from_dict
from hybridnav.world.geometry import box_polygon
from hybridnav.world.model import World
from hybridnav.world.reader import FieldReader, load_yaml, show

CHANGE_PERIOD_MS = 1024
"""A closing's ``t_ms`` is a multiple of this (the reach period, itself a multiple of the
avoid period and the substep), so the change lands on a tick of every layer."""

DOOR_SLACK_M = 0.01
"""A doorway is at least this much wider than ``2 * (robot_radius_m + clearance_margin_m)``,
the narrowest passage the cells planner leaves open: a strip of F, not a single line."""

_GRID_M = 1e-4
"""Lengths are drawn on a 0.1 mm grid, so files print short numbers that load back exactly."""

_GAP_M = 0.005
"""The least gap kept between two drawn solids, so none touches another (or a wall)."""

_SIDE_STEP_M = 0.005
"""A doorway's side points lie this far beyond the grown wall, inside the rooms."""

_PLACE_TRIES = 40
"""Draws of one item (a piece of furniture, an obstacle) before the whole world is redrawn."""

_QUAD_SEGS = 8
_ARC_SCALE = 1.0 / math.cos(math.pi / (4 * _QUAD_SEGS))
"""Discs grow as circumscribed polygons, as the planner's workspace grows them."""

MAX_SUITE_VALUES = 1000
"""The most YAML values a suite file may hold (it needs about 60)."""

Range = tuple[float, float]
Count = tuple[int, int]


@dataclass(frozen=True, slots=True)
class FloorPlanSpec:
    """Every parameter of the generator; the defaults are the ``floorplans`` suite's.

    Ranges are ``(low, high)``, inclusive, drawn per world (counts) or per item (sizes).
    """

    name: str = "floorplans"
    seed: int = 0
    count: int = 200
    rows: Count = (2, 3)
    cols: Count = (2, 3)
    room_size_m: Range = (0.35, 0.6)
    wall_thickness_m: float = 0.01
    door_width_m: Range = (0.09, 0.15)
    door_corner_clearance_m: float = 0.05
    extra_door_probability: float = 0.5
    furniture_per_room: Count = (0, 2)
    furniture_size_m: Range = (0.04, 0.1)
    furniture_door_clearance_m: float = 0.1
    unforeseen: Count = (1, 2)
    unforeseen_size_m: Range = (0.03, 0.06)
    unforeseen_route_offset_m: float = 0.03
    unforeseen_endpoint_clearance_m: float = 0.12
    unforeseen_door_clearance_m: float = 0.1
    moving: Count = (0, 1)
    moving_radius_m: Range = (0.02, 0.03)
    moving_path_radius_m: Range = (0.05, 0.12)
    moving_speed_mps: Range = (0.02, 0.06)
    moving_endpoint_clearance_m: float = 0.1
    closing_probability: float = 0.5
    closing_time_s: Range = (4.0, 20.0)
    announced_probability: float = 0.5
    start_goal_clearance_m: float = 0.06
    robot_radius_m: float = 0.025
    clearance_margin_m: float = 0.01
    max_attempts: int = 50

    def check(self, source: str = "<spec>") -> FloorPlanSpec:
        """This spec, validated as a suite file is (:func:`spec_from_mapping`).

        Raises:
            HybridNavError: one line naming ``source`` and the field at fault.
        """
        return spec_from_mapping(spec_mapping(self), source)

    @property
    def growth_m(self) -> float:
        """How far the solids grow for the passability checks: radius plus margin [m]."""
        return self.robot_radius_m + self.clearance_margin_m


# -- reading and checking a spec -------------------------------------------------------------

_FIELDS = tuple(f.name for f in fields(FloorPlanSpec))
_KINDS: dict[str, tuple[str, float, float]] = {
    # field: (kind, lowest, highest) with both ends allowed; for a range, of both its ends
    "seed": ("int", 0, 2**63 - 1),
    "count": ("int", 1, 100_000),
    "rows": ("ints", 1, 10),
    "cols": ("ints", 1, 10),
    "room_size_m": ("floats", 0.1, 10.0),
    "wall_thickness_m": ("float", 1e-3, 0.1),
    "door_width_m": ("floats", 1e-3, 2.0),
    "door_corner_clearance_m": ("float", 0.0, 1.0),
    "extra_door_probability": ("float", 0.0, 1.0),
    "furniture_per_room": ("ints", 0, 20),
    "furniture_size_m": ("floats", 1e-3, 1.0),
    "furniture_door_clearance_m": ("float", 0.0, 1.0),
    "unforeseen": ("ints", 0, 20),
    "unforeseen_size_m": ("floats", 1e-3, 1.0),
    "unforeseen_route_offset_m": ("float", 0.0, 1.0),
    "unforeseen_endpoint_clearance_m": ("float", 0.0, 1.0),
    "unforeseen_door_clearance_m": ("float", 0.0, 1.0),
    "moving": ("ints", 0, 20),
    "moving_radius_m": ("floats", 1e-3, 1.0),
    "moving_path_radius_m": ("floats", 1e-3, 5.0),
    "moving_speed_mps": ("floats", 1e-4, 1.0),
    "moving_endpoint_clearance_m": ("float", 0.0, 1.0),
    "closing_probability": ("float", 0.0, 1.0),
    "closing_time_s": ("floats", 0.0, 3600.0),
    "announced_probability": ("float", 0.0, 1.0),
    "start_goal_clearance_m": ("float", 0.0, 1.0),
    "robot_radius_m": ("float", 1e-3, 1.0),
    "clearance_margin_m": ("float", 0.0, 1.0),
    "max_attempts": ("int", 1, 10_000),
}


def spec_mapping(spec: FloorPlanSpec) -> dict[str, Any]:
    """The spec as a suite file's mapping (ranges as lists)."""
    return {f: list(v) if isinstance(v := getattr(spec, f), tuple) else v for f in _FIELDS}


def _is_int(value: Any) -> bool:
    return type(value) is int


def _is_float(value: Any) -> bool:
    return type(value) in (int, float) and math.isfinite(value)


def _read(r: FieldReader, key: str, default: Any) -> Any:
    """One field, of its kind and within its bounds; ``default`` if absent."""
    if key == "name":
        return r.string(key, default)
    kind, low, high = _KINDS[key]
    integral = kind.startswith("int")
    single = _is_int if integral else _is_float
    within = f"in [{show(low)}, {show(high)}]"
    if kind in ("int", "float"):
        what = f"{'an integer' if integral else 'a number'} {within}"
        value = r._get(key, default, what, lambda v: single(v) and low <= v <= high)
        return int(value) if integral else float(value)

    def ok(v: Any) -> bool:
        return (
            isinstance(v, list | tuple)
            and len(v) == 2
            and all(single(x) and low <= x <= high for x in v)
            and v[0] <= v[1]
        )

    what = f"a range [low, high] of 2 {'integers' if integral else 'numbers'} {within}"
    value = r._get(key, default, f"{what}, low <= high", ok)
    cast = int if integral else float
    return (cast(value[0]), cast(value[1]))


def spec_from_mapping(data: Any, source: str) -> FloorPlanSpec:
    """Validate a suite file's mapping into a :class:`FloorPlanSpec`; absent keys default.

    Raises:
        HybridNavError: ``<source>: <field>: <what was expected, got what>``, one line (an
            unknown key is named with the nearest known one).
    """
    if data is None:
        raise HybridNavError(f"{source}: top level: expected a mapping, got an empty file")
    r = FieldReader(data, "", source)
    r.check_keys(_FIELDS)
    defaults = FloorPlanSpec()
    spec = FloorPlanSpec(**{key: _read(r, key, getattr(defaults, key)) for key in _FIELDS})
    _check_together(spec, source)
    return spec


def _check_together(s: FloorPlanSpec, source: str) -> None:
    """The rules that tie fields together: a doorway passable, a room big enough for its
    doorways and for a start clear of its walls, a closing time on a tick."""
    narrowest = round(2 * s.growth_m + DOOR_SLACK_M, 6)
    room = round(s.door_width_m[1] + 2 * s.door_corner_clearance_m, 6)
    inside = s.room_size_m[0] - s.wall_thickness_m
    rules = (
        (
            s.door_width_m[0] < narrowest,
            "door_width_m",
            f"expected a low end >= {show(narrowest)} m (2 * (robot_radius_m + "
            f"clearance_margin_m) + {DOOR_SLACK_M}), got {show(list(s.door_width_m))}",
        ),
        (
            s.door_corner_clearance_m < s.wall_thickness_m / 2,
            "door_corner_clearance_m",
            f"expected >= wall_thickness_m / 2, got {show(s.door_corner_clearance_m)}",
        ),
        (
            s.room_size_m[0] < room,
            "room_size_m",
            f"expected a low end >= {show(room)} m (door_width_m's high end plus 2 * "
            f"door_corner_clearance_m), got {show(list(s.room_size_m))}",
        ),
        (
            s.start_goal_clearance_m <= s.robot_radius_m,
            "start_goal_clearance_m",
            f"expected > robot_radius_m ({show(s.robot_radius_m)}), "
            f"got {show(s.start_goal_clearance_m)}",
        ),
        (
            inside <= 2 * s.start_goal_clearance_m,
            "start_goal_clearance_m",
            "expected < half the inside of the smallest room (room_size_m's low end less "
            f"wall_thickness_m), got {show(s.start_goal_clearance_m)}",
        ),
        (
            s.rows[0] * s.cols[0] < 2,
            "rows",
            "expected at least two rooms (rows' and cols' low ends are both 1)",
        ),
        (
            not _closing_ticks(s),
            "closing_time_s",
            f"expected a window holding a multiple of {CHANGE_PERIOD_MS} ms, "
            f"got {show(list(s.closing_time_s))}",
        ),
    )
    for broken, key, message in rules:
        if broken:
            raise HybridNavError(f"{source}: {key}: {message}")


def _closing_ticks(s: FloorPlanSpec) -> range:
    """The multiples k of :data:`CHANGE_PERIOD_MS` whose ``k * period`` lies in the window."""
    low, high = (t * 1000.0 / CHANGE_PERIOD_MS for t in s.closing_time_s)
    return range(math.ceil(low - 1e-9), math.floor(high + 1e-9) + 1)


def list_suites() -> list[Path]:
    """The shipped suite configs (``conf/suite/*.yaml``), sorted."""
    return sorted((data_dir("conf") / "suite").glob("*.yaml"))


def load_suite(name_or_path: str) -> FloorPlanSpec:
    """The validated spec of a shipped suite (``floorplans``) or of a suite file's path.

    Raises:
        HybridNavError: no such suite (the message lists the shipped ones), an unreadable
            file or malformed YAML, or a bad field, naming the file.
    """
    given = Path(name_or_path)
    if given.is_file():
        path, source = given, str(given)
    else:
        shipped = {p.stem: p for p in list_suites()}
        stem = given.stem if given.suffix in (".yaml", ".yml") else given.name
        if given.parent != Path(".") or stem not in shipped:
            what = "unknown suite" if given.parent == Path(".") else "no such suite file"
            raise HybridNavError(
                f"{name_or_path}: {what}{closest(stem, shipped)}; shipped suites: "
                f"{', '.join(shipped)}"
            )
        path, source = shipped[stem], f"conf/suite/{stem}.yaml"
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        reason = getattr(err, "strerror", None) or str(err)
        raise HybridNavError(f"{source}: cannot read the suite file ({reason})") from None
    return spec_from_mapping(load_yaml(text, source, MAX_SUITE_VALUES), source)


# -- the geometry the rules are checked on ---------------------------------------------------


@dataclass(frozen=True, slots=True, eq=False)
class _Solid:
    """A drawn solid: a polygon (``radius_m`` 0) or a disc (``core`` its centre point)."""

    core: Any  # shapely geometry
    radius_m: float = 0.0

    def gap_m(self, other: Any) -> float:
        """Distance from this solid to a shapely geometry [m] (negative: they overlap)."""
        return float(shapely.distance(self.core, other)) - self.radius_m

    def gap_to_m(self, other: _Solid) -> float:
        """Distance between two drawn solids [m] (negative: they overlap)."""
        return other.gap_m(self.core) - self.radius_m

    def grown(self, growth_m: float) -> Any:
        """The solid grown as the planner's workspace grows it."""
        if self.radius_m:
            return shapely.buffer(
                self.core, (self.radius_m + growth_m) * _ARC_SCALE, quad_segs=_QUAD_SEGS
            )
        return shapely.buffer(self.core, growth_m, join_style="mitre", mitre_limit=5.0)

    def circle_gap_m(self, center: tuple[float, float], radius_m: float) -> float:
        """Distance from this solid to a circle's line [m] (0 where the line crosses it)."""
        x, y = center
        near = max(float(shapely.distance(self.core, shapely.Point(x, y))) - self.radius_m, 0.0)
        if self.radius_m:
            far = math.hypot(x - self.core.x, y - self.core.y) + self.radius_m
        else:  # a convex polygon's farthest point from the centre is a vertex
            far = float(np.hypot(*(shapely.get_coordinates(self.core) - (x, y)).T).max())
        return max(near - radius_m, radius_m - far, 0.0)


@dataclass(frozen=True, slots=True, eq=False)
class _Door:
    """A doorway between rooms ``a`` and ``b``: its gap's ends, centre and unit normal."""

    name: str
    a: tuple[int, int]
    b: tuple[int, int]
    from_m: tuple[float, float]
    to_m: tuple[float, float]
    normal: tuple[float, float]

    @property
    def center_m(self) -> tuple[float, float]:
        """The middle of the gap, where the route (and a fixed checkpoint) crosses it."""
        x = (self.from_m[0] + self.to_m[0]) / 2
        return (round(x, 5), round((self.from_m[1] + self.to_m[1]) / 2, 5))


@dataclass(slots=True, eq=False)
class _Plan:
    """One world being drawn: the grid, its doorways and what has been placed so far."""

    spec: FloorPlanSpec
    xs: list[float]
    ys: list[float]
    doors: list[_Door]
    walls: list[tuple[tuple[float, float], tuple[float, float]]]
    start: tuple[float, float] = (0.0, 0.0)
    goal: tuple[float, float] = (0.0, 0.0)
    heading_rad: float = 0.0
    route_doors: list[int] = field(default_factory=list)
    solids: list[_Solid] = field(default_factory=list)
    obstacles: list[dict[str, Any]] = field(default_factory=list)
    moving: list[dict[str, Any]] = field(default_factory=list)
    changes: list[dict[str, Any]] = field(default_factory=list)
    free_walls: Any = None  # shapely: the bounds shrunk minus the walls grown

    def inside(self, room: tuple[int, int]) -> tuple[float, float, float, float]:
        """A room's free inside ``(x0, y0, x1, y1)``: its cell less the walls' half widths."""
        r, c = room
        half = self.spec.wall_thickness_m / 2
        return (
            self.xs[c] + (half if c > 0 else 0.0),
            self.ys[r] + (half if r > 0 else 0.0),
            self.xs[c + 1] - (half if c + 1 < len(self.xs) - 1 else 0.0),
            self.ys[r + 1] - (half if r + 1 < len(self.ys) - 1 else 0.0),
        )

    def door_polygon(self, door: _Door) -> Any:
        return _segment_polygon(door.from_m, door.to_m, self.spec.wall_thickness_m)

    def side_points(self, door: _Door) -> list[tuple[float, float]]:
        """A point on each side of a doorway, just clear of the grown wall."""
        step = self.spec.wall_thickness_m / 2 + self.spec.growth_m + _SIDE_STEP_M
        (x, y), (nx, ny) = door.center_m, door.normal
        return [(x + nx * step, y + ny * step), (x - nx * step, y - ny * step)]

    def connected(self, points: list[tuple[float, float]], closed: _Door | None = None) -> bool:
        """Whether every point lies in one connected part of F, with every solid drawn so far
        present (and the doorway ``closed`` closed)."""
        growth = self.spec.growth_m
        grown = [s.grown(growth) for s in self.solids]
        if closed is not None:
            grown.append(_Solid(self.door_polygon(closed)).grown(growth))
        free = shapely.difference(self.free_walls, shapely.union_all(grown)) if grown else None
        xy = np.array(points, dtype=np.float64)
        for part in shapely.get_parts(self.free_walls if free is None else free):
            if shapely.contains_xy(part, xy[:, 0], xy[:, 1]).all():
                return True
        return False

    def all_connected(self, closed: _Door | None = None) -> bool:
        """Start, goal and both sides of every doorway (but ``closed``) in one part of F."""
        points = [self.start, self.goal]
        for door in self.doors:
            if door is not closed:
                points += self.side_points(door)
        return self.connected(points, closed)


def _segment_polygon(a: tuple[float, float], b: tuple[float, float], thickness_m: float) -> Any:
    """A thick segment as the world file builds it: flat ends exactly at ``a`` and ``b``."""
    (x0, y0), (x1, y1) = a, b
    center = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    size = np.array([math.hypot(x1 - x0, y1 - y0), thickness_m])
    return shapely.Polygon(box_polygon(center, size, math.atan2(y1 - y0, x1 - x0)))


class _Redraw(Exception):
    """A draw broke a rule (the message says which): draw the world again."""


def _grid(rng: np.random.Generator, low: float, high: float) -> float:
    """A uniform draw from ``[low, high]`` on the :data:`_GRID_M` grid (``low`` if none)."""
    first, last = math.ceil(low / _GRID_M - 1e-9), math.floor(high / _GRID_M + 1e-9)
    if last < first:
        return float(low)
    return round(int(rng.integers(first, last + 1)) * _GRID_M, 4)


def _count(rng: np.random.Generator, bounds: Count) -> int:
    return int(rng.integers(bounds[0], bounds[1] + 1))


# -- drawing a world -------------------------------------------------------------------------


def _layout(spec: FloorPlanSpec, rng: np.random.Generator) -> _Plan:
    """Rooms (a column shares a width, a row a height) and doorways: a random spanning tree
    of the room grid, so every room is reachable, plus extra doors that close loops."""
    rows, cols = _count(rng, spec.rows), _count(rng, spec.cols)
    widths = [_grid(rng, *spec.room_size_m) for _ in range(cols)]
    heights = [_grid(rng, *spec.room_size_m) for _ in range(rows)]
    xs = [round(float(v), 4) for v in np.concatenate([[0.0], np.cumsum(widths)])]
    ys = [round(float(v), 4) for v in np.concatenate([[0.0], np.cumsum(heights)])]
    pairs = [((r, c), (r, c + 1)) for r in range(rows) for c in range(cols - 1)]
    pairs += [((r, c), (r + 1, c)) for r in range(rows - 1) for c in range(cols)]
    owner = {(r, c): (r, c) for r in range(rows) for c in range(cols)}

    def root(room: tuple[int, int]) -> tuple[int, int]:
        while owner[room] != room:
            room = owner[room]
        return room

    plan = _Plan(spec, xs, ys, [], [])
    for i in rng.permutation(len(pairs)):  # Kruskal on shuffled edges: a random tree
        a, b = pairs[int(i)]
        joins = root(a) != root(b)
        if joins:
            owner[root(a)] = root(b)
        extra = rng.random() < spec.extra_door_probability
        _wall_piece(plan, rng, a, b, door=joins or extra)
    return plan


def _wall_piece(
    plan: _Plan, rng: np.random.Generator, a: tuple[int, int], b: tuple[int, int], door: bool
) -> None:
    """The wall between rooms ``a`` and ``b``, split around a doorway gap if ``door``."""
    s = plan.spec
    vertical = a[0] == b[0]  # side by side: the wall runs along y
    if vertical:
        at, low, high = plan.xs[b[1]], plan.ys[a[0]], plan.ys[a[0] + 1]
    else:
        at, low, high = plan.ys[b[0]], plan.xs[a[1]], plan.xs[a[1] + 1]

    def point(t: float) -> tuple[float, float]:
        return (at, t) if vertical else (t, at)

    if not door:
        plan.walls.append((point(low), point(high)))
        return
    width = _grid(rng, *s.door_width_m)
    gap = _grid(rng, low + s.door_corner_clearance_m, high - s.door_corner_clearance_m - width)
    end = round(gap + width, 4)
    plan.walls += [(point(low), point(gap)), (point(end), point(high))]
    name = f"r{a[0]}c{a[1]}-r{b[0]}c{b[1]}"
    normal = (1.0, 0.0) if vertical else (0.0, 1.0)
    plan.doors.append(_Door(name, a, b, point(gap), point(end), normal))


def _start_goal(plan: _Plan, rng: np.random.Generator) -> tuple[tuple[int, int], tuple[int, int]]:
    """Start and goal in opposite corner rooms, each ``start_goal_clearance_m`` from walls."""
    last_r, last_c = len(plan.ys) - 2, len(plan.xs) - 2
    corners = [(0, 0), (0, last_c), (last_r, 0), (last_r, last_c)]
    k = int(rng.integers(4))
    rooms = (corners[k], corners[3 - k])
    keep = plan.spec.start_goal_clearance_m
    places = []
    for room in rooms:
        x0, y0, x1, y1 = plan.inside(room)
        places.append((_grid(rng, x0 + keep, x1 - keep), _grid(rng, y0 + keep, y1 - keep)))
    plan.start, plan.goal = places
    plan.heading_rad = _grid(rng, -3.1415, 3.1415)
    return rooms


def _route(plan: _Plan, start_room: tuple[int, int], goal_room: tuple[int, int]) -> None:
    """The room graph's shortest route start -> doorway centres -> goal (Dijkstra)."""
    nodes = [plan.start, plan.goal] + [d.center_m for d in plan.doors]
    rooms: list[set[tuple[int, int]]] = [{start_room}, {goal_room}]
    rooms += [{d.a, d.b} for d in plan.doors]
    best = {0: 0.0}
    before: dict[int, int] = {}
    queue = [(0.0, 0)]
    done: set[int] = set()
    while queue:
        cost, u = heapq.heappop(queue)
        if u in done:
            continue
        done.add(u)
        for v in range(len(nodes)):
            if v not in done and rooms[u] & rooms[v]:
                total = cost + math.dist(nodes[u], nodes[v])
                if total < best.get(v, math.inf):
                    best[v], before[v] = total, u
                    heapq.heappush(queue, (total, v))
    if 1 not in before:  # pragma: no cover - the spanning tree joins every room
        raise _Redraw("the goal's room is not reachable through doorways")
    node, path = 1, []
    while node != 0:
        node = before[node]
        path.append(node)
    plan.route_doors = [n - 2 for n in reversed(path[:-1])]


def _route_line(plan: _Plan) -> Any:
    points = [plan.start, *(plan.doors[i].center_m for i in plan.route_doors), plan.goal]
    return shapely.LineString(points)


def _route_rooms(plan: _Plan) -> list[tuple[int, int]]:
    """The rooms the route passes, in order."""
    rooms: list[tuple[int, int]] = []
    for i in plan.route_doors:
        for room in (plan.doors[i].a, plan.doors[i].b):
            if room not in rooms:
                rooms.append(room)
    return rooms


def _solid(
    kind: str, center: tuple[float, float], size_m: tuple[float, float], angle_rad: float
) -> tuple[dict[str, Any], _Solid]:
    """A disc (``size_m[0]`` its diameter) or a box: its world-file entry and its solid."""
    x, y = center
    if kind == "circle":
        radius = round(size_m[0] / 2, 5)
        entry: dict[str, Any] = {"shape": "circle", "center_m": [x, y], "radius_m": radius}
        return entry, _Solid(shapely.Point(x, y), radius)
    entry = {"shape": "box", "center_m": [x, y], "size_m": list(size_m)}
    if angle_rad:
        entry["angle_rad"] = angle_rad
    corners = box_polygon(np.array([x, y]), np.array(size_m), angle_rad)
    return entry, _Solid(shapely.Polygon(corners))


def _draw_shape(
    rng: np.random.Generator, size_m: Range, angled: bool
) -> tuple[str, tuple[float, float], float, tuple[float, float]]:
    """A disc or a box of ``size_m`` (diameter or sides): kind, sizes, angle and the half
    extents of its bounding box.  A box is axis-aligned unless ``angled``."""
    if rng.random() < 0.5:
        diameter = _grid(rng, *size_m)
        return "circle", (diameter, diameter), 0.0, (diameter / 2, diameter / 2)
    w, h = _grid(rng, *size_m), _grid(rng, *size_m)
    if not angled:
        return "box", (w, h), 0.0, (w / 2, h / 2)
    half = math.hypot(w, h) / 2
    return "box", (w, h), _grid(rng, -math.pi / 2, math.pi / 2), (half, half)


def _fits(plan: _Plan, solid: _Solid, doors_m: float) -> bool:
    """Clear of start and goal, of every drawn solid, and ``doors_m`` of every doorway gap."""
    s = plan.spec
    ends = min(solid.gap_m(shapely.Point(p)) for p in (plan.start, plan.goal))
    if ends < s.start_goal_clearance_m:
        return False
    if any(solid.gap_to_m(other) < _GAP_M for other in plan.solids):
        return False
    gaps = shapely.linestrings([[d.from_m, d.to_m] for d in plan.doors])
    return all(solid.gap_m(g) >= doors_m for g in gaps)


def _furniture(plan: _Plan, rng: np.random.Generator) -> None:
    """Known boxes and discs in each room, off the doorways; every room stays passable."""
    s = plan.spec
    for r in range(len(plan.ys) - 1):
        for c in range(len(plan.xs) - 1):
            x0, y0, x1, y1 = plan.inside((r, c))
            for _ in range(_count(rng, s.furniture_per_room)):
                for _try in range(_PLACE_TRIES):
                    kind, size, angle, (hx, hy) = _draw_shape(rng, s.furniture_size_m, False)
                    if x1 - x0 < 2 * hx or y1 - y0 < 2 * hy:
                        continue
                    center = (_grid(rng, x0 + hx, x1 - hx), _grid(rng, y0 + hy, y1 - hy))
                    entry, solid = _solid(kind, center, size, angle)
                    if _fits(plan, solid, s.furniture_door_clearance_m):
                        name = f"furniture{len(plan.obstacles)}"
                        plan.obstacles.append({"name": name, **entry, "known": True})
                        plan.solids.append(solid)
                        break
                else:
                    raise _Redraw(f"no room for furniture in room r{r}c{c}")
    if not plan.all_connected():
        raise _Redraw("furniture closes a passage")


def _on_route(plan: _Plan, rng: np.random.Generator, route: Any) -> tuple[float, float] | None:
    """A centre on the route or within ``unforeseen_route_offset_m`` of it, away from the
    start, the goal and the doorway centres; ``None`` if the draw breaks one of those."""
    s = plan.spec
    along = float(rng.uniform(0.0, route.length))
    step = min(1e-3, route.length / 2)
    here, ahead, back = (
        shapely.get_coordinates(route.interpolate(t))[0]
        for t in (along, min(along + step, route.length), max(along - step, 0.0))
    )
    tangent = ahead - back
    normal = np.array([-tangent[1], tangent[0]]) / max(float(np.hypot(*tangent)), 1e-12)
    offset = float(rng.uniform(-s.unforeseen_route_offset_m, s.unforeseen_route_offset_m))
    x, y = (round(float(v), 4) for v in here + offset * normal)
    if float(shapely.distance(route, shapely.Point(x, y))) > s.unforeseen_route_offset_m:
        return None
    ends = min(math.dist((x, y), p) for p in (plan.start, plan.goal))
    doors = min(math.dist((x, y), d.center_m) for d in plan.doors)
    if ends < s.unforeseen_endpoint_clearance_m or doors < s.unforeseen_door_clearance_m:
        return None
    return x, y


def _unforeseen(plan: _Plan, rng: np.random.Generator) -> None:
    """Unknown static obstacles on or near the route, each leaving a way around it."""
    s = plan.spec
    route = _route_line(plan)
    for k in range(_count(rng, s.unforeseen)):
        for _try in range(_PLACE_TRIES):
            kind, size, angle, _ = _draw_shape(rng, s.unforeseen_size_m, True)
            center = _on_route(plan, rng, route)
            if center is None:
                continue
            entry, solid = _solid(kind, center, size, angle)
            if not _fits(plan, solid, _GAP_M):
                continue
            plan.solids.append(solid)
            if plan.all_connected():
                plan.obstacles.append({"name": f"unforeseen{k}", **entry, "known": False})
                break
            plan.solids.pop()
        else:
            raise _Redraw("no place on the route for an unforeseen obstacle that leaves a way")


def _moving(plan: _Plan, rng: np.random.Generator) -> None:
    """Discs circling inside rooms (the route's rooms first, one disc per room), each swept
    annulus clear of every static solid and away from the start and the goal."""
    s = plan.spec
    route_rooms = _route_rooms(plan)
    free = route_rooms + [
        (r, c)
        for r in range(len(plan.ys) - 1)
        for c in range(len(plan.xs) - 1)
        if (r, c) not in route_rooms
    ]
    for k in range(_count(rng, s.moving)):
        for attempt in range(_PLACE_TRIES):
            # the first half of the tries in the route's rooms, then in any free room
            rooms = [r for r in free if r in route_rooms] if attempt < _PLACE_TRIES // 2 else []
            rooms = rooms or free
            if not rooms:
                raise _Redraw("more moving obstacles than rooms")
            room = rooms[int(rng.integers(len(rooms)))]
            drawn = _orbit(plan, rng, room)
            if drawn is not None:
                plan.moving.append({"name": f"moving{k}", **drawn, "known": False})
                free.remove(room)
                break
        else:
            raise _Redraw("no room for a moving obstacle's circle")


def _orbit(plan: _Plan, rng: np.random.Generator, room: tuple[int, int]) -> dict[str, Any] | None:
    """A disc and its circle inside ``room``, or ``None`` if this draw breaks a rule."""
    s = plan.spec
    disc = _grid(rng, *s.moving_radius_m)
    radius = _grid(rng, *s.moving_path_radius_m)
    reach = radius + disc + _GAP_M
    x0, y0, x1, y1 = plan.inside(room)
    if x1 - x0 < 2 * reach or y1 - y0 < 2 * reach:
        return None
    x, y = _grid(rng, x0 + reach, x1 - reach), _grid(rng, y0 + reach, y1 - reach)
    if any(solid.circle_gap_m((x, y), radius) < disc + _GAP_M for solid in plan.solids):
        return None
    for p in (plan.start, plan.goal):
        if abs(math.dist(p, (x, y)) - radius) - disc < s.moving_endpoint_clearance_m:
            return None
    speed = _grid(rng, *s.moving_speed_mps)
    path = {"shape": "circle", "center_m": [x, y], "radius_m": radius}
    path["angular_speed_rad_s"] = max(round(speed / radius, 4), _GRID_M)
    path["direction"] = "anticlockwise" if rng.random() < 0.5 else "clockwise"
    path["phase_rad"] = _grid(rng, -math.pi, math.pi)
    return {"radius_m": disc, "path": path}


def _closing(plan: _Plan, rng: np.random.Generator) -> None:
    """Maybe close a doorway of the route at a tick, if the goal stays reachable from the
    start and from both of its sides: the alternative route."""
    s = plan.spec
    if not plan.route_doors or rng.random() >= s.closing_probability:
        return
    ticks = _closing_ticks(s)
    t_ms = CHANGE_PERIOD_MS * int(rng.integers(ticks.start, ticks.stop))
    announced = bool(rng.random() < s.announced_probability)
    for i in rng.permutation(plan.route_doors):
        door = plan.doors[int(i)]
        if plan.connected([plan.start, plan.goal, *plan.side_points(door)], closed=door):
            change = {"t_ms": t_ms, "action": "close", "doorway": door.name}
            plan.changes.append({**change, "announced": announced})
            return


def _draw(spec: FloorPlanSpec, rng: np.random.Generator) -> _Plan:
    """One attempt at a world; :class:`_Redraw` when a rule cannot be kept."""
    plan = _layout(spec, rng)
    x1, y1 = plan.xs[-1], plan.ys[-1]
    g = spec.growth_m
    walls = [_segment_polygon(a, b, spec.wall_thickness_m) for a, b in plan.walls]
    grown = shapely.buffer(walls, g, join_style="mitre", mitre_limit=5.0)
    plan.free_walls = shapely.difference(
        shapely.box(g, g, x1 - g, y1 - g), shapely.union_all(grown)
    )
    rooms = _start_goal(plan, rng)
    _route(plan, *rooms)
    _furniture(plan, rng)
    _unforeseen(plan, rng)
    _moving(plan, rng)
    _closing(plan, rng)
    return plan


def _many(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _description(spec: FloorPlanSpec, index: int, plan: _Plan) -> str:
    rows, cols = len(plan.ys) - 1, len(plan.xs) - 1
    known = sum(1 for o in plan.obstacles if o["known"])
    unknown = len(plan.obstacles) - known
    text = (
        f"Floor plan {index} of the {spec.name} suite (seed {spec.seed}): {rows} x {cols} "
        f"rooms, {_many(len(plan.doors), 'doorway')}, {_many(known, 'piece')} of furniture, "
        f"{_many(unknown, 'unforeseen obstacle')} on or near the route, "
        f"{_many(len(plan.moving), 'moving obstacle')}"
    )
    for change in plan.changes:
        how = "announced" if change["announced"] else "unannounced"
        text += (
            f"; doorway {change['doorway']} closes at {change['t_ms']} ms ({how}), "
            "leaving another route"
        )
    return text + "."


def _mapping(spec: FloorPlanSpec, index: int, plan: _Plan) -> dict[str, Any]:
    """The world file's mapping (docs/worlds.md) of a drawn plan."""
    t = spec.wall_thickness_m
    route = [list(plan.doors[i].center_m) for i in plan.route_doors]
    return {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "name": world_name(spec, index),
        "description": _description(spec, index, plan),
        "bounds_m": {"x_min": 0.0, "y_min": 0.0, "x_max": plan.xs[-1], "y_max": plan.ys[-1]},
        "walls": [{"from_m": list(a), "to_m": list(b), "thickness_m": t} for a, b in plan.walls],
        "doorways": [
            {"name": d.name, "from_m": list(d.from_m), "to_m": list(d.to_m), "thickness_m": t}
            for d in plan.doors
        ],
        "start": {"xy_m": list(plan.start), "heading_rad": plan.heading_rad},
        "goal_m": list(plan.goal),
        "checkpoints_m": route,
        "obstacles": plan.obstacles,
        "moving_obstacles": plan.moving,
        "changes": plan.changes,
    }


def world_name(spec: FloorPlanSpec, index: int) -> str:
    """The name (and file stem) of a suite's world ``index``: ``floorplans-017``."""
    return f"{spec.name}-{index:03d}"


def _generate(spec: FloorPlanSpec, index: int) -> tuple[dict[str, Any], World]:
    spec = spec.check()
    source = f"{spec.name}/{index}"
    if not (type(index) is int and 0 <= index < spec.count):
        raise HybridNavError(
            f"{source}: index: expected an integer in [0, {spec.count - 1}] (the suite's "
            f"count is {spec.count}), got {show(index)}"
        )
    rng = np.random.default_rng([spec.seed, index])
    last = ""
    for _ in range(spec.max_attempts):
        try:
            plan = _draw(spec, rng)
        except _Redraw as why:
            last = str(why)
            continue
        data = _mapping(spec, index, plan)
        return data, world_from_dict(data, source)
    raise HybridNavError(
        f"{source}: no valid floor plan in {spec.max_attempts} attempts (max_attempts; the "
        f"last: {last}); widen the suite's ranges or allow fewer items"
    )


def floor_plan_data(spec: FloorPlanSpec, index: int) -> dict[str, Any]:
    """The world-file mapping of the suite's world ``index`` (schema ``hybridnav.world``).

    Drawn from ``np.random.default_rng([spec.seed, index])`` alone, and checked (every rule
    in this module's docstring, then :func:`world_from_dict`) before it is returned; plain
    Python values, so ``yaml.safe_dump`` writes it as a world file.

    Raises:
        HybridNavError: a bad spec, an index outside ``[0, count)``, or no valid world in
            ``max_attempts`` draws.
    """
    return _generate(spec, index)[0]


def floor_plan(spec: FloorPlanSpec, index: int) -> World:
    """The suite's world ``index`` (its messages name ``<suite name>/<index>``)."""
    return _generate(spec, index)[1]


def floor_plan_text(spec: FloorPlanSpec, index: int) -> str:
    """World ``index`` as the text of a world file, laid out as the shipped worlds are (an
    item of a list per line), under a comment saying where it came from."""
    data = floor_plan_data(spec, index)
    lines = [
        f"# {data['name']}: world {index} of the floor-plan suite {spec.name!r} "
        f"(seed {spec.seed}),",
        "# written by `hnav worlds generate`; see docs/worlds.md for the format.",
    ]
    for key, value in data.items():
        if isinstance(value, list) and value and isinstance(value[0], dict):
            lines.append(f"{key}:")
            lines += [f"  - {_flow(item)}" for item in value]
        else:
            lines.append(f"{key}: {_flow(value)}")
    return "\n".join(lines) + "\n"


def _flow(value: Any) -> str:
    """One value as YAML on one line (flow style)."""
    text = yaml.safe_dump(value, default_flow_style=True, sort_keys=False, width=math.inf)
    return text.removesuffix("\n...\n").strip()


def suite(spec: FloorPlanSpec) -> Iterator[World]:
    """The suite's worlds, ``0 .. count - 1``, each generated when it is reached."""
    spec = spec.check()
    for index in range(spec.count):
        yield floor_plan(spec, index)
