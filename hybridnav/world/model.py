"""The world model: what a world file describes, as frozen values in SI units.

Walls, closed doorways and polygonal obstacles are all solid polygons; circular obstacles are
discs.  The bounds are solid too: the robot can never leave them.  A world is immutable;
:meth:`World.apply` returns the world after a timed change.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from hybridnav.signals import FloatArray, Pose

ChangeAction = Literal["close", "open", "add", "remove"]


@dataclass(frozen=True, slots=True)
class Bounds:
    """The world's rectangular extent [m]; its edges are solid walls."""

    x_min_m: float
    y_min_m: float
    x_max_m: float
    y_max_m: float

    def contains(self, xy_m: FloatArray, margin_m: float = 0.0) -> bool:
        """Whether a point lies inside the bounds, at least ``margin_m`` from every edge."""
        x, y = float(xy_m[0]), float(xy_m[1])
        return (
            self.x_min_m + margin_m <= x <= self.x_max_m - margin_m
            and self.y_min_m + margin_m <= y <= self.y_max_m - margin_m
        )

    def edges(self) -> FloatArray:
        """The four boundary walls as ``(4, 4)`` segments ``(x1, y1, x2, y2)`` [m]."""
        x0, y0, x1, y1 = self.x_min_m, self.y_min_m, self.x_max_m, self.y_max_m
        return np.array([[x0, y0, x1, y0], [x1, y0, x1, y1], [x1, y1, x0, y1], [x0, y1, x0, y0]])


@dataclass(frozen=True, slots=True, eq=False)
class Wall:
    """A solid wall: a convex polygon ``(P, 2)`` [m], anticlockwise."""

    polygon_m: FloatArray
    ir_reflectance: float = 1.0


@dataclass(frozen=True, slots=True, eq=False)
class Doorway:
    """A named gap in a wall that a timed change can close (filling ``polygon_m``) or open.

    ``center_m`` is the middle of the gap, where a planner puts its checkpoint.
    """

    name: str
    polygon_m: FloatArray
    center_m: FloatArray
    width_m: float
    is_open: bool = True
    ir_reflectance: float = 1.0


@dataclass(frozen=True, slots=True, eq=False)
class Obstacle:
    """A static obstacle: a disc (``radius_m``) or a solid polygon (``polygon_m``).

    ``known`` says whether the planner is told about it (the obstacles of Figs. 7-9 are not);
    ``present`` is false for an obstacle that only appears through an ``add`` change.
    """

    name: str
    shape: Literal["circle", "polygon"]
    center_m: FloatArray
    radius_m: float = 0.0
    polygon_m: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    known: bool = False
    present: bool = True
    ir_reflectance: float = 1.0


@dataclass(frozen=True, slots=True)
class CircularPath:
    """A circle travelled at constant angular speed: centre, radius, direction and phase."""

    center_m: tuple[float, float]
    radius_m: float
    angular_speed_rad_s: float
    anticlockwise: bool = True
    phase_rad: float = 0.0

    def angle_rad(self, t_ms: float | FloatArray) -> float | FloatArray:
        """Angle on the circle at time ``t_ms`` (anticlockwise positive)."""
        sign = 1.0 if self.anticlockwise else -1.0
        angle: float | FloatArray = (
            self.phase_rad + sign * self.angular_speed_rad_s * np.asarray(t_ms) / 1000.0
        )
        return angle

    def position_m(self, t_ms: float | FloatArray) -> FloatArray:
        """Position ``(2,)`` (or ``(T, 2)`` for an array of times) [m] at ``t_ms``."""
        angle = self.angle_rad(t_ms)
        return np.stack(
            [
                self.center_m[0] + self.radius_m * np.cos(angle),
                self.center_m[1] + self.radius_m * np.sin(angle),
            ],
            axis=-1,
        )

    @property
    def period_s(self) -> float:
        """Time for one lap [s]."""
        return 2.0 * math.pi / self.angular_speed_rad_s


@dataclass(frozen=True, slots=True)
class MovingObstacle:
    """A disc of ``radius_m`` moving along ``path`` (e.g. another robot, Fig. 8)."""

    name: str
    radius_m: float
    path: CircularPath
    known: bool = False
    ir_reflectance: float = 1.0


@dataclass(frozen=True, slots=True)
class WorldChange:
    """At ``t_ms``: close or open the doorway, or add or remove the obstacle, named ``target``.

    ``announced``: the planner is told when it happens (Fig. 9's doorway); otherwise only what
    the robot senses can reveal it.
    """

    t_ms: int
    action: ChangeAction
    target: str
    announced: bool = True


@dataclass(frozen=True, slots=True, eq=False)
class World:
    """An environment for one navigation task.

    Attributes:
        name: the world's name (its file stem for shipped worlds).
        bounds: the solid rectangular extent.
        walls, doorways, obstacles, moving_obstacles: what is in it.
        changes: timed changes, sorted by time.
        start: the robot's start pose.
        goal_m: ``(2,)`` goal position [m].
        checkpoints_m: ``(K, 2)`` fixed checkpoints before the goal [m] (may be empty).
        source: the file it was loaded from, for messages.
    """

    name: str
    bounds: Bounds
    start: Pose
    goal_m: FloatArray
    walls: tuple[Wall, ...] = ()
    doorways: tuple[Doorway, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
    moving_obstacles: tuple[MovingObstacle, ...] = ()
    changes: tuple[WorldChange, ...] = ()
    checkpoints_m: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    description: str = ""
    source: str = "<memory>"

    def known(self) -> World:
        """The world as the planner knows it: without unknown obstacles or future changes."""
        return replace(
            self,
            obstacles=tuple(o for o in self.obstacles if o.known),
            moving_obstacles=tuple(o for o in self.moving_obstacles if o.known),
            changes=(),
        )

    def doorway(self, name: str) -> Doorway:
        """The doorway called ``name`` (KeyError if there is none)."""
        for doorway in self.doorways:
            if doorway.name == name:
                return doorway
        raise KeyError(name)

    def apply(self, change: WorldChange) -> World:
        """The world after ``change``: a doorway closed or opened, an obstacle added or removed."""
        if change.action in ("close", "open"):
            is_open = change.action == "open"
            doorways = tuple(
                replace(d, is_open=is_open) if d.name == change.target else d for d in self.doorways
            )
            return replace(self, doorways=doorways)
        present = change.action == "add"
        obstacles = tuple(
            replace(o, present=present) if o.name == change.target else o for o in self.obstacles
        )
        return replace(self, obstacles=obstacles)

    def at(self, t_ms: float) -> World:
        """The world after every timed change at or before ``t_ms`` (its changes kept)."""
        world = self
        for change in self.changes:
            if change.t_ms <= t_ms:
                world = world.apply(change)
        return world

    def fixed_checkpoints(self) -> FloatArray:
        """The world file's checkpoints followed by the goal: ``(K + 1, 2)`` [m]."""
        return np.vstack([self.checkpoints_m.reshape(-1, 2), self.goal_m.reshape(1, 2)])
