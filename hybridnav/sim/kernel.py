"""The kinematic backend's compiled loop (numba): motors, drive, collisions and IR in one call.

Imported only when a :class:`~hybridnav.sim.kinematic.KinematicBackend` first advances with
``engine: numba``, so ``hnav --help`` never loads numba.  It compiles the scalar model
functions of :mod:`hybridnav.robot` themselves; the collision and ray loops mirror the
vectorised numpy reference in :mod:`hybridnav.sim.kinematic`, and a test checks they agree.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numba import njit

from hybridnav._numba_cache import drop_stale_cache
from hybridnav.robot.ir import ir_reading
from hybridnav.robot.kinematics import drive_step
from hybridnav.robot.motors import LAG, motor_step, shape_command
from hybridnav.sim.params import (
    P_ACCEL,
    P_IR_MAX,
    P_IR_NOISE,
    P_IR_RANGE,
    P_MAX_SPEED,
    P_MOTOR_MODEL,
    P_MOTOR_NOISE,
    P_RADIUS,
    P_RESOLUTION,
    P_SLIDE,
    P_TAU,
    P_WHEEL_BASE,
)

_HERE = Path(__file__).resolve()
drop_stale_cache(
    __file__,
    [
        _HERE,
        _HERE.parent / "params.py",
        *(_HERE.parents[1] / "robot" / f for f in ("motors.py", "kinematics.py", "ir.py")),
    ],
)
_motor_step = njit(cache=True)(motor_step)
_shape_command = njit(cache=True)(shape_command)
_drive_step = njit(cache=True)(drive_step)
_ir_reading = njit(cache=True)(ir_reading)

_TOL_M = 1e-9


_NO_MOVING = np.zeros((0, 7))
_NO_SEGMENTS = np.zeros((0, 4))
_NO_CIRCLES = np.zeros((0, 3))


@njit(cache=True)
def _nearest(x, y, t_s, segments, circles, moving):
    """Smallest surface distance from (x, y) and the unit normal pointing away from it."""
    best = np.inf
    nx = 0.0
    ny = 0.0
    for i in range(segments.shape[0]):
        ax, ay, bx, by = segments[i, 0], segments[i, 1], segments[i, 2], segments[i, 3]
        ex, ey = bx - ax, by - ay
        length2 = ex * ex + ey * ey
        t = ((x - ax) * ex + (y - ay) * ey) / max(length2, 1e-24)
        t = min(max(t, 0.0), 1.0)
        dx, dy = x - (ax + t * ex), y - (ay + t * ey)
        dist = math.sqrt(dx * dx + dy * dy)
        if dist < best:
            best = dist
            nx, ny = dx / max(dist, 1e-12), dy / max(dist, 1e-12)
    for i in range(circles.shape[0]):
        dx, dy = x - circles[i, 0], y - circles[i, 1]
        centre = math.sqrt(dx * dx + dy * dy)
        dist = centre - circles[i, 2]
        if dist < best:
            best = dist
            nx, ny = dx / max(centre, 1e-12), dy / max(centre, 1e-12)
    for i in range(moving.shape[0]):
        angle = moving[i, 4] + moving[i, 3] * t_s
        dx = x - (moving[i, 0] + moving[i, 2] * math.cos(angle))
        dy = y - (moving[i, 1] + moving[i, 2] * math.sin(angle))
        centre = math.sqrt(dx * dx + dy * dy)
        dist = centre - moving[i, 5]
        if dist < best:
            best = dist
            nx, ny = dx / max(centre, 1e-12), dy / max(centre, 1e-12)
    return best, nx, ny


@njit(cache=True)
def _clear(x, y, t_s, radius, segments, circles, moving):
    """Whether a disc of ``radius`` at (x, y) touches nothing: the fast path of every substep.

    Squared distances and an early exit; :func:`_nearest` does the full work only on contact.
    """
    limit = radius - _TOL_M
    limit2 = limit * limit
    for i in range(segments.shape[0]):
        ax, ay = segments[i, 0], segments[i, 1]
        ex, ey = segments[i, 2] - ax, segments[i, 3] - ay
        t = ((x - ax) * ex + (y - ay) * ey) / max(ex * ex + ey * ey, 1e-24)
        t = min(max(t, 0.0), 1.0)
        dx, dy = x - (ax + t * ex), y - (ay + t * ey)
        if dx * dx + dy * dy < limit2:
            return False
    for i in range(circles.shape[0]):
        dx, dy = x - circles[i, 0], y - circles[i, 1]
        reach = limit + circles[i, 2]
        if dx * dx + dy * dy < reach * reach:
            return False
    for i in range(moving.shape[0]):
        angle = moving[i, 4] + moving[i, 3] * t_s
        dx = x - (moving[i, 0] + moving[i, 2] * math.cos(angle))
        dy = y - (moving[i, 1] + moving[i, 2] * math.sin(angle))
        reach = limit + moving[i, 5]
        if dx * dx + dy * dy < reach * reach:
            return False
    return True


@njit(cache=True)
def _static_clear(x, y, radius, segments, circles):
    return _clear(x, y, 0.0, radius, segments, circles, np.zeros((0, 7)))


@njit(cache=True)
def _push_out(state, t_s, radius, segments, circles, moving):
    """A moving obstacle that runs into the robot pushes it, unless a wall is in the way."""
    pushed = False
    for i in range(moving.shape[0]):
        angle = moving[i, 4] + moving[i, 3] * t_s
        dx = state[0] - (moving[i, 0] + moving[i, 2] * math.cos(angle))
        dy = state[1] - (moving[i, 1] + moving[i, 2] * math.sin(angle))
        centre = math.sqrt(dx * dx + dy * dy)
        depth = radius + moving[i, 5] - centre
        if depth > 0.0:
            pushed = True
            ux, uy = dx / max(centre, 1e-12), dy / max(centre, 1e-12)
            px, py = state[0] + depth * ux, state[1] + depth * uy
            if _static_clear(px, py, radius, segments, circles):
                state[0], state[1] = px, py
    return pushed


@njit(cache=True)
def advance_kernel(
    state,
    target,
    n_substeps,
    dt_s,
    t0_s,
    motor_model,
    tau_s,
    accel_mps2,
    wheel_base_m,
    radius_m,
    slide,
    segments,
    circles,
    moving,
):
    """Advance ``state = [x, y, heading, v_l, v_r]`` in place; return whether it touched.

    When the static solids are further away than the robot can travel in the whole call, the
    substeps skip them and check only the moving discs: the same result, several times faster
    in open space.
    """
    contact = False
    # wheel speeds move monotonically from where they are toward the target in both motor
    # models, so the larger of the two bounds the centre's speed over the call
    bound_mps = max(abs(state[3]), abs(state[4]), abs(target[0]), abs(target[1]))
    reach_m = bound_mps * n_substeps * dt_s + 1e-6
    static_gap, _, _ = _nearest(state[0], state[1], t0_s, segments, circles, _NO_MOVING)
    if static_gap - radius_m > reach_m:
        segments, circles = segments[:0], circles[:0]
    # the same arithmetic as motor_step and drive_step, in the same order (so the same bits),
    # with what does not change between substeps taken out of the loop: the lag's decay and
    # the sine and cosine of the heading, which each substep's arc ends on and the next
    # starts from (a third of the time of a training trial went to these)
    nothing_near = segments.shape[0] == 0 and circles.shape[0] == 0 and moving.shape[0] == 0
    lag = motor_model == LAG
    decay = math.exp(-dt_s / tau_s) if lag else 0.0
    kept = 1.0 - decay
    sin_h, cos_h = math.sin(state[2]), math.cos(state[2])
    for k in range(n_substeps):
        t_s = t0_s + (k + 1) * dt_s
        if lag:
            gap_left, gap_right = state[3] - target[0], state[4] - target[1]
            left = target[0] + gap_left * decay
            right = target[1] + gap_right * decay
            mean_left = target[0] + gap_left * tau_s * kept / dt_s
            mean_right = target[1] + gap_right * tau_s * kept / dt_s
        else:
            left, mean_left = _motor_step(state[3], target[0], dt_s, motor_model, tau_s, accel_mps2)
            right, mean_right = _motor_step(
                state[4], target[1], dt_s, motor_model, tau_s, accel_mps2
            )
        if moving.shape[0] > 0 and _push_out(state, t_s, radius_m, segments, circles, moving):
            contact = True
        v = 0.5 * (mean_left + mean_right)
        turn = (mean_right - mean_left) / wheel_base_m * dt_s
        if abs(turn) < 1e-9:
            x, y, heading = _drive_step(
                state[0], state[1], state[2], mean_left, mean_right, dt_s, wheel_base_m
            )
            sin_h, cos_h = math.sin(heading), math.cos(heading)
        else:
            radius = v / ((mean_right - mean_left) / wheel_base_m)
            heading = state[2] + turn
            sin_new, cos_new = math.sin(heading), math.cos(heading)
            x = state[0] + radius * (sin_new - sin_h)
            y = state[1] - radius * (cos_new - cos_h)
            sin_h, cos_h = sin_new, cos_new
        if nothing_near or _clear(x, y, t_s, radius_m, segments, circles, moving):
            state[0], state[1] = x, y
        else:
            dist, _, _ = _nearest(x, y, t_s, segments, circles, moving)
            contact = True
            # the normal where the robot is now: a move along the tangent of a flat face or
            # of a corner's circle never gets closer to it
            here, nx, ny = _nearest(state[0], state[1], t_s, segments, circles, moving)
            if dist > here:
                # already overlapping (a doorway closed on it): let it back out
                state[0], state[1] = x, y
            elif slide:
                mx, my = x - state[0], y - state[1]
                into = mx * nx + my * ny
                if into < 0.0:
                    sx, sy = x - into * nx, y - into * ny
                    if _clear(sx, sy, t_s, radius_m, segments, circles, moving):
                        state[0], state[1] = sx, sy
        state[2] = heading
        state[3], state[4] = left, right
    state[2] = (state[2] + math.pi) % (2.0 * math.pi) - math.pi
    return contact


@njit(cache=True)
def ir_kernel(
    state,
    origins_body,
    directions_body,
    t_s,
    segments,
    segment_reflectance,
    circles,
    circle_reflectance,
    moving,
    range_m,
    max_reading,
    noise_rel,
    out,
):
    """Cast each sensor's ray and write its reading into ``out``."""
    c, s = math.cos(state[2]), math.sin(state[2])
    for k in range(origins_body.shape[0]):
        ox = state[0] + c * origins_body[k, 0] - s * origins_body[k, 1]
        oy = state[1] + s * origins_body[k, 0] + c * origins_body[k, 1]
        dx = c * directions_body[k, 0] - s * directions_body[k, 1]
        dy = s * directions_body[k, 0] + c * directions_body[k, 1]
        best = np.inf
        refl = 0.0
        for i in range(segments.shape[0]):
            ax, ay = segments[i, 0], segments[i, 1]
            ex, ey = segments[i, 2] - ax, segments[i, 3] - ay
            denom = dx * ey - dy * ex
            if abs(denom) < 1e-12:
                continue
            qx, qy = ax - ox, ay - oy
            t = (qx * ey - qy * ex) / denom
            u = (qx * dy - qy * dx) / denom
            if t >= 0.0 and 0.0 <= u <= 1.0 and t < best:
                best = t
                refl = segment_reflectance[i]
        for i in range(circles.shape[0] + moving.shape[0]):
            if i < circles.shape[0]:
                cx, cy, r, rf = circles[i, 0], circles[i, 1], circles[i, 2], circle_reflectance[i]
            else:
                j = i - circles.shape[0]
                angle = moving[j, 4] + moving[j, 3] * t_s
                cx = moving[j, 0] + moving[j, 2] * math.cos(angle)
                cy = moving[j, 1] + moving[j, 2] * math.sin(angle)
                r, rf = moving[j, 5], moving[j, 6]
            px, py = ox - cx, oy - cy
            b = px * dx + py * dy
            cc = px * px + py * py - r * r
            if cc <= 0.0:
                t = 0.0
            else:
                disc = b * b - cc
                if disc < 0.0:
                    continue
                t = -b - math.sqrt(disc)
                if t < 0.0:
                    continue
            if t < best:
                best = t
                refl = rf
        out[k] = _ir_reading(best, refl, range_m, max_reading, noise_rel[k])


@njit(cache=True)
def shaped_command(target, left_mps, right_mps, motor_draws, params):
    """Into ``target``: the wheel command the motors get, shaped to c* and with motor noise."""
    target[0] = _shape_command(left_mps, params[P_MAX_SPEED], params[P_RESOLUTION])
    target[1] = _shape_command(right_mps, params[P_MAX_SPEED], params[P_RESOLUTION])
    for w in range(2):
        target[w] *= 1.0 + params[P_MOTOR_NOISE] * motor_draws[w]


@njit(cache=True)
def advance_packed(state, target, n_substeps, dt_s, t0_s, params, segments, circles, moving):
    """:func:`advance_kernel` with the robot's parameters read from the packed vector."""
    return advance_kernel(
        state,
        target,
        n_substeps,
        dt_s,
        t0_s,
        int(params[P_MOTOR_MODEL]),
        params[P_TAU],
        params[P_ACCEL],
        params[P_WHEEL_BASE],
        params[P_RADIUS],
        params[P_SLIDE] > 0.5,
        segments,
        circles,
        moving,
    )


@njit(cache=True)
def step_kernel(
    state,
    left_mps,
    right_mps,
    n_substeps,
    dt_s,
    t0_s,
    params,
    segments,
    circles,
    moving,
    ir_rays,
    motor_draws,
    ir_draws,
    ir_out,
):
    """One ``advance``: shape the command, run the substeps, then read the IR sensors.

    ``segments`` is ``(S, 5)`` (the fifth column the reflectance), ``circles`` ``(C, 4)``,
    ``ir_rays`` ``(n_ir, 4)`` (body-frame origins, then directions); ``motor_draws`` (2,)
    standard normals and ``ir_draws`` (n_ir,) uniforms on [-1, 1), pre-drawn by the caller.
    One compiled call per event keeps the Python overhead of a 128 ms tick to a few us.
    """
    target = np.empty(2)
    shaped_command(target, left_mps, right_mps, motor_draws, params)
    contact = advance_packed(
        state, target, n_substeps, dt_s, t0_s, params, segments[:, :4], circles[:, :3], moving
    )
    noise = np.empty(ir_draws.shape[0])
    for k in range(ir_draws.shape[0]):
        noise[k] = params[P_IR_NOISE] * ir_draws[k]
    ir_kernel(
        state,
        ir_rays[:, :2],
        ir_rays[:, 2:],
        t0_s + n_substeps * dt_s,
        segments[:, :4],
        segments[:, 4],
        circles[:, :3],
        circles[:, 3],
        moving,
        params[P_IR_RANGE],
        params[P_IR_MAX],
        noise,
        ir_out,
    )
    return contact
