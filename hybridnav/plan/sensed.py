"""The sensed map: what the IR sensors have shown, entering the planner's known world.

The paper's planner knows only the world it was given; an obstacle nobody told it about is
left to the reactive layer, and if that layer stalls, replanning returns the same checkpoints
(§4 names the limit).  :class:`SensedGrid` takes the paper's integration of the deliberative and
reactive modules a step further, after Nav2's costmap obstacle layer: every IR reading above a
threshold is turned back into the point it came from, points the planner already knows of (its
walls, within a tolerance) are dropped, and the rest mark cells of an occupancy grid.  The
planner then plans on the known world plus the marked cells as obstacles, and a doorway with a
mark inside it as closed.

Marks are kept while they are seen: a ray that now passes through a marked cell clears it, and a
mark not seen for ``forget_after_ms`` is forgotten, so a moving obstacle does not wall off the
room it crossed.  A stalled spot (:meth:`SensedGrid.mark`) is held longer, ``stall_hold_ms``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import numpy.typing as npt
import shapely  # type: ignore[import-untyped, unused-ignore]

from hybridnav.errors import check_number
from hybridnav.plugins import sensed_maps
from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import FloatArray, Pose
from hybridnav.world.geometry import SolidGeometry, clearance, solid_geometry
from hybridnav.world.model import Doorway, Obstacle, World


def ir_points(
    origins_m: FloatArray,
    directions: FloatArray,
    ir: FloatArray,
    range_m: float,
    max_reading: float,
) -> FloatArray:
    """``(n_ir, 2)`` where each reading says the surface is [m], along the rays leaving the
    body at ``origins_m`` in ``directions`` (world frame, :meth:`RobotSpec.ir_rays`).

    The inverse of :func:`hybridnav.robot.ir.ir_reading` for reflectance 1: the reading falls
    linearly from ``max_reading`` at the body's surface to 0 at ``range_m``.  A darker surface
    reads lower and so is placed farther than it is; a reading of 0 gives the ray's end.
    """
    distance = range_m * (1.0 - np.clip(ir / max_reading, 0.0, 1.0))
    return np.asarray(origins_m + distance[:, None] * directions, dtype=np.float64)


_BUCKET = 8
"""Marks are bucketed in blocks of this many cells a side, to skip clearing far from any."""


@sensed_maps.register("none")
class NoSensedMap:
    """The paper's planner: it knows the world file's known part and the announced changes."""

    def reset(self, robot: RobotSpec) -> None:
        """Nothing to forget."""
        del robot

    def observe(self, belief: World, pose: Pose, ir: FloatArray, now_ms: int) -> bool:
        """Nothing is ever new."""
        del belief, pose, ir, now_ms
        return False

    def mark(self, points_m: FloatArray, now_ms: int) -> None:
        """Marks nothing."""
        del points_m, now_ms

    def known_world(self, belief: World, now_ms: int) -> World:
        """``belief`` as it is."""
        del now_ms
        return belief


@sensed_maps.register("grid")
class SensedGrid:
    """An occupancy grid of the IR hits the planner did not know of.

    Args:
        resolution_m: the grid's cell size [m]; a marked cell becomes a square obstacle.
        detect_fraction: a reading above this fraction of full scale is a hit (0.1: the
            surface is within 90 % of the sensors' range).
        known_tolerance_m: a hit this close to a solid the planner knows is no news.
        forget_after_ms: a mark not seen again for this long is forgotten.
        stall_hold_ms: how long a marked stalled spot is held (0: stalled spots are not
            marked).

    Raises:
        HybridNavError: a parameter out of range, naming ``sensed_map.<field>``.
    """

    def __init__(
        self,
        resolution_m: float = 0.01,
        detect_fraction: float = 0.1,
        known_tolerance_m: float = 0.012,
        forget_after_ms: int = 10240,
        stall_hold_ms: int = 30720,
    ) -> None:
        self.resolution_m = check_number("sensed_map.resolution_m", resolution_m, gt=0.0)
        self.detect_fraction = check_number(
            "sensed_map.detect_fraction", detect_fraction, gt=0.0, le=0.99
        )
        self.known_tolerance_m = check_number(
            "sensed_map.known_tolerance_m", known_tolerance_m, ge=0.0
        )
        self.forget_after_ms = int(
            check_number("sensed_map.forget_after_ms", forget_after_ms, gt=0, integer=True)
        )
        self.stall_hold_ms = int(
            check_number("sensed_map.stall_hold_ms", stall_hold_ms, ge=0, integer=True)
        )
        self._marks: dict[tuple[int, int], int] = {}
        """sensed cell -> the time it is kept until [ms]"""
        self._held: dict[tuple[int, int], int] = {}
        """stalled-spot cell -> the time it is held until [ms] (rays do not clear it)"""
        self._closed: set[str] = set()
        """doorways found closed (each asks for a replan once)"""
        self._buckets: set[tuple[int, int]] = set()
        """the blocks of _BUCKET x _BUCKET cells that hold (or held) a mark: where to clear"""
        self._robot: RobotSpec | None = None
        self._belief: World | None = None
        self._known: dict[tuple[int, int], bool] = {}
        """cell -> whether it lies within known_tolerance_m of a solid of _belief"""
        self._geometry: SolidGeometry | None = None
        self._doors: list[tuple[Doorway, FloatArray]] = []
        """_belief's open doorways, each with its gap's box grown by a cell"""

    def reset(self, robot: RobotSpec) -> None:
        """A new run: no marks; the sensors of ``robot``."""
        self._robot = robot
        self._marks, self._held, self._closed, self._buckets = {}, {}, set(), set()
        self._belief = None

    def _believe(self, belief: World) -> None:
        """What the planner knows changed (or a run began): forget what was derived from it."""
        r = self.resolution_m
        self._belief, self._geometry, self._known = belief, solid_geometry(belief), {}
        self._doors = [
            (d, np.array([*(d.polygon_m.min(axis=0) - r), *(d.polygon_m.max(axis=0) + r)]))
            for d in belief.doorways
            if d.is_open
        ]

    def _cells(self, points_m: FloatArray) -> list[tuple[int, int]]:
        cells = np.floor(points_m / self.resolution_m).astype(np.int64)
        return list(map(tuple, cells.tolist()))

    def observe(self, belief: World, pose: Pose, ir: FloatArray, now_ms: int) -> bool:
        """Mark the hits the planner does not know of, clear the marks the rays pass through;
        whether a hit lies in a doorway ``belief`` has open (found closed: replan now).

        Other obstacles found wait for the next replan (a stall's, say): replanning round
        every box the robot glimpses, as Nav2 does, measured worse here than leaving a box
        to obstacle avoidance, which rounds a small one smoothly (Fig. 7's path ratio went
        from 1.15 to 1.38 over 20 seeds).
        """
        robot = self._robot
        assert robot is not None, "reset() first"
        hit = ir > self.detect_fraction * robot.ir_max_reading
        any_hit = bool(hit.any())
        near_marks = self._near_marks(pose) or self._near_closed(pose)
        if not any_hit and not near_marks:
            return False
        if belief is not self._belief:
            self._believe(belief)
        origins, directions = robot.ir_rays(pose.x_m, pose.y_m, pose.heading_rad)
        points = ir_points(origins, directions, ir, robot.ir_range_m, robot.ir_max_reading)
        if near_marks:
            self._clear_along(origins, directions, points, hit)
        if not any_hit:
            return False
        points = points[hit]
        cells = self._cells(points)
        unknown = [c not in self._known for c in cells]
        if any(unknown):
            # each cell is tested against the known solids once per state of them
            fresh = points[np.array(unknown)]
            assert self._geometry is not None
            near = clearance(fresh, self._geometry) <= self.known_tolerance_m
            for cell, is_near in zip(self._cells(fresh), near.tolist(), strict=True):
                self._known.setdefault(cell, is_near)
        new = [k for k, cell in enumerate(cells) if not self._known[cell]]
        if not new:
            return False
        keep_until = now_ms + self.forget_after_ms
        for k in new:
            cell = cells[k]
            self._marks[cell] = max(keep_until, self._marks.get(cell, 0))
            self._buckets.add((cell[0] // _BUCKET, cell[1] // _BUCKET))
        return self._found_closed(points[new])

    def _near_marks(self, pose: Pose) -> bool:
        """Whether a mark may lie within the IR range of the robot at ``pose``."""
        if not self._marks:
            return False
        span = self.resolution_m * _BUCKET
        bx, by = int(pose.x_m // span), int(pose.y_m // span)
        buckets = self._buckets
        return any((bx + i, by + j) in buckets for i in (-1, 0, 1) for j in (-1, 0, 1))

    def _near_closed(self, pose: Pose) -> bool:
        """Whether a doorway found closed lies within the IR range of the robot at ``pose``."""
        reach_m = 3.0 * (self._robot.ir_range_m if self._robot else 0.05)
        return any(
            door.name in self._closed and math.dist(pose.xy_m, door.center_m) < reach_m
            for door, _ in self._doors
        )

    def _found_closed(self, points_m: FloatArray) -> bool:
        """Whether a point lies within a cell of an open doorway's gap not found closed yet;
        such a doorway is remembered."""
        found = False
        for door, box in self._doors:
            if door.name in self._closed:
                continue
            near = (points_m >= box[:2]).all(axis=1) & (points_m <= box[2:]).all(axis=1)
            if not near.any():
                continue
            gap = shapely.Polygon(door.polygon_m).buffer(self.resolution_m)
            if shapely.intersects_xy(gap, points_m[near, 0], points_m[near, 1]).any():
                self._closed.add(door.name)
                found = True
        return found

    def _clear_along(
        self,
        origins: FloatArray,
        directions: FloatArray,
        ends: FloatArray,
        hit: npt.NDArray[np.bool_],
    ) -> None:
        """Unmark the cells the rays crossed short of what they hit (free, as seen now)."""
        robot = self._robot
        assert robot is not None
        # samples every quarter cell (a diagonal ray clips cell corners), stopping a cell
        # short of the hit
        length = np.linalg.norm(ends - origins, axis=1) - np.where(hit, self.resolution_m, 0.0)
        along = np.arange(0.0, robot.ir_range_m, 0.25 * self.resolution_m)
        inside = along[None, :] < length[:, None]
        samples = origins[:, None, :] + along[None, :, None] * directions[:, None, :]
        free = samples[inside]
        for cell in set(self._cells(free)):
            self._marks.pop(cell, None)
        for door, box in self._doors:  # a ray through a doorway found closed: open again
            if door.name not in self._closed:
                continue
            near = (free >= box[:2]).all(axis=1) & (free <= box[2:]).all(axis=1)
            if (
                near.any()
                and shapely.intersects_xy(
                    shapely.Polygon(door.polygon_m), free[near, 0], free[near, 1]
                ).any()
            ):
                self._closed.discard(door.name)

    def mark(self, points_m: FloatArray, now_ms: int) -> None:
        """Mark ``points_m`` solid for ``stall_hold_ms`` (0: not at all)."""
        if not self.stall_hold_ms:
            return
        for cell in self._cells(np.asarray(points_m, dtype=np.float64).reshape(-1, 2)):
            self._held[cell] = max(now_ms + self.stall_hold_ms, self._held.get(cell, 0))

    def marked_cells(self, now_ms: int) -> list[tuple[int, int]]:
        """The cells marked at ``now_ms``, sensed or held (those forgotten are dropped)."""
        self._marks = {cell: t for cell, t in self._marks.items() if t >= now_ms}
        self._held = {cell: t for cell, t in self._held.items() if t >= now_ms}
        self._buckets = {(i // _BUCKET, j // _BUCKET) for i, j in self._marks}
        return sorted(self._marks.keys() | self._held.keys())

    def known_world(self, belief: World, now_ms: int) -> World:
        """``belief`` with the marked cells as obstacles (adjacent cells merged into one
        polygon) and every open doorway found closed (a mark inside it, now or before, and no
        ray through it since) closed."""
        cells = self.marked_cells(now_ms)
        if not cells and not self._closed:
            return belief
        r = self.resolution_m
        corners = np.array(cells, dtype=np.float64).reshape(-1, 2) * r
        boxes = shapely.box(corners[:, 0], corners[:, 1], corners[:, 0] + r, corners[:, 1] + r)
        centres = corners + r / 2.0
        doorways = []
        in_doorway = np.zeros(len(cells), dtype=bool)
        for door in belief.doorways:
            if door.is_open:
                gap = shapely.Polygon(door.polygon_m).buffer(r)
                inside = shapely.intersects_xy(gap, centres[:, 0], centres[:, 1])
                in_doorway |= inside
                if inside.any() or door.name in self._closed:
                    door = replace(door, is_open=False)  # found closed
            doorways.append(door)
        found = [
            Obstacle(
                name=f"sensed{i}",
                shape="polygon",
                center_m=np.array(part.centroid.coords[0]),
                polygon_m=np.array(part.exterior.coords[:-1]),
                known=True,
            )
            for i, part in enumerate(_parts(shapely.union_all(boxes[~in_doorway])))
        ]
        return replace(belief, doorways=tuple(doorways), obstacles=(*belief.obstacles, *found))


def _parts(geometry: shapely.Geometry) -> list[shapely.Polygon]:
    """The polygons of a union of cells (none if it is empty)."""
    if geometry.is_empty:
        return []
    return [p for p in shapely.get_parts(geometry) if p.geom_type == "Polygon"]
