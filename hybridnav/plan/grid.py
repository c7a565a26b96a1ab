"""GridPlanner: A* on an occupancy grid of the known free space, and the shortest-path metric.

A baseline for the paper's cell decomposition: the same checkpoints-only output, from an
8-connected A* on a grid of cells whose centres keep ``robot_radius_m + margin_m`` from every
solid, reduced to line-of-sight checkpoints.  The same machinery, with no margin and run on
the true world, measures how long the shortest collision-free path is
(:func:`shortest_path_length_m`), the yardstick of a run's path length.

The search and the line-of-sight pass are plain Python functions compiled with numba on
first use: at 1 cm on the three rooms they take 5-17 ms and about 15 ms in Python, under
0.6 ms and 0.15 ms compiled.  Importing this module does not load numba.
"""

from __future__ import annotations

import functools
import heapq
import math
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import shapely  # type: ignore[import-untyped, unused-ignore]

from hybridnav._numba_cache import drop_stale_cache
from hybridnav.errors import HybridNavError, check_number
from hybridnav.plan.workspace import fingerprint, polygon_array, segments_visible, workspace
from hybridnav.plugins import planners
from hybridnav.signals import Checkpoints, FloatArray, Pose
from hybridnav.world.geometry import SolidGeometry, solid_geometry
from hybridnav.world.model import World

BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.int64]

MAX_CELLS = 20_000_000
"""Grids larger than this are refused: a too-fine resolution, not a plan."""

_SAMPLES_PER_CELL = 4
"""Line-of-sight samples per cell width along a segment."""

_CACHE_SIZE = 8


@dataclass(frozen=True, slots=True, eq=False)
class GridMap:
    """The clearance of every cell centre of a world state's grid.

    Attributes:
        clearance_m: ``(ny, nx)`` distance from each cell centre to the nearest solid [m];
            ``-inf`` inside a solid or outside the bounds.
        origin_m: ``(2,)`` the corner ``(x_min, y_min)`` of cell ``(0, 0)`` [m].
        resolution_m: the cell side [m].
    """

    clearance_m: FloatArray
    origin_m: FloatArray
    resolution_m: float
    _masks: dict[float, BoolArray] = field(default_factory=dict)

    def free(self, growth_m: float) -> BoolArray:
        """Cells whose centre keeps at least ``growth_m`` from every solid (cached)."""
        mask = self._masks.get(growth_m)
        if mask is None:
            mask = self._masks[growth_m] = self.clearance_m >= growth_m
        return mask

    def cell(self, xy_m: FloatArray) -> tuple[int, int]:
        """``(row, col)`` of the cell containing ``xy_m`` (maybe outside the grid)."""
        col = math.floor((float(xy_m[0]) - self.origin_m[0]) / self.resolution_m)
        row = math.floor((float(xy_m[1]) - self.origin_m[1]) / self.resolution_m)
        return row, col

    def centres_m(self, cells: IntArray) -> FloatArray:
        """Centres ``(K, 2)`` [m] of ``(K, 2)`` ``(row, col)`` cells."""
        return self.origin_m + (cells[:, ::-1] + 0.5) * self.resolution_m


def centre_clearance(centres_m: FloatArray, geometry: SolidGeometry) -> FloatArray:
    """:func:`~hybridnav.world.geometry.clearance` of many points, one solid edge at a time.

    The same distances, without the ``(P, S, 2)`` temporaries: a 1 cm grid over the three
    rooms takes about 2 ms rather than 15.
    """
    px, py = centres_m[:, 0], centres_m[:, 1]
    best_sq = np.full(len(centres_m), np.inf)
    for x1, y1, x2, y2 in geometry.segments.tolist():
        dx, dy = x2 - x1, y2 - y1
        t = np.clip(((px - x1) * dx + (py - y1) * dy) / max(dx * dx + dy * dy, 1e-12), 0.0, 1.0)
        ex, ey = px - (x1 + t * dx), py - (y1 + t * dy)
        np.minimum(best_sq, ex * ex + ey * ey, out=best_sq)
    best = np.sqrt(best_sq)
    for cx, cy, radius in geometry.circles.tolist():
        np.minimum(best, np.hypot(px - cx, py - cy) - radius, out=best)
    return np.asarray(best, dtype=np.float64)


def clearance_field(world: World, resolution_m: float) -> GridMap:
    """Clearance of every cell centre of a ``resolution_m`` grid over ``world``'s bounds."""
    b = world.bounds
    nx = max(1, math.ceil((b.x_max_m - b.x_min_m) / resolution_m - 1e-9))
    ny = max(1, math.ceil((b.y_max_m - b.y_min_m) / resolution_m - 1e-9))
    if nx * ny > MAX_CELLS:
        raise HybridNavError(
            f"resolution_m: {resolution_m} m gives {nx} x {ny} cells over world "
            f"'{world.name}', more than {MAX_CELLS}"
        )
    geometry = solid_geometry(world)
    origin = np.array([b.x_min_m, b.y_min_m])
    xs = origin[0] + (np.arange(nx) + 0.5) * resolution_m
    ys = origin[1] + (np.arange(ny) + 0.5) * resolution_m
    centres = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    field_m = centre_clearance(centres, geometry)
    # a centre inside a polygon still has a positive distance to its edges
    outside = (centres[:, 0] > b.x_max_m) | (centres[:, 1] > b.y_max_m)
    if geometry.polygons:
        solids = shapely.union_all(polygon_array(geometry.polygons))
        outside |= shapely.intersects_xy(solids, centres[:, 0], centres[:, 1])
    field_m[outside] = -np.inf
    return GridMap(field_m.reshape(ny, nx), origin, resolution_m)


_grids: OrderedDict[tuple[bytes, float], GridMap] = OrderedDict()


def grid_map(world: World, resolution_m: float) -> GridMap:
    """The (cached) clearance grid of ``world``'s current solids."""
    key = (fingerprint(world), resolution_m)
    cached = _grids.get(key)
    if cached is not None:
        _grids.move_to_end(key)
        return cached
    grid = _grids[key] = clearance_field(world, resolution_m)
    if len(_grids) > _CACHE_SIZE:
        _grids.popitem(last=False)
    return grid


def clear_cache() -> None:
    """Forget every cached grid (benchmarks time a cold build with it)."""
    _grids.clear()


# -- the compiled kernels (plain Python, numba-compiled on first use) ---------------------------

_SQRT2 = math.sqrt(2.0)
_MOVES = ((0, 1), (1, 0), (0, -1), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1))
"""The 8 neighbours ``(d_row, d_col)``: 4 straight steps, then 4 diagonal ones."""


def astar_parents(free: BoolArray, start: tuple[int, int], goal: tuple[int, int]) -> IntArray:
    """8-connected A* over the ``free`` cells from ``start`` to ``goal`` ``(row, col)``.

    Unit cost per straight step, sqrt(2) per diagonal; a diagonal step needs both cells it
    passes between free, so a path never squeezes through a corner.  Returns each flat cell
    index's parent on its shortest path (row-major; -1: not reached), for :func:`trace_path`.
    """
    ny, nx = free.shape
    cost = np.full(ny * nx, np.inf)
    parent = np.full(ny * nx, -1, dtype=np.int64)
    closed = np.zeros(ny * nx, dtype=np.bool_)
    source = start[0] * nx + start[1]
    target = goal[0] * nx + goal[1]
    cost[source] = 0.0
    parent[source] = source
    heap = [(0.0, source)]
    while len(heap) > 0:
        u = heapq.heappop(heap)[1]
        if u == target:
            break  # the heuristic is consistent: the first pop of the goal is optimal
        if closed[u]:
            continue
        closed[u] = True
        ur, uc = u // nx, u % nx
        for k in range(8):
            dr, dc = _MOVES[k]
            vr, vc = ur + dr, uc + dc
            if vr < 0 or vr >= ny or vc < 0 or vc >= nx or not free[vr, vc]:
                continue
            if k >= 4 and not (free[ur + dr, uc] and free[ur, uc + dc]):
                continue
            v = vr * nx + vc
            new_cost = cost[u] + (_SQRT2 if k >= 4 else 1.0)
            if new_cost < cost[v]:
                cost[v] = new_cost
                parent[v] = u
                # octile distance: admissible and consistent on these moves
                ar, ac = abs(goal[0] - vr), abs(goal[1] - vc)
                heapq.heappush(heap, (new_cost + (_SQRT2 - 1.0) * min(ar, ac) + max(ar, ac), v))
    return parent


def trace_path(parent: IntArray, target: int, nx: int) -> IntArray:
    """The cells ``(K, 2)`` ``(row, col)`` from the source to flat index ``target``.

    Empty ``(0, 2)`` if :func:`astar_parents` did not reach ``target``.
    """
    if parent[target] < 0:
        return np.zeros((0, 2), dtype=np.int64)
    length = 1
    u = target
    while parent[u] != u:
        u = parent[u]
        length += 1
    path = np.empty((length, 2), dtype=np.int64)
    u = target
    for k in range(length - 1, -1, -1):
        path[k, 0], path[k, 1] = u // nx, u % nx
        u = parent[u]
    return path


def greedy_sight(
    free: BoolArray,
    origin_m: FloatArray,
    resolution_m: float,
    points_m: FloatArray,
    first_seen: BoolArray,
    use_first: bool,
    last_seen: BoolArray,
    use_last: bool,
) -> IntArray:
    """Indices of the route points kept: from each, jump to the farthest one it sees.

    Legs are checked on the grid (every sample, 4 per cell width, in a free cell), except a leg from the start (``use_first``: the start is
    off the free cells) or to the goal (``use_last``), whose visibility was worked out
    exactly beforehand (``first_seen[j]``: the start sees point j; ``last_seen[i]``: point i
    sees the goal).  The next point is the fallback: route points are neighbouring cells.
    """
    ny, nx = free.shape
    per_m = _SAMPLES_PER_CELL / resolution_m
    last = len(points_m) - 1
    kept = np.empty(len(points_m), dtype=np.int64)
    kept[0] = 0
    n_kept = 1
    i = 0
    while i < last:
        jump = i + 1
        for j in range(last, i, -1):
            if i == 0 and use_first:
                seen = first_seen[j]
            elif j == last and use_last:
                seen = last_seen[i]
            else:
                # sample the segment, _SAMPLES_PER_CELL per cell width: all in free cells?
                a, b = points_m[i], points_m[j]
                n = math.ceil(math.hypot(b[0] - a[0], b[1] - a[1]) * per_m) + 1
                seen = True
                for k in range(n + 1):
                    t = k / n
                    col = math.floor((a[0] + t * (b[0] - a[0]) - origin_m[0]) / resolution_m)
                    row = math.floor((a[1] + t * (b[1] - a[1]) - origin_m[1]) / resolution_m)
                    if row < 0 or row >= ny or col < 0 or col >= nx or not free[row, col]:
                        seen = False
                        break
            if seen:
                jump = j
                break
        kept[n_kept] = jump
        n_kept += 1
        i = jump
    return kept[:n_kept]


_HERE = Path(__file__).resolve()


@functools.cache
def _compiled() -> tuple[Callable[..., Any], ...]:
    """numba builds of :func:`astar_parents`, :func:`trace_path` and :func:`greedy_sight`.

    Lazy, as numba is: each compiles at its first call in a fresh checkout (a few seconds),
    and loads numba's on-disk cache at its first call in a later process.
    """
    from numba import njit

    drop_stale_cache(__file__, [_HERE])
    return tuple(njit(cache=True)(f) for f in (astar_parents, trace_path, greedy_sight))


# -- planning on a grid ----------------------------------------------------------------------


def nearest_free_cells(free: BoolArray, grid: GridMap, xy_m: FloatArray, count: int) -> IntArray:
    """Up to ``count`` free cells ``(K, 2)`` nearest to ``xy_m``, nearest first."""
    cells = np.argwhere(free)
    if len(cells) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    d2 = np.sum((grid.centres_m(cells) - xy_m) ** 2, axis=1)
    order = np.argsort(d2)[:count] if len(d2) > count else np.argsort(d2)
    return np.asarray(cells[order], dtype=np.int64)


def _end_cell(
    free: BoolArray, grid: GridMap, xy_m: FloatArray, reach: Any, *, must_see: bool
) -> tuple[tuple[int, int], bool] | None:
    """The grid cell a route end attaches to, and whether the end is on the free cells.

    An end off the free cells attaches to the nearest free cell it sees in ``reach`` (of the
    few nearest), else, without ``must_see``, to the nearest one.  None if there is none.
    """
    row, col = grid.cell(xy_m)
    ny, nx = free.shape
    if 0 <= row < ny and 0 <= col < nx and free[row, col]:
        return (row, col), True
    candidates = nearest_free_cells(free, grid, xy_m, 16)
    if len(candidates) == 0:
        return None
    seen = np.flatnonzero(segments_visible(reach, xy_m, grid.centres_m(candidates)))
    if len(seen) == 0 and must_see:
        return None
    k = int(seen[0]) if len(seen) else 0
    return (int(candidates[k, 0]), int(candidates[k, 1])), False


def grid_route(
    world: World,
    start_m: FloatArray,
    goal_m: FloatArray,
    robot_radius_m: float,
    margin_m: float,
    resolution_m: float,
) -> FloatArray | None:
    """The line-of-sight route ``(K, 2)`` [m] from ``start_m`` to ``goal_m``, start included.

    None when the goal is unreachable: it does not fit (inside a solid, or closer than the
    radius to one) or no chain of free cells joins it to the start.
    """
    ws = workspace(world, robot_radius_m, margin_m)
    if not ws.fits(goal_m):
        return None
    grid = grid_map(world, resolution_m)
    free = grid.free(robot_radius_m + margin_m)
    start_end = _end_cell(free, grid, start_m, ws.reach, must_see=False)
    goal_end = _end_cell(free, grid, goal_m, ws.reach, must_see=True)
    if start_end is None or goal_end is None:
        return None
    (start_cell, start_on), (goal_cell, goal_on) = start_end, goal_end
    astar, trace, greedy = _compiled()
    parent = astar(free, start_cell, goal_cell)
    cells = trace(parent, goal_cell[0] * free.shape[1] + goal_cell[1], free.shape[1])
    if len(cells) == 0:
        return None
    points = np.vstack([start_m, grid.centres_m(cells), goal_m])
    first_seen = np.zeros(len(points), dtype=bool)
    last_seen = np.zeros(len(points), dtype=bool)
    if not start_on:
        first_seen = segments_visible(ws.reach, start_m, points)
    if not goal_on:
        last_seen = segments_visible(ws.reach, points, goal_m)
    kept = greedy(
        free, grid.origin_m, resolution_m, points, first_seen, not start_on, last_seen, not goal_on
    )
    return np.asarray(points[kept], dtype=np.float64)


@planners.register("grid")
class GridPlanner:
    """Checkpoints from A* on an occupancy grid, reduced to where the path must turn.

    Cells whose centre keeps ``robot_radius_m + margin_m`` from every known solid are free;
    an 8-connected A* joins the start's cell to the goal's, and a greedy line of sight (from
    each checkpoint, the farthest path cell whose segment crosses only free cells) keeps the
    turning points.  A leg between free-cell samples keeps at least
    ``robot_radius_m + margin_m - 0.83 * resolution_m`` from the solids.

    A start off the free cells (near a wall, in a doorway) starts with a leg to the nearest
    free cell it sees with the radius alone as growth (or to the nearest one, if it is in
    contact); a goal off the free cells must see one.  Moving obstacles are ignored, even
    known ones: the plan is for the static known world.  The grid is cached per world state.

    Args:
        robot_radius_m: the robot's radius [m] (the robot preset's ``radius_m``).
        margin_m: extra clearance the cells keep beyond the radius [m].
        resolution_m: the grid's cell side [m].

    Raises:
        HybridNavError: a parameter is out of range (naming ``planner.<field>``).
    """

    def __init__(
        self, robot_radius_m: float = 0.025, margin_m: float = 0.01, resolution_m: float = 0.01
    ) -> None:
        self.robot_radius_m = check_number("planner.robot_radius_m", robot_radius_m, gt=0.0)
        self.margin_m = check_number("planner.margin_m", margin_m, ge=0.0)
        self.resolution_m = check_number("planner.resolution_m", resolution_m, gt=0.0)

    def plan(self, world: World, start: Pose, goal_xy_m: FloatArray) -> Checkpoints:
        """Checkpoints ``(K, 2)`` [m] from ``start`` to ``goal_xy_m`` on the known ``world``.

        The last checkpoint is exactly ``goal_xy_m``.  An unreachable goal (inside a solid,
        closer than the robot's radius to one, or not connected to the start) gives an empty
        ``(0, 2)`` array rather than an exception: the runtime stops the robot.
        """
        goal = np.asarray(goal_xy_m, dtype=np.float64).reshape(2)
        try:
            route = grid_route(
                world, start.xy_m, goal, self.robot_radius_m, self.margin_m, self.resolution_m
            )
        except HybridNavError as err:
            raise HybridNavError(f"planner.{err}") from None
        if route is None:
            return np.zeros((0, 2))
        checkpoints = route[1:] if len(route) > 1 else goal.reshape(1, 2)
        checkpoints[-1] = goal
        return checkpoints


def shortest_path_length_m(
    world: World,
    start_xy_m: FloatArray,
    goal_xy_m: FloatArray,
    robot_radius_m: float,
    resolution_m: float = 0.005,
) -> float:
    """Length [m] of a near-shortest collision-free path for a disc robot in ``world``.

    Run it on the true world (unknown obstacles included): every present solid counts.  The
    grid A* (no margin, cells grown by the radius alone) gives the route, which line-of-sight
    smoothing pulls taut, so the length lies within a few resolutions of the Euclidean
    shortest path (slightly below it near corners, which a leg may cut by up to
    ``0.83 * resolution_m``).  ``inf`` if there is no path.
    """
    start = np.asarray(start_xy_m, dtype=np.float64).reshape(2)
    goal = np.asarray(goal_xy_m, dtype=np.float64).reshape(2)
    route = grid_route(world, start, goal, robot_radius_m, 0.0, resolution_m)
    if route is None:
        return math.inf
    return float(np.sum(np.linalg.norm(np.diff(route, axis=0), axis=1)))
