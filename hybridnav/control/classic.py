"""ClassicReacher: a proportional target reacher, the hand-tuned baseline for the EKM."""

from __future__ import annotations

import math

from hybridnav.errors import check_number
from hybridnav.plugins import reachers
from hybridnav.signals import SensoryInput, WheelSpeeds


@reachers.register("classic")
class ClassicReacher:
    """Turn toward the checkpoint and drive at the speed that would cover it in one tick.

    From u_p = (alpha, d): the turn rate ``heading_gain * alpha / T`` and the forward speed
    ``distance_gain * d / T * max(cos alpha, 0)`` (zero while |alpha| exceeds
    ``turn_in_place_rad``), with T the reach period.  Within c* the turn has priority and the
    forward speed gets what is left: clipping both wheels would keep the speed but lose the
    turn (§2.2).

    Args:
        max_wheel_speed_mps: c*.
        wheel_base_m: axle length.
        reach_period_ms: how long each command is held.
        heading_gain: fraction of the heading error to turn away per tick.
        distance_gain: fraction of the distance to cover per tick.
        turn_in_place_rad: beyond this heading error the robot only turns.
    """

    def __init__(
        self,
        max_wheel_speed_mps: float = 0.16,
        wheel_base_m: float = 0.052,
        reach_period_ms: int = 1024,
        heading_gain: float = 1.0,
        distance_gain: float = 1.0,
        turn_in_place_rad: float = 0.6,
    ) -> None:
        for name, value in (
            ("max_wheel_speed_mps", max_wheel_speed_mps),
            ("wheel_base_m", wheel_base_m),
            ("reach_period_ms", reach_period_ms),
            ("heading_gain", heading_gain),
            ("distance_gain", distance_gain),
            ("turn_in_place_rad", turn_in_place_rad),
        ):
            check_number(f"reacher.{name}", value, gt=0)
        self.max_wheel_speed_mps = max_wheel_speed_mps
        self.wheel_base_m = wheel_base_m
        self.period_s = reach_period_ms / 1000.0
        self.heading_gain = heading_gain
        self.distance_gain = distance_gain
        self.turn_in_place_rad = turn_in_place_rad

    def command(self, u_p: SensoryInput) -> WheelSpeeds:
        """c_p for the checkpoint at u_p."""
        omega = self.heading_gain * u_p.alpha_rad / self.period_s
        forward = 0.0
        if abs(u_p.alpha_rad) < self.turn_in_place_rad:
            forward = (
                self.distance_gain * u_p.d_m / self.period_s * max(math.cos(u_p.alpha_rad), 0.0)
            )
        c_star = self.max_wheel_speed_mps
        half_turn = min(max(0.5 * omega * self.wheel_base_m, -c_star), c_star)
        # the turn has priority: forward speed gets what c* leaves over
        forward = min(forward, c_star - abs(half_turn))
        return WheelSpeeds(forward - half_turn, forward + half_turn)
