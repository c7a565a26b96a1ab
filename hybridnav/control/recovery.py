"""Recovery behaviours: what the robot does when it has stopped getting anywhere.

The stalls seen on floor plans nobody tuned for are one situation: the checkpoint behind the
robot, a wall or an unforeseen box ahead or beside it, and c_p and c_o cancelling (0.7 c_p +
0.3 c_o ~ 1e-4 m/s).  Target reaching and obstacle avoidance are each doing their job; the sum
does nothing.  Nav2 answers with a recovery tree (spin, back up, clear the costmap, replan);
:class:`EscalatingRecovery` is that idea for the paper's architecture: it takes target
reaching's place for a moment, with obstacle avoidance and fusion still acting, and escalates
while the stall persists.
"""

from __future__ import annotations

import math

from hybridnav.errors import check_number
from hybridnav.plugins import recoveries
from hybridnav.signals import RecoveryAction, Stall, WheelSpeeds


@recoveries.register("none")
class NoRecovery:
    """The paper: a stall is left to the reactive layer (and the runtime's no-progress replan)."""

    def recover(self, stall: Stall) -> RecoveryAction | None:
        """None: nothing steps in."""
        del stall
        return None


@recoveries.register("escalating")
class EscalatingRecovery:
    """Turn in place toward the checkpoint, or back off and replan; alternate while it lasts.

    The first stall turns toward the checkpoint if it lies more than ``turn_min_rad`` off the
    heading (the checkpoint behind, a wall ahead: once facing it, target reaching drives away
    from the wall); otherwise, or if turning did not help, the robot backs off ``back_off_m``
    and the planner is asked again with the stalled spot marked (a box in the way: the new
    plan goes round it).  Each further stall without progress takes the other behaviour.

    Args:
        wheel_base_m: the robot's axle length [m], to time a turn.
        speed_mps: the wheel speed of both behaviours [m/s].
        turn_min_rad: a checkpoint farther off the heading than this is turned toward first.
        back_off_m: how far to back off [m].

    Raises:
        HybridNavError: a parameter out of range, naming ``recovery.<field>``.
    """

    def __init__(
        self,
        wheel_base_m: float = 0.052,
        speed_mps: float = 0.08,
        turn_min_rad: float = 0.8,
        back_off_m: float = 0.04,
    ) -> None:
        self.wheel_base_m = check_number("recovery.wheel_base_m", wheel_base_m, gt=0.0)
        self.speed_mps = check_number("recovery.speed_mps", speed_mps, gt=0.0)
        self.turn_min_rad = check_number("recovery.turn_min_rad", turn_min_rad, ge=0.0)
        self.back_off_m = check_number("recovery.back_off_m", back_off_m, gt=0.0)

    def recover(self, stall: Stall) -> RecoveryAction:
        """The behaviour for ``stall``: a turn toward the checkpoint or a back-off and replan."""
        alpha = stall.u_p.alpha_rad
        turn_first = abs(alpha) > self.turn_min_rad
        if (stall.count % 2 == 0) == turn_first:
            return self.turn(alpha)
        return self.back_off()

    def turn(self, alpha_rad: float) -> RecoveryAction:
        """Spin in place by ``alpha_rad`` (anticlockwise positive), timed at ``speed_mps``;
        unfused, since a disc turning in place cannot touch anything."""
        rate_rad_s = 2.0 * self.speed_mps / self.wheel_base_m
        side = math.copysign(self.speed_mps, alpha_rad)
        duration_ms = math.ceil(1000.0 * abs(alpha_rad) / rate_rad_s)
        return RecoveryAction("turn", WheelSpeeds(-side, side), max(duration_ms, 1), unfused=True)

    def back_off(self) -> RecoveryAction:
        """Reverse ``back_off_m`` straight, then replan with the stalled spot marked."""
        duration_ms = math.ceil(1000.0 * self.back_off_m / self.speed_mps)
        command = WheelSpeeds(-self.speed_mps, -self.speed_mps)
        return RecoveryAction("back_off", command, duration_ms, replan=True)
