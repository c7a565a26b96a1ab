"""BatchedReachingEnv: many §3.1 target-reaching robots stepped in one compiled call.

The rules are :class:`~hybridnav.envs.reaching.ReachingEnv`'s with one target per episode:
each robot starts at rest at the origin facing +x with a target uniform on a disc, holds each
action for ``step_ms`` in avoidance-period chunks (motor noise drawn per chunk, as the
kinematic backend draws it per ``advance``), and its target ends when the stop rule fires, the
robot has come to rest by itself, or after ``step_cap`` steps; it then coasts to rest and the
distance to the target is its positioning error epsilon_i.  The reward is ReachingEnv's.

One :func:`numba.njit` call steps every robot: motors, drive, the IR rays against the world's
static solids, the sensed target, the end rules, the coast, the reward, the observation and
the reset of the robots whose target ended (gymnasium's ``SAME_STEP`` autoreset).  All noise is
drawn with numpy from the env's seeded Generator before the call and passed in, so a seed
fixes every array.

How the batch differs from N ``ReachingEnv``:

- the noise streams are drawn differently (same distributions, different numbers);
- the IR sensors are read once per step, at its end, instead of after every chunk: only the
  last reading reaches the observation, so nothing observable changes;
- a target whose stop rule already holds at the start (within ``stop_radius_m`` of the
  origin, probability about (2 mm / 0.5 m)^2 per target) is drawn again instead of ending an
  episode before its first step (which no vector env could step);
- ``infos`` hold per-robot arrays describing the step just taken: for a robot whose target
  ended, its ended episode's values (so ``infos["positioning_error_m"][infos["target_ended"]]``
  are the step's epsilon_i); ``infos["final_obs"]`` and ``infos["final_info"]`` are laid out as
  :class:`gymnasium.vector.SyncVectorEnv` lays them out in ``SAME_STEP`` mode.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from os import PathLike
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces
from gymnasium.vector.utils import batch_space
from gymnasium.vector.vector_env import AutoresetMode
from numba import njit, prange

from hybridnav._numba_cache import drop_stale_cache
from hybridnav.envs.base import reject_unknown_options
from hybridnav.envs.reaching import COAST_CHUNKS, ORIGIN, check_reaching_rules
from hybridnav.envs.spaces import AlphaEncoding, ObsArray, ObservationLayout
from hybridnav.errors import HybridNavError, check_number
from hybridnav.robot.kinematics import drive_step
from hybridnav.robot.motors import LAG
from hybridnav.signals import FloatArray, sensed_point
from hybridnav.sim.kernel import advance_packed, ir_kernel, shaped_command
from hybridnav.sim.params import (
    P_ACCEL,
    P_IR_MAX,
    P_IR_NOISE,
    P_IR_RANGE,
    P_MAX_SPEED,
    P_MOTOR_MODEL,
    P_TAU,
    P_WHEEL_BASE,
)
from hybridnav.trials.assessment import ReachingMetrics, TargetOutcomes
from hybridnav.trials.protocol import DEFAULT_EPSILONS_M, disc_targets

_HERE = Path(__file__).resolve()
_ROOT = _HERE.parents[1]
drop_stale_cache(
    __file__,
    [
        _HERE,
        _ROOT / "sim" / "kernel.py",
        _ROOT / "sim" / "params.py",
        _ROOT / "signals.py",
        *(_ROOT / "robot" / f for f in ("motors.py", "kinematics.py", "ir.py")),
    ],
)
_drive_step = njit(cache=True)(drive_step)
_sensed_point = njit(cache=True)(sensed_point)

PARALLEL_FROM = 16
"""Batches of at least this many robots step on all cores (numba's prange) by default.  On an
idle 2-core machine the parallel step was ahead from 16 robots on (benchmarks/bench_envs.py:
287k against 177k steps/s at 16, 536k against 228k at 1024); on a machine busy with other work
each parallel call waits for a free core, and ``parallel=False`` is the faster there."""

# the scalar settings the kernel reads, packed into one float vector
(
    K_CHUNKS,
    K_SUBSTEPS,
    K_DT_S,
    K_CHUNK_MS,
    K_CHUNKS_PER_TICK,
    K_STEP_CAP,
    K_STOP_COAST,
    K_STOP_RADIUS,
    K_STOP_SPEED,
    K_PROGRESS,
    K_TIME_PENALTY,
    K_REST_PENALTY,
    K_DISC_RADIUS,
    K_SINCOS,
    K_DISTANCE_SCALE,
    K_DIRECTION_NOISE,
    K_DISTANCE_NOISE,
    K_IR_MAX,
    K_IR_REACH,
) = range(19)
N_SETTINGS = 19
# columns of the per-robot integer state
I_T_MS, I_TICKS, I_CHUNKS = 0, 1, 2
# columns of a robot's per-step outcome
O_FINAL, O_CLOSEST, O_TICKS, O_LEG, O_T_MS, O_X, O_Y, O_HEADING, O_TX, O_TY, O_CAPPED = range(11)
N_OUTCOME = 11

IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


# -- the compiled step ------------------------------------------------------------------------
# Plain typed functions compiled by assignment (numba ignores the annotations).


def _rest_point_py(left: float, right: float, robot: FloatArray) -> tuple[float, float]:
    """Where the robot comes to rest, in its own frame, if both wheels are told 0 now (the
    protocol's coast rule: the same arithmetic as ``hybridnav.trials._kernel._rest_point``)."""
    if int(robot[P_MOTOR_MODEL]) == LAG:
        x, y, _ = _drive_step(0.0, 0.0, 0.0, left, right, robot[P_TAU], robot[P_WHEEL_BASE])
        return x, y
    t_s = max(abs(left), abs(right)) / robot[P_ACCEL]
    if t_s <= 0.0:
        return 0.0, 0.0
    x, y, _ = _drive_step(0.0, 0.0, 0.0, 0.5 * left, 0.5 * right, t_s, robot[P_WHEEL_BASE])
    return x, y


_rest_point = njit(cache=True, inline="always")(_rest_point_py)


def _stop_fires_py(
    alpha: float, d: float, left: float, right: float, robot: FloatArray, k: FloatArray
) -> bool:
    """The protocol's stop rule on the sensed target, before a tick."""
    radius = float(k[K_STOP_RADIUS])
    if k[K_STOP_COAST] < 0.5:
        return d < radius
    rx, ry = _rest_point(left, right, robot)
    return math.hypot(d * math.cos(alpha) - rx, d * math.sin(alpha) - ry) < radius


_stop_fires = njit(cache=True, inline="always")(_stop_fires_py)


def _encode_py(
    out: ObsArray,
    ir: FloatArray,
    alpha: float,
    d: float,
    left: float,
    right: float,
    robot: FloatArray,
    k: FloatArray,
) -> None:
    """``ObservationLayout.encode`` of one robot, into ``out``."""
    n_ir = ir.shape[0]
    ir_max = k[K_IR_MAX]
    for j in range(n_ir):
        out[j] = min(max(ir[j] / ir_max, 0.0), 1.0)
    j = n_ir
    if k[K_SINCOS] < 0.5:
        a = ((alpha + math.pi) % (2.0 * math.pi) - math.pi) / math.pi
        out[j] = min(max(a, -1.0), 1.0)
        j += 1
    else:
        out[j] = min(max(math.sin(alpha), -1.0), 1.0)
        out[j + 1] = min(max(math.cos(alpha), -1.0), 1.0)
        j += 2
    dd = max(d, 0.0)
    out[j] = min(dd / (dd + k[K_DISTANCE_SCALE]), 1.0)
    c_star = robot[P_MAX_SPEED]
    out[j + 1] = min(max(left / c_star, -1.0), 1.0)
    out[j + 2] = min(max(right / c_star, -1.0), 1.0)


_encode = njit(cache=True, inline="always")(_encode_py)


def _track_py(
    i: int,
    state: FloatArray,
    target: FloatArray,
    counts: IntArray,
    best: FloatArray,
    first: FloatArray,
    epsilons: FloatArray,
    k: FloatArray,
) -> float:
    """``_Target.track`` after one chunk: the closest approach and first steps within each
    epsilon; returns the distance to the target."""
    here = math.hypot(target[i, 0] - state[i, 0], target[i, 1] - state[i, 1])
    counts[i, I_CHUNKS] += 1
    if here < best[i]:
        best[i] = here
        steps = counts[i, I_CHUNKS] / k[K_CHUNKS_PER_TICK]
        for e in range(epsilons.shape[0]):
            if here < epsilons[e] and first[i, e] == np.inf:
                first[i, e] = steps
    return here


_track = njit(cache=True, inline="always")(_track_py)


def _static_gap_py(x: float, y: float, segments: FloatArray, circles: FloatArray) -> float:
    """The distance from (x, y) to the nearest static surface [m]."""
    best = np.inf
    for n in range(segments.shape[0]):
        ax, ay = segments[n, 0], segments[n, 1]
        ex, ey = segments[n, 2] - ax, segments[n, 3] - ay
        t = ((x - ax) * ex + (y - ay) * ey) / max(ex * ex + ey * ey, 1e-24)
        t = min(max(t, 0.0), 1.0)
        best = min(best, math.hypot(x - (ax + t * ex), y - (ay + t * ey)))
    for n in range(circles.shape[0]):
        best = min(best, math.hypot(x - circles[n, 0], y - circles[n, 1]) - circles[n, 2])
    return best


_static_gap = njit(cache=True, inline="always")(_static_gap_py)


def _read_ir_py(
    i: int,
    state: FloatArray,
    counts: IntArray,
    ir: FloatArray,
    ir_noise: FloatArray,
    robot: FloatArray,
    rays: FloatArray,
    segments: FloatArray,
    circles: FloatArray,
    moving: FloatArray,
    k: FloatArray,
) -> None:
    """The IR readings of robot ``i`` where it is now (``ir_noise``: scaled relative noise).

    Every ray starts within ``K_IR_REACH - range`` of the centre, so a robot further than
    ``K_IR_REACH`` from every surface reads 0 on every sensor (``ir_reading`` out of range):
    the rays are cast only nearer (the world is static).
    """
    if _static_gap(state[i, 0], state[i, 1], segments, circles) > k[K_IR_REACH]:
        for j in range(ir.shape[1]):
            ir[i, j] = 0.0
        return
    ir_kernel(
        state[i],
        rays[:, 0:2],
        rays[:, 2:4],
        counts[i, I_T_MS] / 1000.0,
        segments[:, 0:4],
        segments[:, 4],
        circles[:, 0:3],
        circles[:, 3],
        moving,
        robot[P_IR_RANGE],
        robot[P_IR_MAX],
        ir_noise,
        ir[i],
    )


_read_ir = njit(cache=True, inline="always")(_read_ir_py)


def _begin_py(
    i: int,
    tx: float,
    ty: float,
    sense_a: float,
    sense_d: float,
    ir_noise: FloatArray,
    state: FloatArray,
    counts: IntArray,
    target: FloatArray,
    sensed: FloatArray,
    ir: FloatArray,
    best: FloatArray,
    first: FloatArray,
    leg: FloatArray,
    obs: ObsArray,
    robot: FloatArray,
    rays: FloatArray,
    segments: FloatArray,
    circles: FloatArray,
    moving: FloatArray,
    epsilons: FloatArray,
    k: FloatArray,
) -> bool:
    """Robot ``i`` at rest at the origin facing +x with target (tx, ty); its first obs into
    ``obs[i]``.  Returns whether the stop rule already holds (the caller draws again)."""
    for c in range(5):
        state[i, c] = 0.0
    counts[i, I_T_MS] = 0
    counts[i, I_TICKS] = 0
    counts[i, I_CHUNKS] = 0
    target[i, 0], target[i, 1] = tx, ty
    start = math.hypot(tx, ty)
    leg[i] = start
    best[i] = start
    for e in range(epsilons.shape[0]):
        first[i, e] = 0.0 if start < epsilons[e] else np.inf
    alpha, d = _sensed_point(
        0.0, 0.0, 0.0, tx, ty, k[K_DIRECTION_NOISE], k[K_DISTANCE_NOISE], sense_a, sense_d
    )
    sensed[i, 0], sensed[i, 1] = alpha, d
    _read_ir(i, state, counts, ir, ir_noise, robot, rays, segments, circles, moving, k)
    _encode(obs[i], ir[i], alpha, d, 0.0, 0.0, robot, k)
    return _stop_fires(alpha, d, 0.0, 0.0, robot, k)


_begin = njit(cache=True, inline="always")(_begin_py)


def _step_robot_py(
    i: int,
    actions: FloatArray,
    normals: FloatArray,
    uniforms: FloatArray,
    state: FloatArray,
    counts: IntArray,
    target: FloatArray,
    sensed: FloatArray,
    ir: FloatArray,
    best: FloatArray,
    first: FloatArray,
    leg: FloatArray,
    command: FloatArray,
    obs: ObsArray,
    final_obs: ObsArray,
    reward: FloatArray,
    flags: npt.NDArray[np.uint8],
    outcome: FloatArray,
    first_out: FloatArray,
    robot: FloatArray,
    rays: FloatArray,
    segments: FloatArray,
    circles: FloatArray,
    moving: FloatArray,
    epsilons: FloatArray,
    k: FloatArray,
) -> None:
    """One env step of robot ``i``; ``flags[i]``: bit 0 ended, 1 capped, 2 contact, 3 the
    new target must be drawn again.

    ``normals[i]``: 2 per chunk of motor noise, then 2 + 2 sensing draws (after the hold, at
    a new target); ``uniforms[i]``: n_ir + n_ir scaled IR noise (end of step, new target),
    then 2 uniforms on [0, 1) for a new target.
    """
    n_ir = ir.shape[1]
    n_chunks = int(k[K_CHUNKS])
    n_sub = int(k[K_SUBSTEPS])
    dt_s = k[K_DT_S]
    chunk_ms = int(k[K_CHUNK_MS])
    c_star = robot[P_MAX_SPEED]
    s = state[i]
    cmd = command[i]
    left = min(max(actions[i, 0], -1.0), 1.0) * c_star
    right = min(max(actions[i, 1], -1.0), 1.0) * c_star
    before = math.hypot(target[i, 0] - s[0], target[i, 1] - s[1])
    counts[i, I_TICKS] += 1
    contact = False
    after = before
    for c in range(n_chunks):
        shaped_command(cmd, left, right, normals[i, 2 * c : 2 * c + 2], robot)
        t0_s = counts[i, I_T_MS] / 1000.0
        if advance_packed(s, cmd, n_sub, dt_s, t0_s, robot, segments[:, 0:4], circles[:, 0:3],
                          moving):  # fmt: skip
            contact = True
        counts[i, I_T_MS] += chunk_ms
        after = _track(i, state, target, counts, best, first, epsilons, k)
    r = k[K_PROGRESS] * (before - after) - k[K_TIME_PENALTY]
    j = 2 * n_chunks
    alpha, d = _sensed_point(
        s[0],
        s[1],
        s[2],
        target[i, 0],
        target[i, 1],
        k[K_DIRECTION_NOISE],
        k[K_DISTANCE_NOISE],
        normals[i, j],
        normals[i, j + 1],
    )
    sensed[i, 0], sensed[i, 1] = alpha, d
    stop_speed = k[K_STOP_SPEED]
    # at rest: told to stop, and stopped (a reversal passes through 0 without either)
    at_rest = max(abs(s[3]), abs(s[4]), abs(left), abs(right)) < stop_speed
    stopped = at_rest or _stop_fires(alpha, d, s[3], s[4], robot, k)
    flag = 4 if contact else 0
    if stopped or counts[i, I_TICKS] >= int(k[K_STEP_CAP]):
        flag |= 1 if stopped else 3
        cmd[0], cmd[1] = 0.0, 0.0
        for _ in range(COAST_CHUNKS):
            if max(abs(s[3]), abs(s[4])) < stop_speed:
                break
            t0_s = counts[i, I_T_MS] / 1000.0
            advance_packed(s, cmd, n_sub, dt_s, t0_s, robot, segments[:, 0:4], circles[:, 0:3],
                           moving)  # fmt: skip
            counts[i, I_T_MS] += chunk_ms
            _track(i, state, target, counts, best, first, epsilons, k)
        _read_ir(i, state, counts, ir, uniforms[i, 0:n_ir], robot, rays, segments, circles,
                 moving, k)  # fmt: skip
        # the ended episode's last obs: IR and wheels at rest, the target as last sensed
        _encode(final_obs[i], ir[i], alpha, d, s[3], s[4], robot, k)
        final = math.hypot(target[i, 0] - s[0], target[i, 1] - s[1])
        r -= k[K_REST_PENALTY] * final
        outcome[i, O_FINAL] = final
        outcome[i, O_CLOSEST] = best[i]
        outcome[i, O_TICKS] = counts[i, I_TICKS]
        outcome[i, O_LEG] = leg[i]
        outcome[i, O_T_MS] = counts[i, I_T_MS]
        outcome[i, O_X], outcome[i, O_Y], outcome[i, O_HEADING] = s[0], s[1], s[2]
        outcome[i, O_TX], outcome[i, O_TY] = target[i, 0], target[i, 1]
        outcome[i, O_CAPPED] = 0.0 if stopped else 1.0
        for e in range(epsilons.shape[0]):
            first_out[i, e] = first[i, e]
        # the next episode, from the origin at rest (disc_targets' arithmetic)
        u_r, u_theta = uniforms[i, 2 * n_ir], uniforms[i, 2 * n_ir + 1]
        radius = k[K_DISC_RADIUS] * math.sqrt(u_r)
        theta = -math.pi + (math.pi - -math.pi) * u_theta
        again = _begin(
            i,
            radius * math.cos(theta),
            radius * math.sin(theta),
            normals[i, j + 2],
            normals[i, j + 3],
            uniforms[i, n_ir : 2 * n_ir],
            state,
            counts,
            target,
            sensed,
            ir,
            best,
            first,
            leg,
            obs,
            robot,
            rays,
            segments,
            circles,
            moving,
            epsilons,
            k,
        )
        if again:
            flag |= 8
    else:
        _read_ir(i, state, counts, ir, uniforms[i, 0:n_ir], robot, rays, segments, circles,
                 moving, k)  # fmt: skip
        _encode(obs[i], ir[i], alpha, d, s[3], s[4], robot, k)
    reward[i] = r
    flags[i] = flag


_step_robot = njit(cache=True, inline="always")(_step_robot_py)


def _step_all_py(
    actions: FloatArray,
    normals: FloatArray,
    uniforms: FloatArray,
    state: FloatArray,
    counts: IntArray,
    target: FloatArray,
    sensed: FloatArray,
    ir: FloatArray,
    best: FloatArray,
    first: FloatArray,
    leg: FloatArray,
    command: FloatArray,
    obs: ObsArray,
    final_obs: ObsArray,
    reward: FloatArray,
    flags: npt.NDArray[np.uint8],
    outcome: FloatArray,
    first_out: FloatArray,
    robot: FloatArray,
    rays: FloatArray,
    segments: FloatArray,
    circles: FloatArray,
    moving: FloatArray,
    epsilons: FloatArray,
    k: FloatArray,
) -> None:
    """Step every robot (:func:`_step_robot_py`); each writes only its own rows."""
    for i in prange(state.shape[0]):
        _step_robot(i, actions, normals, uniforms, state, counts, target, sensed, ir, best,
                    first, leg, command, obs, final_obs, reward, flags, outcome, first_out,
                    robot, rays, segments, circles, moving, epsilons, k)  # fmt: skip


def _step_serial_py(
    actions: FloatArray,
    normals: FloatArray,
    uniforms: FloatArray,
    state: FloatArray,
    counts: IntArray,
    target: FloatArray,
    sensed: FloatArray,
    ir: FloatArray,
    best: FloatArray,
    first: FloatArray,
    leg: FloatArray,
    command: FloatArray,
    obs: ObsArray,
    final_obs: ObsArray,
    reward: FloatArray,
    flags: npt.NDArray[np.uint8],
    outcome: FloatArray,
    first_out: FloatArray,
    robot: FloatArray,
    rays: FloatArray,
    segments: FloatArray,
    circles: FloatArray,
    moving: FloatArray,
    epsilons: FloatArray,
    k: FloatArray,
) -> None:
    """:func:`_step_all_py` on one core (a distinct function: numba caches each once)."""
    for i in range(state.shape[0]):
        _step_robot(i, actions, normals, uniforms, state, counts, target, sensed, ir, best,
                    first, leg, command, obs, final_obs, reward, flags, outcome, first_out,
                    robot, rays, segments, circles, moving, epsilons, k)  # fmt: skip


_step_parallel = njit(parallel=True, cache=True)(_step_all_py)
_step_serial = njit(cache=True)(_step_serial_py)


def _begin_some_py(
    which: IntArray,
    targets: FloatArray,
    sense_draws: FloatArray,
    ir_noise: FloatArray,
    state: FloatArray,
    counts: IntArray,
    target: FloatArray,
    sensed: FloatArray,
    ir: FloatArray,
    best: FloatArray,
    first: FloatArray,
    leg: FloatArray,
    obs: ObsArray,
    again: BoolArray,
    robot: FloatArray,
    rays: FloatArray,
    segments: FloatArray,
    circles: FloatArray,
    moving: FloatArray,
    epsilons: FloatArray,
    k: FloatArray,
) -> None:
    """Begin an episode for robots ``which`` (row n of the draws for ``which[n]``)."""
    for n in range(which.shape[0]):
        i = which[n]
        again[n] = _begin(i, targets[n, 0], targets[n, 1], sense_draws[n, 0], sense_draws[n, 1],
                          ir_noise[n], state, counts, target, sensed, ir, best, first, leg, obs,
                          robot, rays, segments, circles, moving, epsilons, k)  # fmt: skip


_begin_some = njit(cache=True)(_begin_some_py)


# -- the env ------------------------------------------------------------------------------------


class BatchedReachingEnv(gym.vector.VectorEnv[ObsArray, ObsArray, Any]):
    """``num_envs`` §3.1 reaching robots (ReachingEnv with one target per episode) in one call.

    See the module docstring for how it relates to :class:`~hybridnav.envs.reaching.ReachingEnv`.
    ``step`` returns ``(obs, reward, terminated, truncated, infos)`` as ``(num_envs, ...)``
    arrays; ``infos`` has ReachingEnv's per-step keys (``t_ms``, ``pose``, ``target_m``,
    ``target_ended``, ``positioning_error_m``, ``capped``, ``contact``, ``is_success``) as
    per-robot arrays with their ``_key`` masks, and on a step where some target ended
    ``final_obs`` (an object array, None where nothing ended) and ``final_info`` (the same
    keys, masked to the ended robots).  :meth:`outcomes` and :meth:`metrics` give the protocol's
    E, P(epsilon) and T(epsilon) over every target ended since :meth:`reset`.

    Args:
        num_envs: robots.
        world: as for ``ReachingEnv``.
        sim: as for ``ReachingEnv``; only the kinematic backend is supported.
        overrides: as for ``ReachingEnv``.
        step_ms: how long each action is held; default ``runtime.reach_period_ms`` (1024 ms).
        step_cap: a target ends after this many steps.
        target_disc_radius_m: targets are uniform over a disc of this radius about the origin.
        stop_rule: as for ``ReachingEnv``.
        stop_radius_m: as for ``ReachingEnv``.
        stop_speed_mps: as for ``ReachingEnv``.
        progress_reward_per_m: as for ``ReachingEnv``.
        time_penalty: as for ``ReachingEnv``.
        rest_penalty_per_m: as for ``ReachingEnv``.
        success_tolerance_m: an episode is a success if its epsilon_i is below this.
        alpha_encoding: the observation's (:mod:`hybridnav.envs.spaces`).
        distance_scale_m: the observation's.
        epsilons_m: the epsilons P and T are reported for.
        record_outcomes: keep every ended target's outcome for :meth:`outcomes` (about 300
            bytes a target; :meth:`clear_outcomes` drops them).
        parallel: step on all cores (numba prange); default: from :data:`PARALLEL_FROM`
            robots.
    """

    metadata: dict[str, Any] = {  # noqa: RUF012
        "render_modes": [],
        "autoreset_mode": AutoresetMode.SAME_STEP,
    }

    def __init__(
        self,
        num_envs: int = 64,
        world: str | PathLike[str] | None = "open_field",
        overrides: Sequence[str] = (),
        step_ms: int | None = None,
        step_cap: int = 50,
        target_disc_radius_m: float = 0.5,
        stop_rule: str = "coast",
        stop_radius_m: float = 0.002,
        stop_speed_mps: float = 0.001,
        progress_reward_per_m: float = 10.0,
        time_penalty: float = 0.05,
        rest_penalty_per_m: float = 100.0,
        success_tolerance_m: float = 0.005,
        alpha_encoding: AlphaEncoding = "angle",
        distance_scale_m: float = 0.5,
        *,
        sim: str | Mapping[str, Any] | None = None,
        epsilons_m: Sequence[float] = DEFAULT_EPSILONS_M,
        record_outcomes: bool = True,
        parallel: bool | None = None,
    ) -> None:
        super().__init__()
        check_number("num_envs", num_envs, ge=1, integer=True)
        eps = check_reaching_rules(
            step_cap=step_cap,
            target_disc_radius_m=target_disc_radius_m,
            stop_rule=stop_rule,
            stop_radius_m=stop_radius_m,
            stop_speed_mps=stop_speed_mps,
            success_tolerance_m=success_tolerance_m,
            progress_reward_per_m=progress_reward_per_m,
            time_penalty=time_penalty,
            rest_penalty_per_m=rest_penalty_per_m,
            epsilons_m=epsilons_m,
        )
        self._build(world, sim, overrides)
        self.layout = ObservationLayout.of(self.robot, alpha_encoding, distance_scale_m)
        substep_ms = int(self.sim.substep_ms)
        self.step_ms = int(self.settings.reach_period_ms if step_ms is None else step_ms)
        check_number("step_ms", self.step_ms, gt=0, integer=True)
        self.chunk_ms = int(self.settings.avoid_period_ms)
        if self.step_ms % self.chunk_ms:
            raise HybridNavError(
                f"step_ms={self.step_ms} is not a multiple of runtime.avoid_period_ms={self.chunk_ms}"
            )
        if self.chunk_ms % substep_ms:
            raise HybridNavError(
                f"runtime.avoid_period_ms={self.chunk_ms} is not a multiple of "
                f"sim.substep_ms={substep_ms}"
            )
        self.num_envs = int(num_envs)
        self.step_cap = int(step_cap)
        self.target_disc_radius_m = float(target_disc_radius_m)
        self._check_disc()
        self.stop_rule = stop_rule
        self.stop_radius_m = float(stop_radius_m)
        self.stop_speed_mps = float(stop_speed_mps)
        self.progress_reward_per_m = float(progress_reward_per_m)
        self.time_penalty = float(time_penalty)
        self.rest_penalty_per_m = float(rest_penalty_per_m)
        self.success_tolerance_m = float(success_tolerance_m)
        self.epsilons_m = eps
        self.chunks_per_step = self.step_ms // self.chunk_ms
        # T(epsilon) counts reach ticks, whatever the env's step
        self.chunks_per_tick = self.settings.reach_period_ms / self.chunk_ms
        self.record_outcomes = bool(record_outcomes)
        self.parallel = self.num_envs >= PARALLEL_FROM if parallel is None else bool(parallel)

        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        low, high = self.layout.bounds()
        self.single_observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)

        noise = self.robot.noise_scale()
        k = np.zeros(N_SETTINGS)
        k[K_CHUNKS] = self.chunks_per_step
        k[K_SUBSTEPS] = self.chunk_ms // substep_ms
        k[K_DT_S] = substep_ms / 1000.0
        k[K_CHUNK_MS] = self.chunk_ms
        k[K_CHUNKS_PER_TICK] = self.chunks_per_tick
        k[K_STEP_CAP] = self.step_cap
        k[K_STOP_COAST] = 1.0 if stop_rule == "coast" else 0.0
        k[K_STOP_RADIUS] = self.stop_radius_m
        k[K_STOP_SPEED] = self.stop_speed_mps
        k[K_PROGRESS] = self.progress_reward_per_m
        k[K_TIME_PENALTY] = self.time_penalty
        k[K_REST_PENALTY] = self.rest_penalty_per_m
        k[K_DISC_RADIUS] = self.target_disc_radius_m
        k[K_SINCOS] = 1.0 if alpha_encoding == "sincos" else 0.0
        k[K_DISTANCE_SCALE] = float(distance_scale_m)
        k[K_DIRECTION_NOISE] = noise * self.robot.checkpoint_direction_noise_rad
        k[K_DISTANCE_NOISE] = noise * self.robot.checkpoint_distance_noise_rel
        k[K_IR_MAX] = self.robot.ir_max_reading
        origin_m = float(np.max(np.hypot(*self.robot.ir_origins_body_m.T), initial=0.0))
        k[K_IR_REACH] = origin_m + self.robot.ir_range_m + 1e-9
        self._k = k
        self._ir_noise = float(self._robot_params[P_IR_NOISE])

        n, n_ir, size = self.num_envs, self.robot.n_ir, self.layout.size
        self._state = np.zeros((n, 5))
        self._counts = np.zeros((n, 3), dtype=np.int64)
        self._target = np.zeros((n, 2))
        self._sensed = np.zeros((n, 2))
        self._ir = np.zeros((n, n_ir))
        self._best = np.zeros(n)
        self._first = np.zeros((n, len(eps)))
        self._leg = np.zeros(n)
        self._command = np.zeros((n, 2))
        self._obs = np.zeros((n, size), dtype=np.float32)
        self._final_obs = np.zeros((n, size), dtype=np.float32)
        self._reward = np.zeros(n)
        self._flags = np.zeros(n, dtype=np.uint8)
        self._outcome = np.zeros((n, N_OUTCOME))
        self._first_out = np.zeros((n, len(eps)))
        self._normals = np.zeros((n, 2 * self.chunks_per_step + 4))
        self._uniforms = np.zeros((n, 2 * n_ir + 2))
        self._actions = np.zeros((n, 2))
        self._all_true = np.ones(n, dtype=np.bool_)
        self._all_true.flags.writeable = False
        self._done: list[tuple[FloatArray, FloatArray]] = []
        self._started = False

    def _build(
        self,
        world: str | PathLike[str] | None,
        sim: str | Mapping[str, Any] | None,
        overrides: Sequence[str],
    ) -> None:
        """Robot, world and settings from the ``run`` config, as ReachingEnv builds them."""
        from hybridnav.app.build import build_experiment
        from hybridnav.envs.config import compose_run_config
        from hybridnav.sim.checks import check_start
        from hybridnav.sim.kinematic import KinematicBackend, packed_robot
        from hybridnav.world.files import resolve_world
        from hybridnav.world.geometry import solid_geometry

        cfg = compose_run_config(world, sim, overrides)
        name = cfg.sim.get("name")
        if name != "kinematic":
            raise HybridNavError(
                f"sim: BatchedReachingEnv steps the kinematic backend only, got sim={name}"
            )
        try:
            resolve_world(str(cfg.world))
        except HybridNavError as err:
            raise HybridNavError(f"world: {err}") from err
        experiment = build_experiment(cfg)
        self.cfg = cfg
        self.robot = experiment.robot
        self.initial_world = experiment.world
        self.settings = experiment.runtime.settings
        self.sim = experiment.runtime.sim
        if not isinstance(self.sim, KinematicBackend):
            kind = type(self.sim).__name__
            raise HybridNavError(
                f"sim: BatchedReachingEnv steps the kinematic backend only, got {kind}"
            )
        world_ = self.initial_world
        if world_.moving_obstacles or world_.changes:
            raise HybridNavError(
                f"world: {world_.source}: the reaching test's world must not have "
                "moving obstacles or timed changes"
            )
        geometry = solid_geometry(world_)
        check_start(world_, self.robot, ORIGIN, geometry)
        self._geometry = geometry
        self._segments = np.ascontiguousarray(
            np.hstack([geometry.segments, geometry.segment_reflectance[:, None]])
        ).reshape(-1, 5)
        self._circles = np.ascontiguousarray(
            np.hstack([geometry.circles, geometry.circle_reflectance[:, None]])
        ).reshape(-1, 4)
        self._moving = np.zeros((0, 7))
        self._robot_params = packed_robot(self.robot, self.sim.contact)
        self._rays = np.ascontiguousarray(
            np.hstack([self.robot.ir_origins_body_m, self.robot.ir_directions_body])
        )

    def _check_disc(self) -> None:
        """Every target on the disc must be inside the bounds and clear of every solid."""
        r = self.target_disc_radius_m
        b = self.initial_world.bounds
        seg, circles = self._geometry.segments, self._geometry.circles
        a, e = seg[:, 0:2], seg[:, 2:4] - seg[:, 0:2]
        t = np.clip(np.sum(-a * e, axis=1) / np.maximum(np.sum(e * e, axis=1), 1e-24), 0, 1)
        gaps = [np.hypot(*(a + t[:, None] * e).T), np.hypot(*circles[:, :2].T) - circles[:, 2]]
        gap = float(np.min(np.concatenate(gaps), initial=np.inf))
        inside = b.x_min_m < -r and r < b.x_max_m and b.y_min_m < -r and r < b.y_max_m
        if not inside or gap <= r:
            raise HybridNavError(
                f"target_disc_radius_m: a disc of {r} m about the origin reaches past the bounds "
                f"or into a solid of {self.initial_world.source}"
            )

    # -- gymnasium API ----------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsArray, dict[str, Any]]:
        """Every robot at rest at the origin facing +x with a new target uniform on the disc.

        ``options["targets"]`` ``(num_envs, 2)`` gives the first episodes' targets instead.
        The ended targets' outcomes are cleared.
        """
        super().reset(seed=seed)
        options = dict(options or {})
        reject_unknown_options(options, ("targets",))
        rng = self.np_random
        n = self.num_envs
        if "targets" in options:
            targets = np.asarray(options["targets"], dtype=np.float64)
            if targets.shape != (n, 2) or not np.all(np.isfinite(targets)):
                raise HybridNavError(
                    f"options['targets']: expected ({n}, 2) finite numbers, got shape "
                    f"{targets.shape}"
                )
            if np.any(np.hypot(*targets.T) > self.target_disc_radius_m):
                raise HybridNavError(
                    "options['targets']: every target must be on the target disc "
                    f"(radius {self.target_disc_radius_m} m)"
                )
        else:
            targets = disc_targets(rng, n, self.target_disc_radius_m)
        self._begin_robots(np.arange(n), targets)
        self._done = []
        self._started = True
        self._flags[:] = 0
        self._outcome[:] = 0.0
        infos = self._infos(np.zeros(n, dtype=np.bool_), self._state_outcome())
        return self._obs.copy(), infos

    def step(
        self, actions: npt.ArrayLike
    ) -> tuple[ObsArray, FloatArray, BoolArray, BoolArray, dict[str, Any]]:
        """Hold each robot's action x c* for ``step_ms``; end and reset targets by the rules."""
        if not self._started:
            raise RuntimeError("step() before reset()")
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, 2) or not np.all(np.isfinite(a)):
            raise HybridNavError(
                f"actions: must be ({self.num_envs}, 2) finite numbers (v_l, v_r) / c* in "
                f"[-1, 1], got shape {a.shape}"
            )
        rng = self.np_random
        rng.standard_normal(out=self._normals)
        u = self._uniforms
        rng.random(out=u)
        n_ir = self.robot.n_ir
        ir_part = u[:, : 2 * n_ir]
        ir_part *= 2.0 * self._ir_noise  # uniform on [-1, 1) x ir noise, as NoiseRows draws
        ir_part -= self._ir_noise
        kernel = _step_parallel if self.parallel else _step_serial
        kernel(a, self._normals, u, self._state, self._counts, self._target, self._sensed,
               self._ir, self._best, self._first, self._leg, self._command, self._obs,
               self._final_obs, self._reward, self._flags, self._outcome, self._first_out,
               self._robot_params, self._rays, self._segments, self._circles, self._moving,
               self.epsilons_m, self._k)  # fmt: skip
        flags = self._flags
        ended = (flags & 1).astype(np.bool_)
        again = np.flatnonzero(flags & 8)
        if len(again):
            self._begin_robots(again, disc_targets(rng, len(again), self.target_disc_radius_m))
        capped = (flags & 2).astype(np.bool_)
        outcome = np.where(ended[:, None], self._outcome, self._state_outcome())
        infos = self._infos(ended, outcome)
        if ended.any():
            self._finish(ended, infos)
        terminated = ended & ~capped
        return self._obs.copy(), self._reward.copy(), terminated, capped, infos

    def _begin_robots(self, which: IntArray, targets: FloatArray) -> None:
        """New episodes for robots ``which`` with ``targets``; drawn again while the stop rule
        holds at the start."""
        rng = self.np_random
        while len(which):
            sense = rng.standard_normal((len(which), 2))
            ir_noise = rng.uniform(-1.0, 1.0, (len(which), self.robot.n_ir)) * self._ir_noise
            again = np.zeros(len(which), dtype=np.bool_)
            _begin_some(np.ascontiguousarray(which, dtype=np.int64), targets, sense, ir_noise,
                        self._state, self._counts, self._target, self._sensed, self._ir,
                        self._best, self._first, self._leg, self._obs, again,
                        self._robot_params, self._rays, self._segments, self._circles,
                        self._moving, self.epsilons_m, self._k)  # fmt: skip
            which = which[again]
            targets = disc_targets(rng, len(which), self.target_disc_radius_m)

    def _state_outcome(self) -> FloatArray:
        """Outcome rows of robots whose target goes on: where they are now, no error yet."""
        out = np.zeros((self.num_envs, N_OUTCOME))
        out[:, O_T_MS] = self._counts[:, I_T_MS]
        out[:, O_X : O_HEADING + 1] = self._state[:, :3]
        out[:, O_TX : O_TY + 1] = self._target
        return out

    def _infos(self, ended: BoolArray, outcome: FloatArray) -> dict[str, Any]:
        """ReachingEnv's info keys as per-robot arrays, for the step just taken."""
        final = np.where(ended, outcome[:, O_FINAL], 0.0)
        capped = ended & (self._flags & 2).astype(np.bool_)
        info: dict[str, Any] = {
            "t_ms": outcome[:, O_T_MS].astype(np.int64),
            "pose": outcome[:, O_X : O_HEADING + 1].copy(),
            "target_m": outcome[:, O_TX : O_TY + 1].copy(),
            "target_ended": ended,
            "positioning_error_m": final,
            "capped": capped,
            "contact": (self._flags & 4).astype(np.bool_),
            "is_success": ended & (final < self.success_tolerance_m),
        }
        for key in list(info):
            info[f"_{key}"] = self._all_true
        return info

    def _finish(self, ended: BoolArray, infos: dict[str, Any]) -> None:
        """``final_obs``/``final_info`` as SyncVectorEnv gives them; keep the outcomes."""
        idx = np.flatnonzero(ended)
        final_obs = np.full(self.num_envs, None, dtype=object)
        rows = self._final_obs[idx]  # a copy: the next step reuses the buffer
        for n, i in enumerate(idx):  # only the robots that ended
            final_obs[i] = rows[n]
        final_info: dict[str, Any] = {}
        for key, value in list(infos.items()):
            if not key.startswith("_"):
                final_info[key] = value.copy()
                final_info[f"_{key}"] = ended
        infos["final_obs"] = final_obs
        infos["_final_obs"] = ended
        infos["final_info"] = final_info
        infos["_final_info"] = ended
        if self.record_outcomes:
            self._done.append((self._outcome[idx].copy(), self._first_out[idx].copy()))

    # -- what the user reads ----------------------------------------------------------------

    def outcomes(self) -> TargetOutcomes:
        """Every target ended since :meth:`reset` (or :meth:`clear_outcomes`), in the order
        they ended (by step, then robot), as the protocol's test records them."""
        k = len(self.epsilons_m)
        rows = (
            np.concatenate([r for r, _ in self._done]) if self._done else np.zeros((0, N_OUTCOME))
        )
        first = np.concatenate([f for _, f in self._done]) if self._done else np.zeros((0, k))
        return TargetOutcomes(
            final_m=rows[:, O_FINAL].copy(),
            closest_m=rows[:, O_CLOSEST].copy(),
            first_steps=first,
            ticks=rows[:, O_TICKS].copy(),
            capped=rows[:, O_CAPPED].copy(),
            legs_m=rows[:, O_LEG].copy(),
        )

    def metrics(self) -> ReachingMetrics:
        """E, P(epsilon), T(epsilon) and the capped fraction over :meth:`outcomes`."""
        out = self.outcomes()
        if not len(out.final_m):
            raise HybridNavError("metrics: no target has ended yet")
        return ReachingMetrics.of([out])

    def clear_outcomes(self) -> None:
        """Forget the ended targets' outcomes (they grow by one row per ended target)."""
        self._done = []

    @property
    def targets_m(self) -> FloatArray:
        """``(num_envs, 2)`` each robot's current target [m]."""
        return self._target.copy()

    @property
    def poses(self) -> FloatArray:
        """``(num_envs, 3)`` each robot's pose (x, y [m], heading [rad])."""
        return self._state[:, :3].copy()

    @property
    def wheels_mps(self) -> FloatArray:
        """``(num_envs, 2)`` each robot's wheel speeds [m/s]."""
        return self._state[:, 3:5].copy()

    @property
    def ir_readings(self) -> FloatArray:
        """``(num_envs, n_ir)`` the IR readings in the current observations."""
        return self._ir.copy()

    @property
    def sensed(self) -> FloatArray:
        """``(num_envs, 2)`` the target as sensed in the current observations: (alpha, d)."""
        return self._sensed.copy()
