"""Frozen values passed between modules, in the paper's terms.

Units are in the names; runtime time is integer milliseconds.  Angles pass through
:func:`wrap_angle` so every heading lies in [-pi, pi).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
Checkpoints = FloatArray
"""``(K, 2)`` checkpoint positions [m], the last one being the goal."""

TWO_PI = 2.0 * math.pi


def wrap_angle(angle_rad: Any) -> Any:
    """Wrap an angle [rad], a float or an array, into [-pi, pi)."""
    if isinstance(angle_rad, np.ndarray):
        return (angle_rad + math.pi) % TWO_PI - math.pi
    return (float(angle_rad) + math.pi) % TWO_PI - math.pi


@dataclass(frozen=True, slots=True)
class Pose:
    """Robot pose in the world frame: position [m] and heading [rad] in [-pi, pi)."""

    x_m: float
    y_m: float
    heading_rad: float

    def __post_init__(self) -> None:
        # most headings arrive wrapped already (the backends wrap); skip the work then
        if not -math.pi <= self.heading_rad < math.pi:
            object.__setattr__(self, "heading_rad", wrap_angle(self.heading_rad))

    @property
    def xy_m(self) -> FloatArray:
        """Position as a ``(2,)`` array [m]."""
        return np.array([self.x_m, self.y_m])

    def as_array(self) -> FloatArray:
        """``(3,)`` array ``(x_m, y_m, heading_rad)``."""
        return np.array([self.x_m, self.y_m, self.heading_rad])


@dataclass(frozen=True, slots=True)
class WheelSpeeds:
    """A motor command c = (v_l, v_r) [m/s] of Eqs. 1, 5, 9 and 10."""

    left_mps: float
    right_mps: float

    def as_array(self) -> FloatArray:
        """``(2,)`` array ``(left_mps, right_mps)``."""
        return np.array([self.left_mps, self.right_mps])

    @classmethod
    def from_array(cls, c: Any) -> WheelSpeeds:
        """Build from any length-2 sequence ``(v_l, v_r)`` [m/s]."""
        return cls(float(c[0]), float(c[1]))


STOP = WheelSpeeds(0.0, 0.0)


@dataclass(frozen=True, slots=True)
class SensoryInput:
    """u_p = (alpha, d): a checkpoint's direction [rad] and distance [m] seen from the robot (§2.2)."""

    alpha_rad: float
    d_m: float

    def as_array(self) -> FloatArray:
        """``(2,)`` array ``(alpha_rad, d_m)``."""
        return np.array([self.alpha_rad, self.d_m])


def sensed_point(
    x_m: float,
    y_m: float,
    heading_rad: float,
    point_x_m: float,
    point_y_m: float,
    direction_noise_rad: float,
    distance_noise_rel: float,
    draw_direction: float,
    draw_distance: float,
) -> tuple[float, float]:
    """(alpha [rad], d [m]) of a point seen from a pose, with scaled Gaussian noise.

    Scalar, so the compiled trial loop (:mod:`hybridnav.trials._kernel`) compiles
    this very function; with zero noise it is :func:`egocentric`.
    """
    dx = point_x_m - x_m
    dy = point_y_m - y_m
    alpha = math.atan2(dy, dx) - heading_rad + direction_noise_rad * draw_direction
    # sqrt, not hypot: CPython's hypot and the compiled one round differently
    d = math.sqrt(dx * dx + dy * dy) * (1.0 + distance_noise_rel * draw_distance)
    return (alpha + math.pi) % (2.0 * math.pi) - math.pi, max(d, 0.0)


def egocentric(pose: Pose, xy_m: Any) -> SensoryInput:
    """The point ``xy_m`` as (alpha, d) in the robot's frame at ``pose`` (u_p of §2.2)."""
    alpha, d = sensed_point(
        pose.x_m, pose.y_m, pose.heading_rad, float(xy_m[0]), float(xy_m[1]), 0.0, 0.0, 0.0, 0.0
    )
    return SensoryInput(alpha, d)


@dataclass(frozen=True, slots=True)
class Stall:
    """The robot has stopped getting anywhere: what a recovery behaviour is told.

    Attributes:
        t_ms: when the stall was detected.
        pose: the robot's pose then.
        u_p: the active checkpoint as sensed then.
        ir: ``(n_ir,)`` the IR readings then.
        count: stalls before this one with no progress between (0: the first).
    """

    t_ms: int
    pose: Pose
    u_p: SensoryInput
    ir: FloatArray
    count: int


@dataclass(frozen=True, slots=True)
class RecoveryAction:
    """What a recovery behaviour does about a stall.

    Attributes:
        behaviour: its name, recorded in the trajectory (``turn``, ``back_off``, ...).
        command: the command that stands in for c_p while it lasts (fusion and obstacle
            avoidance still act on it, unless ``unfused``).
        duration_ms: how long it lasts; target reaching resumes after it.
        replan: ask the planner again when it ends, the stalled spot marked on the sensed map.
        unfused: the command goes to the motors as it is, obstacle avoidance left out: a
            disc turning in place touches nothing, and c_o would only fight the turn.
    """

    behaviour: str
    command: WheelSpeeds
    duration_ms: int
    replan: bool = False
    unfused: bool = False


class Observation(NamedTuple):
    """What a module may read at an event (a named tuple: built every 128 ms tick, cheaply).

    Attributes:
        t_ms: simulated time [ms].
        pose: the robot's pose.
        wheels: the wheel speeds the motors actually run at (encoders) [m/s].
        ir: ``(n_ir,)`` IR proximity readings, 0 (nothing within range) to 1023 (contact); read-only.
        contact: whether the robot touched a wall or obstacle since the previous observation.
    """

    t_ms: int
    pose: Pose
    wheels: WheelSpeeds
    ir: FloatArray
    contact: bool
