"""Differential-drive kinematics over one substep (scalar, numba-compilable)."""

from __future__ import annotations

import math


def drive_step(
    x_m: float,
    y_m: float,
    heading_rad: float,
    left_mps: float,
    right_mps: float,
    dt_s: float,
    wheel_base_m: float,
) -> tuple[float, float, float]:
    """Pose after driving the wheels at constant speeds for ``dt_s``: the exact arc.

    Equal speeds go straight; opposite speeds spin in place; otherwise the robot follows a
    circle of radius ``(L / 2) (v_r + v_l) / (v_r - v_l)`` about its instantaneous centre.
    The heading is returned unwrapped; callers wrap it.
    """
    v = 0.5 * (left_mps + right_mps)
    omega = (right_mps - left_mps) / wheel_base_m
    turn = omega * dt_s
    if abs(turn) < 1e-9:
        # straight (up to O(turn^2)): midpoint heading keeps second-order accuracy
        mid = heading_rad + 0.5 * turn
        return x_m + v * dt_s * math.cos(mid), y_m + v * dt_s * math.sin(mid), heading_rad + turn
    radius = v / omega
    new_heading = heading_rad + turn
    return (
        x_m + radius * (math.sin(new_heading) - math.sin(heading_rad)),
        y_m - radius * (math.cos(new_heading) - math.cos(heading_rad)),
        new_heading,
    )
