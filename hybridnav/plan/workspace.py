"""The planners' shared geometry: the known world's free space for a disc robot.

A disc robot of radius r fits wherever its centre keeps r from every solid, so planners work
on the solids grown by r (the configuration space).  Two growths are kept:

* ``free``, F: the solids (walls, closed doorways, present obstacles) grown by
  ``robot_radius_m + margin_m`` with mitre joins, subtracted from the bounds shrunk by the
  same growth.  Planners route through F; its polygons have few vertices (a grown
  rectangle stays a rectangle), which keeps a cell decomposition small.  Mitre corners
  contain the round ones, so every point of F keeps at least the growth from the solids.
* ``reach``: the solids grown by ``robot_radius_m`` alone, corners bevelled by the line
  tangent to the round corner (tighter than a mitre, and no chord cuts inside the true
  clearance as a polygonised round join's would).  Points and segments in it keep r from
  the solids (less a nanometre, so that a point at exactly r is in): it says where the
  robot can be at all, e.g. for a leg that starts from a pose near a wall, outside F.

Moving obstacles are ignored even when ``known``: a planner plans for the static known
world and leaves moving things to the reactive layer (§2.4).

Both regions are cached per world state, because the runtime replans on a fresh
``World.known()`` object each time, up to every 128 ms tick: the cache key is a fingerprint
of the solid geometry's arrays (plus the growths), so equal worlds share one entry.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import shapely  # type: ignore[import-untyped, unused-ignore]

from hybridnav.signals import FloatArray
from hybridnav.world.geometry import SolidGeometry, clearance, inside_solid, solid_geometry
from hybridnav.world.model import World

QUAD_SEGS = 8
"""Segments per quarter circle when a disc becomes a polygon."""

_ARC_SCALE = 1.0 / math.cos(math.pi / (4 * QUAD_SEGS))
"""Disc radii are scaled by this so the polygon's chords stay outside the circle."""

_REACH_SLACK_M = 1e-9
"""``reach`` grows the solids by this much less than the radius: a point at exactly r is in."""

_CACHE_SIZE = 16


@dataclass(frozen=True, slots=True, eq=False)
class Workspace:
    """Free space of one world state for one robot radius and margin.

    Attributes:
        key: the cache key (geometry fingerprint, radius, margin).
        geometry: the un-grown solids, for exact clearance tests.
        bounds_xy: ``(x_min, y_min, x_max, y_max)`` [m].
        robot_radius_m: the robot's radius r.
        margin_m: the extra growth of ``free`` beyond r.
        free: F, the region the robot's centre may route through (shapely, prepared).
        reach: where the robot's centre keeps r from every solid (shapely, prepared).
    """

    key: bytes
    geometry: SolidGeometry
    bounds_xy: FloatArray
    robot_radius_m: float
    margin_m: float
    free: shapely.Geometry
    reach: shapely.Geometry

    def fits(self, xy_m: FloatArray) -> bool:
        """Whether the robot fits at ``xy_m``: outside every solid, clearance >= r."""
        point = np.asarray(xy_m, dtype=np.float64).reshape(1, 2)
        if contains_point(self.reach, point[0]):
            return True  # the common case; reach is a conservative subset of where it fits
        if inside_solid(point, self.geometry, self.bounds_xy)[0]:
            return False
        return bool(clearance(point, self.geometry)[0] >= self.robot_radius_m)


def fingerprint(world: World) -> bytes:
    """A cheap key for the world's current solids: the bytes of what :func:`solid_geometry` reads.

    Building the key costs a few microseconds, far less than flattening the geometry, so an
    unchanged world is recognised without rebuilding anything.
    """
    b = world.bounds
    parts = [np.array([b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m]).tobytes()]
    solids = [w.polygon_m for w in world.walls]
    solids += [d.polygon_m for d in world.doorways if not d.is_open]
    for obstacle in world.obstacles:
        if obstacle.present and obstacle.shape == "circle":
            solids.append(np.array([*obstacle.center_m, obstacle.radius_m, np.nan]))
        elif obstacle.present:
            solids.append(obstacle.polygon_m)
    for solid in solids:
        # the length marks where one solid ends and the next begins
        parts.append(len(solid).to_bytes(4, "little") + np.ascontiguousarray(solid).tobytes())
    return b"".join(parts)


def polygon_array(polygons_m: tuple[FloatArray, ...]) -> npt.NDArray[np.object_]:
    """Shapely polygons of ``(P, 2)`` vertex arrays, in one call when all P are equal."""
    if len({len(p) for p in polygons_m}) == 1:
        return np.asarray(shapely.polygons(np.stack(polygons_m)), dtype=object)
    return np.array([shapely.Polygon(p) for p in polygons_m], dtype=object)


def grown_solids(geometry: SolidGeometry, growth_m: float, *, bevel: bool) -> shapely.Geometry:
    """The union of every solid polygon and disc grown by ``growth_m`` (bounds excluded).

    Discs become circumscribed polygons.  Polygons keep exact straight sides; their convex
    corners are mitred, or with ``bevel`` cut by the line tangent to the corner's arc (a
    mitre limit of 1), which contains the arc with one vertex more.
    """
    parts = []
    if geometry.polygons:
        limit = 1.0 if bevel else 5.0
        polygons = polygon_array(geometry.polygons)
        parts.append(shapely.buffer(polygons, growth_m, join_style="mitre", mitre_limit=limit))
    if len(geometry.circles):
        centres = shapely.points(geometry.circles[:, :2])
        radii = (geometry.circles[:, 2] + growth_m) * _ARC_SCALE
        parts.append(shapely.buffer(centres, radii, quad_segs=QUAD_SEGS))
    if not parts:
        return shapely.Polygon()
    return shapely.union_all(np.concatenate(parts))


def free_space(
    geometry: SolidGeometry, bounds_xy: FloatArray, growth_m: float, *, bevel: bool = False
) -> shapely.Geometry:
    """The bounds shrunk by ``growth_m`` minus the solids grown by it (may be empty)."""
    x0, y0, x1, y1 = (float(v) for v in bounds_xy)
    if x1 - x0 <= 2 * growth_m or y1 - y0 <= 2 * growth_m:
        return shapely.Polygon()
    inner = shapely.box(x0 + growth_m, y0 + growth_m, x1 - growth_m, y1 - growth_m)
    return shapely.difference(inner, grown_solids(geometry, growth_m, bevel=bevel))


_cache: OrderedDict[bytes, Workspace] = OrderedDict()


def workspace(world: World, robot_radius_m: float, margin_m: float) -> Workspace:
    """The (cached) free space of ``world``'s current solids for this radius and margin."""
    key = fingerprint(world) + np.array([robot_radius_m, margin_m]).tobytes()
    cached = _cache.get(key)
    if cached is not None:
        _cache.move_to_end(key)
        return cached
    geometry = solid_geometry(world)
    b = world.bounds
    bounds_xy = np.array([b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m])
    free = free_space(geometry, bounds_xy, robot_radius_m + margin_m)
    reach = free_space(geometry, bounds_xy, robot_radius_m - _REACH_SLACK_M, bevel=True)
    shapely.prepare(free)
    shapely.prepare(reach)
    ws = Workspace(key, geometry, bounds_xy, robot_radius_m, margin_m, free, reach)
    _cache[key] = ws
    if len(_cache) > _CACHE_SIZE:
        _cache.popitem(last=False)
    return ws


def clear_cache() -> None:
    """Forget every cached workspace (benchmarks time a cold build with it)."""
    _cache.clear()


def segments_visible(
    region: shapely.Geometry, a_m: FloatArray, b_m: FloatArray
) -> npt.NDArray[np.bool_]:
    """Whether each segment ``a -> b`` lies in ``region`` (boundary included); ``(N,)`` bool.

    ``a_m`` and ``b_m`` are ``(N, 2)`` or ``(2,)`` (broadcast) [m].
    """
    a = np.asarray(a_m, dtype=np.float64).reshape(-1, 2)
    b = np.asarray(b_m, dtype=np.float64).reshape(-1, 2)
    coords = np.empty((max(len(a), len(b)), 2, 2))
    coords[:, 0], coords[:, 1] = a, b
    visible = np.asarray(shapely.covers(region, shapely.linestrings(coords)), dtype=bool)
    # GEOS does not cover a zero-length line: test its point instead
    same = (coords[:, 0, 0] == coords[:, 1, 0]) & (coords[:, 0, 1] == coords[:, 1, 1])
    if same.any():
        visible[same] = shapely.intersects_xy(region, coords[same, 0, 0], coords[same, 0, 1])
    return visible


def segment_visible(region: shapely.Geometry, a_m: FloatArray, b_m: FloatArray) -> bool:
    """Whether the segment ``a -> b`` [m] lies in ``region`` (boundary included)."""
    return bool(segments_visible(region, a_m, b_m)[0])


def contains_point(region: shapely.Geometry, xy_m: FloatArray) -> bool:
    """Whether ``xy_m`` [m] lies in ``region`` (boundary included)."""
    return bool(shapely.intersects_xy(region, float(xy_m[0]), float(xy_m[1])))
