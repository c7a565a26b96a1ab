"""ProportionalReacher: turn and drive in proportion to the checkpoint's direction and distance."""

from __future__ import annotations

import math

from hybridnav.signals import SensoryInput, WheelSpeeds


class ProportionalReacher:
    """A P-controller from u_p = (alpha, d) to wheel speeds, scaled to stay within c*.

    Forward speed ``distance_gain * d * max(cos alpha, 0)``, turn rate
    ``heading_gain * alpha``; both wheels are scaled down together if one exceeds c*.

    Args:
        max_wheel_speed_mps: c*, the largest wheel speed [m/s].
        wheel_base_m: axle length [m].
        heading_gain: turn rate per radian of heading error [1/s].
        distance_gain: forward speed per metre of distance [1/s].
    """

    def __init__(
        self,
        max_wheel_speed_mps: float = 0.16,
        wheel_base_m: float = 0.052,
        heading_gain: float = 2.0,
        distance_gain: float = 2.0,
    ) -> None:
        if min(max_wheel_speed_mps, wheel_base_m, heading_gain, distance_gain) <= 0:
            raise ValueError("max_wheel_speed_mps, wheel_base_m and the gains must be > 0")
        self.max_wheel_speed_mps = max_wheel_speed_mps
        self.wheel_base_m = wheel_base_m
        self.heading_gain = heading_gain
        self.distance_gain = distance_gain

    def command(self, u_p: SensoryInput) -> WheelSpeeds:
        """c_p for the checkpoint seen at u_p."""
        forward = self.distance_gain * u_p.d_m * max(math.cos(u_p.alpha_rad), 0.0)
        half_turn = 0.5 * self.heading_gain * u_p.alpha_rad * self.wheel_base_m
        left, right = forward - half_turn, forward + half_turn
        scale = max(abs(left), abs(right)) / self.max_wheel_speed_mps
        if scale > 1.0:
            left, right = left / scale, right / scale
        return WheelSpeeds(left, right)
