"""RobotSpec: the body, motors, IR sensors and noise of a differential-drive robot.

The defaults are the paper's Khepera (radius 25 mm) with the Webots Khepera sensor layout.
Both simulator backends and the controllers read the same spec, so a radius or c* is stated
once (``conf/robot/khepera.yaml``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Literal

import numpy as np

from hybridnav.errors import HybridNavError, check_number, reject_unknown_keys
from hybridnav.robot import khepera
from hybridnav.signals import FloatArray

MotorModel = Literal["lag", "accel"]


@dataclass(frozen=True, slots=True)
class RobotSpec:
    """A differential-drive robot.

    Attributes:
        radius_m: body radius, the collision disc.
        wheel_base_m: distance between the wheels (axle length).
        wheel_radius_m: wheel radius (used by physics backends).
        max_wheel_speed_mps: c*, the largest wheel speed the motors deliver (Eq. 5).
        motor_model: ``lag`` (first order, ``motor_time_constant_s``) or ``accel``
            (speed ramps at ``max_accel_mps2``): the finite time a motor needs to change speed.
        motor_time_constant_s: tau of the first-order lag.
        max_accel_mps2: the acceleration limit of the ``accel`` model.
        command_resolution_mps: wheel commands are rounded to multiples of this (the real
            Khepera's unit is 8 mm/s); 0 leaves them continuous.
        noise: master switch; false turns every noise source below off.
        motor_noise_rel: relative Gaussian noise on each wheel's speed, drawn per command held.
        ir_positions_m: ``(n_ir, 2)`` sensor positions in the body frame (x forward, y left).
        ir_headings_deg: ``(n_ir,)`` sensor axis directions in the body frame.
        ir_range_m: readings fall linearly from ``ir_max_reading`` at contact to 0 at this range.
        ir_max_reading: the reading at contact with a surface of reflectance 1.
        ir_noise_rel: readings get uniform relative noise of up to this fraction.
        checkpoint_direction_noise_rad: Gaussian noise on the sensed checkpoint direction alpha.
        checkpoint_distance_noise_rel: relative Gaussian noise on the sensed checkpoint distance d.
    """

    radius_m: float = khepera.BODY_RADIUS_M
    wheel_base_m: float = khepera.WHEEL_BASE_M
    wheel_radius_m: float = khepera.WHEEL_RADIUS_M
    max_wheel_speed_mps: float = khepera.MAX_WHEEL_SPEED_MPS
    motor_model: MotorModel = "lag"
    motor_time_constant_s: float = 0.2
    max_accel_mps2: float = 0.8
    command_resolution_mps: float = 0.0
    noise: bool = True
    motor_noise_rel: float = 0.02
    ir_positions_m: tuple[tuple[float, float], ...] = khepera.IR_POSITIONS_M
    ir_headings_deg: tuple[float, ...] = khepera.IR_HEADINGS_DEG
    ir_range_m: float = 0.05
    ir_max_reading: float = 1023.0
    ir_noise_rel: float = 0.01
    checkpoint_direction_noise_rad: float = 0.01
    checkpoint_distance_noise_rel: float = 0.01
    _ir_rays: tuple[FloatArray, FloatArray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "ir_positions_m", tuple(tuple(map(float, p)) for p in self.ir_positions_m)
        )
        object.__setattr__(self, "ir_headings_deg", tuple(map(float, self.ir_headings_deg)))
        self._validate()
        object.__setattr__(self, "_ir_rays", _ray_starts(self))

    def _validate(self) -> None:
        positive = (
            "radius_m",
            "wheel_base_m",
            "wheel_radius_m",
            "max_wheel_speed_mps",
            "motor_time_constant_s",
            "max_accel_mps2",
            "ir_range_m",
            "ir_max_reading",
        )
        for name in positive:
            check_number(f"robot.{name}", getattr(self, name), gt=0)
        non_negative = (
            "command_resolution_mps",
            "motor_noise_rel",
            "ir_noise_rel",
            "checkpoint_direction_noise_rad",
            "checkpoint_distance_noise_rel",
        )
        for name in non_negative:
            check_number(f"robot.{name}", getattr(self, name), ge=0)
        if not isinstance(self.noise, bool):
            raise HybridNavError(f"robot.noise: must be true or false, got {self.noise!r}")
        if self.motor_model not in ("lag", "accel"):
            raise HybridNavError(
                f"robot.motor_model: must be 'lag' or 'accel', got {self.motor_model!r}"
            )
        if len(self.ir_positions_m) != len(self.ir_headings_deg) or any(
            len(p) != 2 for p in self.ir_positions_m
        ):
            raise HybridNavError(
                "robot.ir_positions_m: needs one [x, y] per entry of robot.ir_headings_deg"
            )

    @classmethod
    def from_mapping(cls, params: dict[str, Any], where: str = "robot") -> RobotSpec:
        """Build from a config mapping, naming an unknown key and its nearest valid one."""
        reject_unknown_keys(params, [f.name for f in fields(cls) if f.init], where)
        return cls(**params)

    @property
    def n_ir(self) -> int:
        """Number of IR sensors."""
        return len(self.ir_headings_deg)

    @property
    def ir_origins_body_m(self) -> FloatArray:
        """``(n_ir, 2)`` where each IR ray leaves the body disc, in the body frame [m]."""
        return self._ir_rays[0]

    @property
    def ir_directions_body(self) -> FloatArray:
        """``(n_ir, 2)`` unit sensor axes in the body frame."""
        return self._ir_rays[1]

    def ir_rays(self, x_m: float, y_m: float, heading_rad: float) -> tuple[FloatArray, FloatArray]:
        """``(n_ir, 2)`` where each IR ray leaves the body and ``(n_ir, 2)`` its unit
        direction, in the world frame, for the robot at ``(x_m, y_m, heading_rad)``."""
        c, s = math.cos(heading_rad), math.sin(heading_rad)
        rotation = np.array([[c, -s], [s, c]])
        origins = self.ir_origins_body_m @ rotation.T + (x_m, y_m)
        return origins, self.ir_directions_body @ rotation.T

    def noise_scale(self) -> float:
        """1.0 with noise on, 0.0 with the master switch off."""
        return 1.0 if self.noise else 0.0


def _ray_starts(spec: RobotSpec) -> tuple[FloatArray, FloatArray]:
    # Readings are 1023 at contact, so distance is measured from where the sensor's axis
    # leaves the body disc, not from the sensor itself (which sits slightly outside it).
    positions = np.array(spec.ir_positions_m, dtype=np.float64).reshape(-1, 2)
    angles = np.radians(np.array(spec.ir_headings_deg, dtype=np.float64))
    directions = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    s_dot_u = np.sum(positions * directions, axis=1)
    disc = s_dot_u**2 - np.sum(positions**2, axis=1) + spec.radius_m**2
    t_exit = np.where(disc >= 0, -s_dot_u + np.sqrt(np.maximum(disc, 0.0)), 0.0)
    return positions + t_exit[:, None] * directions, directions
