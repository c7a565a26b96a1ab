"""The EKM's motor control and self-organisation steps, compiled (numba).

The equations are those of :mod:`hybridnav.control.ekm_equations`, compiled in as they are;
this module only strings them into one motor-control step (Eqs. 2-5) and one training step
(Eqs. 2-4, 6, 8).  The EKM plugin and the compiled trial loop both call these, so the
runtime and the trial loop give the same arrays.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numba import njit

from hybridnav._numba_cache import drop_stale_cache
from hybridnav.control.ekm_equations import (
    STEP_NORMALISED,
    angle_difference,
    motor_command,
    on_branch,
    scheduled,
)
from hybridnav.control.ekm_params import (
    DIRECT,
    E_ANNEAL_STEPS,
    E_BAND,
    E_BRANCH,
    E_C_STAR,
    E_EPSILON,
    E_ETA_FINAL,
    E_ETA_INITIAL,
    E_EXPLORE_FINAL,
    E_EXPLORE_INITIAL,
    E_FALLBACK,
    E_GAMMA_ALPHA,
    E_GAMMA_D,
    E_MAPPING,
    E_MATRIX_STEP,
    E_MIRROR_AFTER,
    E_MIRROR_MAX_D,
    E_MIRROR_MIN_D,
    E_REVERSAL,
    E_SCHEDULE,
    E_SIGMA_FINAL,
    E_SIGMA_INITIAL,
    REVERSAL_MIRROR,
)

_HERE = Path(__file__).resolve()
drop_stale_cache(
    __file__, [_HERE, _HERE.parent / "ekm_equations.py", _HERE.parent / "ekm_params.py"]
)


@njit(cache=True)
def ekm_command(alpha_rad, d_m, weights, matrices, outputs, params):
    """Motor control (§2.2), for a target behind through the reversal mirror if so set.

    ``reversal: mirror`` (a departure, docs/ekm.md): a differential drive that reverses both
    wheels from rest mirrors its move front to back, (alpha, d) -> (pi - alpha, d).  A
    target behind the robot (|alpha| > pi/2) at least ``mirror_min_distance_m`` away gets
    the negated command the map gives for its mirror image in front.  Closer in, the map
    alone makes the final approach: switching ends there made the robot dither.
    """
    if _through_mirror(alpha_rad, d_m, params):
        left, right = map_command(mirrored(alpha_rad), d_m, weights, matrices, outputs, params)
        return -left, -right
    return map_command(alpha_rad, d_m, weights, matrices, outputs, params)


@njit(cache=True)
def nearest_neuron(alpha_rad, d_m, weights, gamma_alpha, gamma_d, band_rad):
    """Eq. 2 (with Eqs. 3-4) in one pass over the neurons, without temporary arrays.

    :func:`~hybridnav.control.ekm_equations.winner` is the vectorised statement of the same
    rule (a test holds the two equal); it allocated five arrays a call, which cost a fifth
    of a training trial.  Squared distances order the neurons as Eq. 3's distances do.
    """
    n = weights.shape[0]
    floor_gap = np.inf
    if band_rad < np.inf:
        for i in range(n):
            floor_gap = min(floor_gap, abs(angle_difference(alpha_rad, weights[i, 0])))
    best, best_i = np.inf, 0
    for i in range(n):
        d_alpha = angle_difference(alpha_rad, weights[i, 0])
        if band_rad < np.inf and abs(d_alpha) > floor_gap + band_rad:
            continue
        d_d = d_m - weights[i, 1]
        distance2 = gamma_alpha * d_alpha * d_alpha + gamma_d * d_d * d_d
        if distance2 < best:
            best, best_i = distance2, i
    return best_i


@njit(cache=True)
def _through_mirror(alpha_rad, d_m, params):
    """Whether ``reversal: mirror`` serves (alpha, d): behind the robot, neither too close nor
    too far."""
    return (
        int(params[E_REVERSAL]) == REVERSAL_MIRROR
        and abs(alpha_rad) > 0.5 * math.pi
        and params[E_MIRROR_MIN_D] <= d_m <= params[E_MIRROR_MAX_D]
    )


@njit(cache=True)
def mirrored(alpha_rad):
    """A direction reflected front to back, pi - alpha, in [-pi, pi)."""
    return angle_difference(math.pi - alpha_rad, 0.0)


@njit(cache=True)
def map_command(alpha_rad, d_m, weights, matrices, outputs, params):
    """Motor control (§2.2): the winner for u_p = (alpha, d), then c_p by Eq. 5 (or c_k).

    A map whose outputs overflowed (the plain Eq. 8 step can diverge) commands a stop
    rather than a non-finite speed.
    """
    k = nearest_neuron(
        alpha_rad, d_m, weights, params[E_GAMMA_ALPHA], params[E_GAMMA_D], params[E_BAND]
    )
    if int(params[E_MAPPING]) == DIRECT:
        left, right = outputs[k, 0], outputs[k, 1]
    else:
        alpha_k = alpha_rad
        if params[E_BRANCH] > 0.5:
            alpha_k = on_branch(alpha_rad, weights[k, 0])
        left, right = motor_command(
            matrices[k], alpha_k, d_m, weights[k], params[E_C_STAR], int(params[E_FALLBACK])
        )
    if not (math.isfinite(left) and math.isfinite(right)):
        return 0.0, 0.0
    return left, right


@njit(cache=True)
def ekm_learn(
    v_alpha_rad, v_d_m, c_left, c_right, weights, matrices, outputs, lattice, params, step
):
    """Self-organised training (§2.3, steps 4-6) in place, as update number ``step``.

    The winner for the displacement v (Eq. 2), then Eq. 8 (or its direct-mapping analogue)
    and Eq. 6 over its Gaussian neighbourhood, with eta and the width from their schedules.
    Returns the winner.

    With ``reversal: mirror``, from update ``mirror_learning_after_updates`` on, a move that
    ended behind the robot (|alpha| > pi/2), however short, is learned as its mirror image,
    (pi - alpha, d) with -c: the map keeps the front half.  (Mirroring only the moves the
    command mirror serves, d >= mirror_min_distance_m, passed the CI-sized test but gave
    E 2.0 mm and 4 % capped at paper scale.)
    """
    if (
        int(params[E_REVERSAL]) == REVERSAL_MIRROR
        and step >= params[E_MIRROR_AFTER]
        and abs(v_alpha_rad) > 0.5 * math.pi
    ):
        v_alpha_rad, c_left, c_right = mirrored(v_alpha_rad), -c_left, -c_right
    k = nearest_neuron(
        v_alpha_rad, v_d_m, weights, params[E_GAMMA_ALPHA], params[E_GAMMA_D], params[E_BAND]
    )
    kind = int(params[E_SCHEDULE])
    anneal = params[E_ANNEAL_STEPS]
    eta = scheduled(params[E_ETA_INITIAL], params[E_ETA_FINAL], step, anneal, kind)
    sigma = scheduled(params[E_SIGMA_INITIAL], params[E_SIGMA_FINAL], step, anneal, kind)
    # Eqs. 6 and 8 (or the direct analogue) fused into one pass over the neurons: the
    # vectorised forms in ekm_equations allocate a temporary per operation and ran 3x
    # slower here; a test checks this pass against them
    direct = int(params[E_MAPPING]) == DIRECT
    branch = params[E_BRANCH] > 0.5
    normalised = int(params[E_MATRIX_STEP]) == STEP_NORMALISED
    epsilon = params[E_EPSILON]
    two_sigma2 = 2.0 * sigma * sigma
    # G(k, i) = g(row gap) g(column gap) on the lattice's whole-number coordinates: a table
    # of g for each gap costs a few exps per update instead of one per neuron
    span = int(
        max(lattice[:, 0].max() - lattice[:, 0].min(), lattice[:, 1].max() - lattice[:, 1].min())
    )
    gauss = np.empty(span + 1)
    for m in range(span + 1):
        gauss[m] = math.exp(-(m * m) / two_sigma2)
    for i in range(weights.shape[0]):
        d_row = abs(lattice[i, 0] - lattice[k, 0])
        d_col = abs(lattice[i, 1] - lattice[k, 1])
        rate = eta * gauss[int(d_row)] * gauss[int(d_col)]
        w_alpha = weights[i, 0]
        if direct:
            outputs[i, 0] += rate * (c_left - outputs[i, 0])
            outputs[i, 1] += rate * (c_right - outputs[i, 1])
        else:
            va = w_alpha + angle_difference(v_alpha_rad, w_alpha) if branch else v_alpha_rad
            err_left = c_left - (matrices[i, 0, 0] * va + matrices[i, 0, 1] * v_d_m)
            err_right = c_right - (matrices[i, 1, 0] * va + matrices[i, 1, 1] * v_d_m)
            step_rate = rate / (va * va + v_d_m * v_d_m + epsilon) if normalised else rate
            matrices[i, 0, 0] += step_rate * err_left * va
            matrices[i, 0, 1] += step_rate * err_left * v_d_m
            matrices[i, 1, 0] += step_rate * err_right * va
            matrices[i, 1, 1] += step_rate * err_right * v_d_m
        weights[i, 0] = w_alpha + rate * angle_difference(v_alpha_rad, w_alpha)
        weights[i, 1] += rate * (v_d_m - weights[i, 1])
        # wrap only what left [-pi, pi): re-wrapping the rest would round them
        if not -math.pi <= weights[i, 0] < math.pi:
            weights[i, 0] = angle_difference(weights[i, 0], 0.0)
    return k


@njit(cache=True)
def exploration_std(params, step):
    """The training-time command noise [m/s] after ``step`` updates (annealed like eta)."""
    if params[E_EXPLORE_INITIAL] <= 0.0:
        return 0.0
    return scheduled(
        params[E_EXPLORE_INITIAL],
        params[E_EXPLORE_FINAL],
        step,
        params[E_ANNEAL_STEPS],
        int(params[E_SCHEDULE]),
    )


@njit(cache=True)
def explored(left, right, draw_left, draw_right, params, step):
    """c_p perturbed for exploration while training, kept within c*."""
    std = exploration_std(params, step)
    c_star = params[E_C_STAR]
    left = min(max(left + std * draw_left, -c_star), c_star)
    right = min(max(right + std * draw_right, -c_star), c_star)
    return left, right
