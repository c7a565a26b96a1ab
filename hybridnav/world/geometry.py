"""Vectorised geometry over the solids of a world: distances, inside tests and IR ray casts.

Every solid surface is a segment (polygon edges and the bounds) or a circle, flattened into
arrays once per world state so the simulator's kernels can loop over plain numbers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybridnav.signals import FloatArray
from hybridnav.world.model import Obstacle, World

_EPS = 1e-12


@dataclass(frozen=True, slots=True, eq=False)
class SolidGeometry:
    """The static solids of one world state as flat arrays.

    Attributes:
        segments: ``(S, 4)`` surface segments ``(x1, y1, x2, y2)`` [m].
        segment_reflectance: ``(S,)`` IR reflectance of each segment's solid.
        circles: ``(C, 3)`` discs ``(x, y, radius)`` [m].
        circle_reflectance: ``(C,)``.
        polygons: the solid polygons, each ``(P, 2)`` [m], for inside tests.
    """

    segments: FloatArray
    segment_reflectance: FloatArray
    circles: FloatArray
    circle_reflectance: FloatArray
    polygons: tuple[FloatArray, ...]


def polygon_edges(polygon_m: FloatArray) -> FloatArray:
    """Edges of a closed polygon ``(P, 2)`` as ``(P, 4)`` segments."""
    return np.hstack([polygon_m, np.roll(polygon_m, -1, axis=0)])


def solid_geometry(world: World) -> SolidGeometry:
    """Flatten the world's current solids: bounds, walls, closed doorways, present obstacles.

    Moving obstacles are not included: they depend on time (see ``sim``).
    """
    polygons: list[FloatArray] = [w.polygon_m for w in world.walls]
    reflect: list[float] = [w.ir_reflectance for w in world.walls]
    for door in world.doorways:
        if not door.is_open:
            polygons.append(door.polygon_m)
            reflect.append(door.ir_reflectance)
    circles: list[tuple[float, float, float]] = []
    circle_reflect: list[float] = []
    for obstacle in world.obstacles:
        if not obstacle.present:
            continue
        if obstacle.shape == "circle":
            circles.append(
                (float(obstacle.center_m[0]), float(obstacle.center_m[1]), obstacle.radius_m)
            )
            circle_reflect.append(obstacle.ir_reflectance)
        else:
            polygons.append(obstacle.polygon_m)
            reflect.append(obstacle.ir_reflectance)
    segments = [world.bounds.edges()] + [polygon_edges(p) for p in polygons]
    seg_reflect = [np.ones(4)] + [
        np.full(len(p), r) for p, r in zip(polygons, reflect, strict=True)
    ]
    return SolidGeometry(
        segments=np.vstack(segments).astype(np.float64),
        segment_reflectance=np.concatenate(seg_reflect).astype(np.float64),
        circles=np.array(circles, dtype=np.float64).reshape(-1, 3),
        circle_reflectance=np.array(circle_reflect, dtype=np.float64),
        polygons=tuple(polygons),
    )


def point_segment_distance(points_m: FloatArray, segments: FloatArray) -> FloatArray:
    """Distance from each point ``(P, 2)`` to each segment ``(S, 4)``: ``(P, S)`` [m]."""
    p = np.asarray(points_m, dtype=np.float64).reshape(-1, 1, 2)
    a = segments[None, :, 0:2]
    ab = segments[None, :, 2:4] - a
    t = np.clip(np.sum((p - a) * ab, axis=-1) / np.maximum(np.sum(ab * ab, axis=-1), _EPS), 0, 1)
    closest = a + t[..., None] * ab
    return np.asarray(np.linalg.norm(p - closest, axis=-1), dtype=np.float64)


def point_in_polygon(points_m: FloatArray, polygon_m: FloatArray) -> FloatArray:
    """Even-odd rule: whether each point ``(P, 2)`` lies inside ``polygon_m``; ``(P,)`` bool."""
    p = np.asarray(points_m, dtype=np.float64).reshape(-1, 1, 2)
    a = polygon_m[None, :, :]
    b = np.roll(polygon_m, -1, axis=0)[None, :, :]
    straddles = (a[..., 1] > p[..., 1]) != (b[..., 1] > p[..., 1])
    dy = np.where(np.abs(b[..., 1] - a[..., 1]) < _EPS, _EPS, b[..., 1] - a[..., 1])
    x_cross = a[..., 0] + (p[..., 1] - a[..., 1]) * (b[..., 0] - a[..., 0]) / dy
    crossings = np.sum(straddles & (p[..., 0] < x_cross), axis=-1)
    return np.asarray(crossings % 2 == 1)


def clearance(points_m: FloatArray, geometry: SolidGeometry) -> FloatArray:
    """Distance from each point ``(P, 2)`` to the nearest solid surface; ``(P,)`` [m].

    Negative inside a disc; a point inside a polygon still gets its (positive) distance to
    the edges, so callers that care use :func:`inside_solid` too.
    """
    points = np.asarray(points_m, dtype=np.float64).reshape(-1, 2)
    best = point_segment_distance(points, geometry.segments).min(axis=1)
    if len(geometry.circles):
        centre_dist = np.linalg.norm(points[:, None, :] - geometry.circles[None, :, :2], axis=-1)
        best = np.minimum(best, (centre_dist - geometry.circles[None, :, 2]).min(axis=1))
    return np.asarray(best, dtype=np.float64)


def polygon_gap_m(xy_m: FloatArray, polygon_m: FloatArray) -> float:
    """Distance from a point to a solid polygon [m]; 0 inside it."""
    point = np.asarray(xy_m, dtype=np.float64).reshape(1, 2)
    if point_in_polygon(point, polygon_m)[0]:
        return 0.0
    return float(point_segment_distance(point, polygon_edges(polygon_m)).min())


def disc_gap_m(xy_m: FloatArray, center_m: FloatArray, radius_m: float) -> float:
    """Distance from a point to a solid disc [m]; negative inside it."""
    point = np.asarray(xy_m, dtype=np.float64).reshape(2)
    return float(np.hypot(*(point - np.asarray(center_m, dtype=np.float64))) - radius_m)


def obstacle_gap_m(xy_m: FloatArray, obstacle: Obstacle) -> float:
    """Distance from a point to an obstacle's solid, disc or polygon [m] (present or not)."""
    if obstacle.shape == "circle":
        return disc_gap_m(xy_m, obstacle.center_m, obstacle.radius_m)
    return polygon_gap_m(xy_m, obstacle.polygon_m)


def inside_solid(
    points_m: FloatArray, geometry: SolidGeometry, bounds_xy: FloatArray
) -> FloatArray:
    """Whether each point lies inside a solid or outside the bounds; ``(P,)`` bool.

    ``bounds_xy`` is ``(x_min, y_min, x_max, y_max)``.
    """
    points = np.asarray(points_m, dtype=np.float64).reshape(-1, 2)
    x0, y0, x1, y1 = bounds_xy
    outside = (points[:, 0] < x0) | (points[:, 0] > x1) | (points[:, 1] < y0) | (points[:, 1] > y1)
    inside = outside.copy()
    for polygon in geometry.polygons:
        inside |= point_in_polygon(points, polygon)
    if len(geometry.circles):
        centre_dist = np.linalg.norm(points[:, None, :] - geometry.circles[None, :, :2], axis=-1)
        inside |= np.any(centre_dist < geometry.circles[None, :, 2], axis=1)
    return np.asarray(inside)


def ray_segment_distance(
    origins_m: FloatArray, directions: FloatArray, segments: FloatArray
) -> FloatArray:
    """Distance along each unit ray ``(R, 2)`` to each segment ``(S, 4)``; ``(R, S)``, inf on a miss."""
    o = origins_m[:, None, :]
    d = directions[:, None, :]
    a = segments[None, :, 0:2]
    e = segments[None, :, 2:4] - a
    denom = d[..., 0] * e[..., 1] - d[..., 1] * e[..., 0]
    ao = a - o
    safe = np.where(np.abs(denom) < _EPS, np.inf, denom)
    t = (ao[..., 0] * e[..., 1] - ao[..., 1] * e[..., 0]) / safe
    u = (ao[..., 0] * d[..., 1] - ao[..., 1] * d[..., 0]) / safe
    hit = (np.abs(denom) >= _EPS) & (t >= 0) & (u >= 0) & (u <= 1)
    return np.where(hit, t, np.inf)


def ray_circle_distance(
    origins_m: FloatArray, directions: FloatArray, circles: FloatArray
) -> FloatArray:
    """Distance along each unit ray ``(R, 2)`` to each circle ``(C, 3)``; ``(R, C)``, inf on a miss.

    A ray starting inside a disc hits it at distance 0.
    """
    oc = origins_m[:, None, :] - circles[None, :, :2]
    b = np.sum(oc * directions[:, None, :], axis=-1)
    c = np.sum(oc * oc, axis=-1) - circles[None, :, 2] ** 2
    disc = b * b - c
    near = -b - np.sqrt(np.maximum(disc, 0.0))
    t = np.where((disc >= 0) & (near >= 0), near, np.inf)
    return np.where(c <= 0, 0.0, t)


def ray_cast(
    origins_m: FloatArray,
    directions: FloatArray,
    geometry: SolidGeometry,
    extra_circles: FloatArray | None = None,
    extra_reflectance: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """First hit of each unit ray: ``(distance [m], reflectance)``, each ``(R,)``; inf on a miss.

    ``extra_circles`` ``(M, 3)`` adds discs for this cast only (moving obstacles).
    """
    dist = [ray_segment_distance(origins_m, directions, geometry.segments)]
    refl = [geometry.segment_reflectance]
    circles = [geometry.circles]
    circ_refl = [geometry.circle_reflectance]
    if extra_circles is not None and len(extra_circles):
        circles.append(extra_circles)
        circ_refl.append(
            np.ones(len(extra_circles)) if extra_reflectance is None else extra_reflectance
        )
    all_circles = np.vstack(circles)
    if len(all_circles):
        dist.append(ray_circle_distance(origins_m, directions, all_circles))
        refl.append(np.concatenate(circ_refl))
    d = np.hstack(dist)
    r = np.concatenate(refl)
    first = np.argmin(d, axis=1)
    rows = np.arange(len(d))
    return d[rows, first], np.where(np.isfinite(d[rows, first]), r[first], 0.0)


def segments_intersect(s1: FloatArray, s2: FloatArray) -> bool:
    """Whether two segments ``(4,)`` cross at a point interior to both (touching ends excluded)."""
    p, r = s1[:2], s1[2:] - s1[:2]
    q, s = s2[:2], s2[2:] - s2[:2]
    denom = r[0] * s[1] - r[1] * s[0]
    if abs(denom) < _EPS:
        return False
    qp = q - p
    t = (qp[0] * s[1] - qp[1] * s[0]) / denom
    u = (qp[0] * r[1] - qp[1] * r[0]) / denom
    return bool(1e-9 < t < 1 - 1e-9 and 1e-9 < u < 1 - 1e-9)


def polygon_self_intersects(polygon_m: FloatArray) -> bool:
    """Whether any two non-adjacent edges of a closed polygon cross.

    :func:`segments_intersect` over every such pair (the same arithmetic), in numpy blocks of
    edges against the edges after them rather than a Python call per pair: the n**2 / 2 calls
    of a 1000-point polygon would take seconds.
    """
    edges = polygon_edges(np.asarray(polygon_m, dtype=np.float64))
    n = len(edges)
    start, along = edges[:, :2], edges[:, 2:] - edges[:, :2]
    low, high = 1e-9, 1 - 1e-9
    rows = max(1, (1 << 18) // n)
    for first in range(0, n - 2, rows):
        i = np.arange(first, min(first + rows, n - 2))[:, None]
        j = np.arange(first + 2, n)[None, :]
        paired = (j >= i + 2) & ((i != 0) | (j != n - 1))  # non-adjacent edges
        r, s = along[i[:, 0], None, :], along[None, first + 2 :, :]
        denom = r[..., 0] * s[..., 1] - r[..., 1] * s[..., 0]
        qp = start[None, first + 2 :, :] - start[i[:, 0], None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (qp[..., 0] * s[..., 1] - qp[..., 1] * s[..., 0]) / denom
            u = (qp[..., 0] * r[..., 1] - qp[..., 1] * r[..., 0]) / denom
        crossing = (np.abs(denom) >= _EPS) & (low < t) & (t < high) & (low < u) & (u < high)
        if (crossing & paired).any():
            return True
    return False


def signed_area(polygon_m: FloatArray) -> float:
    """Shoelace area: positive for an anticlockwise polygon [m^2]."""
    x, y = polygon_m[:, 0], polygon_m[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def box_polygon(center_m: FloatArray, size_m: FloatArray, angle_rad: float = 0.0) -> FloatArray:
    """An anticlockwise rectangle ``(4, 2)`` of ``size_m = (w, h)`` rotated by ``angle_rad``."""
    w, h = float(size_m[0]) / 2.0, float(size_m[1]) / 2.0
    corners = np.array([[-w, -h], [w, -h], [w, h], [-w, h]])
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    rotated = corners @ np.array([[c, s], [-s, c]]) + np.asarray(center_m, dtype=np.float64)
    return np.asarray(rotated, dtype=np.float64)


def thick_segment_polygon(a_m: FloatArray, b_m: FloatArray, thickness_m: float) -> FloatArray:
    """The rectangle ``(4, 2)`` of a wall from ``a_m`` to ``b_m``, ``thickness_m`` thick.

    Its ends are flat at ``a_m`` and ``b_m``, so a doorway spanning a gap fills it exactly.
    """
    a, b = np.asarray(a_m, dtype=np.float64), np.asarray(b_m, dtype=np.float64)
    length = float(np.linalg.norm(b - a))
    angle = float(np.arctan2(b[1] - a[1], b[0] - a[0]))
    return box_polygon((a + b) / 2.0, np.array([length, thickness_m]), angle)
