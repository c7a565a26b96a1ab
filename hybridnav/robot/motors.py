"""Motors that take finite time to change speed: the nonlinearity the EKM must learn (§2.2).

Scalar functions on plain floats, so the same source runs interpreted (the numpy reference
backend) and compiled by numba (the kernel compiles these very functions).
"""

from __future__ import annotations

import math

LAG = 0
ACCEL = 1
MOTOR_MODELS = {"lag": LAG, "accel": ACCEL}


def motor_step(
    v_mps: float, target_mps: float, dt_s: float, model: int, tau_s: float, accel_mps2: float
) -> tuple[float, float]:
    """Advance one wheel's speed toward ``target_mps`` over ``dt_s``.

    Returns:
        ``(speed at the end [m/s], mean speed over the step [m/s])``; the mean is what the
        wheel actually travels, so integration stays exact for straight motion.
    """
    if model == LAG:
        # first-order lag dv/dt = (target - v) / tau, integrated exactly
        decay = math.exp(-dt_s / tau_s)
        end = target_mps + (v_mps - target_mps) * decay
        mean = target_mps + (v_mps - target_mps) * tau_s * (1.0 - decay) / dt_s
        return end, mean
    gap = target_mps - v_mps
    max_change = accel_mps2 * dt_s
    if abs(gap) <= max_change:
        # reaches the target within the step: ramp for t_r, then hold
        t_ramp = abs(gap) / accel_mps2
        mean = (0.5 * (v_mps + target_mps) * t_ramp + target_mps * (dt_s - t_ramp)) / dt_s
        return target_mps, mean
    end = v_mps + math.copysign(max_change, gap)
    return end, 0.5 * (v_mps + end)


def shape_command(command_mps: float, max_speed_mps: float, resolution_mps: float) -> float:
    """What a motor can be told: saturated at c* and rounded to its resolution (0 = none)."""
    value = min(max(command_mps, -max_speed_mps), max_speed_mps)
    if resolution_mps > 0.0:
        steps = round(value / resolution_mps)
        # rounding must not carry a saturated command past c*: keep the largest step within it
        limit = math.floor(max_speed_mps / resolution_mps + 1e-9)
        value = min(max(steps, -limit), limit) * resolution_mps
    return value
