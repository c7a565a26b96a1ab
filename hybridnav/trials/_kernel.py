"""Compiled §3.1 trials: online training and the learning-off test, in one numba loop each.

The training loop is the runtime's target-reaching tick (``RuntimeRun._reach``, with the rules
of :meth:`~hybridnav.runtime.rules.RunRules.reach_tick`) and the kinematic backend's
``advance`` unrolled for an obstacle-free world, with no avoider and beta = 1: it calls the
same compiled EKM step, motor model and drive functions and takes its noise from the same
streams in the same order, so a test checks that the runtime and this loop give identical
arrays.  The test loop adds what the protocol needs and the runtime
has no use for: the closest approach and the first time within each epsilon at every
substep, a stop rule, and the oracle reacher.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numba import njit

from hybridnav._numba_cache import drop_stale_cache
from hybridnav.control.ekm_kernel import ekm_command, ekm_learn, explored
from hybridnav.control.ekm_params import E_EXPLORE_INITIAL
from hybridnav.robot.kinematics import drive_step
from hybridnav.robot.motors import LAG
from hybridnav.signals import sensed_point
from hybridnav.sim.kernel import advance_packed, shaped_command
from hybridnav.sim.params import (
    P_ACCEL,
    P_MAX_SPEED,
    P_MOTOR_MODEL,
    P_TAU,
    P_WHEEL_BASE,
)

_HERE = Path(__file__).resolve()
_ROOT = _HERE.parents[1]
drop_stale_cache(
    __file__,
    [
        _HERE,
        _ROOT / "sim" / "kernel.py",
        _ROOT / "sim" / "params.py",
        _ROOT / "control" / "ekm_kernel.py",
        _ROOT / "control" / "ekm_equations.py",
        _ROOT / "control" / "ekm_params.py",
        *(_ROOT / "robot" / f for f in ("motors.py", "kinematics.py", "ir.py")),
        _ROOT / "signals.py",
    ],
)
_drive_step = njit(cache=True)(drive_step)
_sensed_point = njit(cache=True)(sensed_point)

# trial state vector (float64): pose and wheels, then the tick's bookkeeping
S_X, S_Y, S_HEADING, S_LEFT, S_RIGHT = 0, 1, 2, 3, 4
S_LAST_X, S_LAST_Y, S_LAST_HEADING = 5, 6, 7
S_CP_LEFT, S_CP_RIGHT = 8, 9
S_T_MS, S_TARGET, S_TICKS, S_HAS_LAST, S_DONE, S_UPDATES = 10, 11, 12, 13, 14, 15
S_REACHED, S_GIVEN_UP = 16, 17
N_STATE = 18

# reacher kinds of the test loop
REACHER_EKM, REACHER_ORACLE, REACHER_ORACLE_FORWARD = 0, 1, 2
REACHERS = {"ekm": REACHER_EKM, "oracle": REACHER_ORACLE, "oracle_forward": REACHER_ORACLE_FORWARD}
STOP_RADIUS, STOP_COAST = 0, 1
STOP_RULES = {"radius": STOP_RADIUS, "coast": STOP_COAST}


SENSE_RESERVE = 64
"""Sensing draws a training tick may need at most (one per target it moves past)."""


@njit(cache=True)
def _learn_from_move(state, weights, matrices, outputs, lattice, params):
    """Steps 3-6 of §2.3: v is where the robot is now, seen from where the last tick was."""
    v_alpha, v_d = _sensed_point(
        state[S_LAST_X],
        state[S_LAST_Y],
        state[S_LAST_HEADING],
        state[S_X],
        state[S_Y],
        0.0,
        0.0,
        0.0,
        0.0,
    )
    ekm_learn(
        v_alpha,
        v_d,
        state[S_CP_LEFT],
        state[S_CP_RIGHT],
        weights,
        matrices,
        outputs,
        lattice,
        params,
        state[S_UPDATES],
    )
    state[S_UPDATES] += 1.0


@njit(cache=True)
def _tick_command(
    state,
    weights,
    matrices,
    outputs,
    params,
    sensing_noise,
    targets,
    tolerance_m,
    step_cap,
    sense_draws,
    explore_draws,
    used,
):
    """``RunRules.reach_tick`` and the command: pass reached (or given-up) targets, then c_p."""
    n_targets = targets.shape[0]
    while True:
        j = int(state[S_TARGET])
        last = j == n_targets - 1
        if step_cap > 0 and state[S_TICKS] >= step_cap and not last:
            state[S_TARGET] += 1.0
            state[S_TICKS] = 0.0
            state[S_GIVEN_UP] += 1.0
            continue
        if used[1] >= sense_draws.shape[0]:
            raise ValueError("train_kernel: more targets passed in one tick than reserved")
        alpha, d = _sensed_point(
            state[S_X],
            state[S_Y],
            state[S_HEADING],
            targets[j, 0],
            targets[j, 1],
            sensing_noise[0],
            sensing_noise[1],
            sense_draws[used[1], 0],
            sense_draws[used[1], 1],
        )
        used[1] += 1
        if d >= tolerance_m:
            left, right = ekm_command(alpha, d, weights, matrices, outputs, params)
            if params[E_EXPLORE_INITIAL] > 0.0:
                left, right = explored(
                    left,
                    right,
                    explore_draws[used[2], 0],
                    explore_draws[used[2], 1],
                    params,
                    state[S_UPDATES],
                )
                used[2] += 1
            state[S_TICKS] += 1.0
            return left, right
        state[S_REACHED] += 1.0
        if last:
            state[S_DONE] = 1.0
            return 0.0, 0.0
        state[S_TARGET] += 1.0
        state[S_TICKS] = 0.0


@njit(cache=True)
def train_kernel(
    n_steps,
    state,
    weights,
    matrices,
    outputs,
    lattice,
    params,
    robot,
    sensing_noise,
    targets,
    tolerance_m,
    step_cap,
    segments,
    circles,
    motor_draws,
    sense_draws,
    explore_draws,
    used,
    chunks_per_step,
    chunk_ms,
    substep_ms,
    trace,
):
    """Run up to ``n_steps`` training steps in place; returns how many ran.

    Each step is one target-reaching tick: learn from the last move (Eqs. 6, 8), take the
    next target if this one is reached (or given up after ``step_cap`` ticks), command c_p
    and hold it for ``chunks_per_step`` backend advances.  ``used`` counts the rows of
    ``motor_draws`` and ``sense_draws`` taken so far; the loop stops early rather than run
    out of either.  ``trace[i]`` gets the pose at the tick and c_p.
    """
    moving = np.zeros((0, 7))
    target = np.empty(2)
    n_sub = chunk_ms // substep_ms
    dt_s = substep_ms / 1000.0
    for i in range(n_steps):
        if used[0] + chunks_per_step > motor_draws.shape[0]:
            return i
        if used[1] + SENSE_RESERVE > sense_draws.shape[0]:
            return i
        if used[2] >= explore_draws.shape[0]:
            return i
        x, y, heading = state[S_X], state[S_Y], state[S_HEADING]
        if state[S_HAS_LAST] > 0.5 and state[S_DONE] < 0.5:
            _learn_from_move(state, weights, matrices, outputs, lattice, params)
        state[S_LAST_X], state[S_LAST_Y], state[S_LAST_HEADING] = x, y, heading
        state[S_HAS_LAST] = 1.0
        left, right = 0.0, 0.0
        if state[S_DONE] < 0.5:
            left, right = _tick_command(
                state,
                weights,
                matrices,
                outputs,
                params,
                sensing_noise,
                targets,
                tolerance_m,
                step_cap,
                sense_draws,
                explore_draws,
                used,
            )
        state[S_CP_LEFT], state[S_CP_RIGHT] = left, right
        trace[i, 0], trace[i, 1], trace[i, 2] = x, y, heading
        trace[i, 3], trace[i, 4] = left, right
        # beta = 1 and no avoider: the fused command is c_p itself (1.0 * c + 0.0 * 0.0)
        c_left = 1.0 * left + 0.0 * 0.0
        c_right = 1.0 * right + 0.0 * 0.0
        for _ in range(chunks_per_step):
            shaped_command(target, c_left, c_right, motor_draws[used[0]], robot)
            used[0] += 1
            advance_packed(
                state,  # advance_kernel reads and writes its first five entries only
                target,
                n_sub,
                dt_s,
                state[S_T_MS] / 1000.0,
                robot,
                segments,
                circles,
                moving,
            )
            state[S_T_MS] += chunk_ms
    return n_steps


@njit(cache=True)
def _rest_point(left, right, robot):
    """Where the robot comes to rest, in its own frame, if both wheels are told 0 now."""
    if int(robot[P_MOTOR_MODEL]) == LAG:
        # first-order lag: each wheel travels v tau while its speed decays, the ratio of the
        # wheels stays fixed, so the path is the arc of both speeds held for tau
        x, y, _ = _drive_step(0.0, 0.0, 0.0, left, right, robot[P_TAU], robot[P_WHEEL_BASE])
        return x, y
    # acceleration limit: each wheel travels v |v| / 2a; an arc of those lengths approximates it
    t_s = max(abs(left), abs(right)) / robot[P_ACCEL]
    if t_s <= 0.0:
        return 0.0, 0.0
    x, y, _ = _drive_step(0.0, 0.0, 0.0, 0.5 * left, 0.5 * right, t_s, robot[P_WHEEL_BASE])
    return x, y


@njit(cache=True)
def oracle_command(state, target_x, target_y, robot, reach_ms, predict_substep_ms, grid, forward):
    """The command whose noise-free predicted end point after ``reach_ms`` is nearest the target.

    The target is in the robot's frame.  A ``grid`` x ``grid`` search over [-c*, c*]^2, then
    two finer searches around the best, each predicted from the true wheel speeds with the
    robot's own motor and drive model.  ``forward`` leaves out commands that reverse
    (v_l + v_r < 0): the reference for a reacher that has only learned to drive forward.
    """
    c_star = robot[P_MAX_SPEED]
    n_sub = reach_ms // predict_substep_ms
    dt_s = predict_substep_ms / 1000.0
    empty_segments = np.zeros((0, 4))
    empty_circles = np.zeros((0, 3))
    moving = np.zeros((0, 7))
    trial = np.empty(5)
    target = np.empty(2)
    best_l, best_r, best_d = 0.0, 0.0, np.inf
    centre_l, centre_r, half = 0.0, 0.0, c_star
    for _stage in range(3):
        step = 2.0 * half / (grid - 1)
        for a in range(grid):
            for b in range(grid):
                cl = min(max(centre_l - half + a * step, -c_star), c_star)
                cr = min(max(centre_r - half + b * step, -c_star), c_star)
                if forward and cl + cr < 0.0:
                    continue
                trial[0], trial[1], trial[2] = 0.0, 0.0, 0.0
                trial[3], trial[4] = state[S_LEFT], state[S_RIGHT]
                target[0], target[1] = cl, cr
                advance_packed(
                    trial, target, n_sub, dt_s, 0.0, robot, empty_segments, empty_circles, moving
                )
                d = math.hypot(trial[0] - target_x, trial[1] - target_y)
                if d < best_d:
                    best_l, best_r, best_d = cl, cr, d
        centre_l, centre_r, half = best_l, best_r, step
    return best_l, best_r


@njit(cache=True)
def _track(state, target, n_sub, dt_s, robot, tx, ty, epsilons_m, first, elapsed, best, per_sub):
    """Hold ``target`` for ``n_sub`` substeps in the open, tracking the approach to (tx, ty)."""
    segments = np.zeros((0, 4))
    circles = np.zeros((0, 3))
    moving = np.zeros((0, 7))
    for _ in range(n_sub):
        advance_packed(state, target, 1, dt_s, 0.0, robot, segments, circles, moving)
        elapsed += 1
        here = math.hypot(tx - state[S_X], ty - state[S_Y])
        best = min(best, here)
        for e in range(epsilons_m.shape[0]):
            if here < epsilons_m[e] and first[e] == np.inf:
                first[e] = elapsed * per_sub
    return elapsed, best


@njit(cache=True)
def test_kernel(
    state,
    reacher,
    weights,
    matrices,
    outputs,
    params,
    robot,
    sensing_noise,
    targets,
    stop_rule,
    stop_radius_m,
    stop_speed_mps,
    step_cap,
    epsilons_m,
    motor_draws,
    sense_draws,
    chunks_per_step,
    chunk_ms,
    substep_ms,
    oracle_grid,
    final_m,
    closest_m,
    first_steps,
    ticks,
    capped,
    legs_m,
):
    """The §3.1 test with learning off: from ``state``, to each target in turn until stopped.

    For each target the robot is commanded each tick until the stop rule fires (``radius``:
    the sensed distance is below ``stop_radius_m``; ``coast``: the point where it would come
    to rest if stopped now is) or ``step_cap`` ticks have passed; it then coasts with c = 0
    until both wheels are slower than ``stop_speed_mps``.  Written per target: the distance
    at rest (epsilon_i of Eq. 11), the closest approach and the first time within each
    epsilon [steps] (Eq. 12, tracked every substep), the ticks commanded, whether the cap
    ended it, and the leg length l_i.  Draw rows are consumed in order from row 0.
    """
    dt_s = substep_ms / 1000.0
    n_sub = chunk_ms // substep_ms
    reach_ms = chunks_per_step * chunk_ms
    steps_per_substep = substep_ms / reach_ms
    row = 0
    sense_row = 0
    target = np.empty(2)
    prev_x, prev_y = state[S_X], state[S_Y]
    for i in range(targets.shape[0]):
        tx, ty = targets[i, 0], targets[i, 1]
        legs_m[i] = math.hypot(tx - prev_x, ty - prev_y)
        prev_x, prev_y = tx, ty
        best = math.hypot(tx - state[S_X], ty - state[S_Y])
        for e in range(epsilons_m.shape[0]):
            first_steps[i, e] = 0.0 if best < epsilons_m[e] else np.inf
        elapsed = 0
        n_ticks = 0
        capped[i] = 0.0
        while True:
            alpha, d = _sensed_point(
                state[S_X],
                state[S_Y],
                state[S_HEADING],
                tx,
                ty,
                sensing_noise[0],
                sensing_noise[1],
                sense_draws[sense_row, 0],
                sense_draws[sense_row, 1],
            )
            sense_row += 1
            body_x, body_y = d * math.cos(alpha), d * math.sin(alpha)
            if stop_rule == STOP_COAST:
                rx, ry = _rest_point(state[S_LEFT], state[S_RIGHT], robot)
                stop = math.hypot(body_x - rx, body_y - ry) < stop_radius_m
            else:
                stop = d < stop_radius_m
            if stop:
                break
            if n_ticks >= step_cap:
                capped[i] = 1.0
                break
            if reacher != REACHER_EKM:
                left, right = oracle_command(
                    state,
                    body_x,
                    body_y,
                    robot,
                    reach_ms,
                    4 * substep_ms,
                    oracle_grid,
                    reacher == REACHER_ORACLE_FORWARD,
                )
            else:
                left, right = ekm_command(alpha, d, weights, matrices, outputs, params)
            n_ticks += 1
            for _ in range(chunks_per_step):
                shaped_command(target, left, right, motor_draws[row], robot)
                row += 1
                elapsed, best = _track(state, target, n_sub, dt_s, robot, tx, ty, epsilons_m,
                                       first_steps[i], elapsed, best, steps_per_substep)  # fmt: skip
        # coast to rest with c = 0, checking the wheels at every chunk as the runtime does
        for _ in range(256):
            if max(abs(state[S_LEFT]), abs(state[S_RIGHT])) < stop_speed_mps:
                break
            shaped_command(target, 0.0, 0.0, motor_draws[row], robot)
            row += 1
            elapsed, best = _track(state, target, n_sub, dt_s, robot, tx, ty, epsilons_m,
                                   first_steps[i], elapsed, best, steps_per_substep)  # fmt: skip
        final_m[i] = math.hypot(tx - state[S_X], ty - state[S_Y])
        closest_m[i] = best
        ticks[i] = n_ticks
    return row, sense_row
