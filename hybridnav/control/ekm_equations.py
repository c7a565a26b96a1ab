"""The Extended Kohonen Map's equations (§2.2-2.3): short pure functions over all neurons.

Every function is plain numpy on arrays of neurons and runs as it is when called from
Python (the tests check each against hand-computed values); ``register_jitable`` lets the
compiled EKM step and training loop (:mod:`hybridnav.control.ekm_kernel`) compile these
very functions in.  Scalars come in as floats and options as small integers, for numba.

Shapes: ``weights`` ``(N, 2)`` rows w_i = (alpha_i [rad], d_i [m]); ``matrices`` ``(N, 2, 2)``
the control matrices M_i [m/s per rad, m/s per m]; ``outputs`` ``(N, 2)`` the direct
mapping's commands c_i [m/s]; ``lattice`` ``(N, 2)`` each neuron's (row, column) in the map.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba.extending import register_jitable

from hybridnav.signals import FloatArray

TWO_PI = 2.0 * math.pi

# Eq. 5 beyond c*: what the winner commands for a target it cannot reach in one step
FALLBACK_PAPER = 0  # M_k w_k, the paper's rule: the move the neuron encodes
FALLBACK_SCALE = 1  # M_k u_p scaled down until the faster wheel runs at c*
FALLBACK_BEARING = 2  # M_k (alpha, d') with d' the farthest distance on that bearing within c*
FALLBACKS = {"paper": FALLBACK_PAPER, "scale": FALLBACK_SCALE, "bearing": FALLBACK_BEARING}

# Eq. 8's step
STEP_GRADIENT = 0  # the paper's plain gradient step
STEP_NORMALISED = 1  # divided by |v|^2 + epsilon (normalised LMS)
MATRIX_STEPS = {"gradient": STEP_GRADIENT, "normalised": STEP_NORMALISED}

# schedules of eta and the neighbourhood width over training
SCHEDULE_CONSTANT = 0  # the paper's constant learning rate
SCHEDULE_EXPONENTIAL = 1
SCHEDULE_LINEAR = 2
SCHEDULES = {
    "constant": SCHEDULE_CONSTANT,
    "exponential": SCHEDULE_EXPONENTIAL,
    "linear": SCHEDULE_LINEAR,
}


@register_jitable
def angle_difference(a_rad: Any, b_rad: Any) -> Any:
    """``a - b`` wrapped into [-pi, pi): directions just either side of +-pi are close."""
    d = a_rad - b_rad
    # floor, not %: a float remainder costs ~20 ns an element, and this runs over every neuron
    return d - TWO_PI * np.floor((d + math.pi) / TWO_PI)


@register_jitable
def on_branch(alpha_rad: Any, centres_rad: Any) -> Any:
    """alpha written as the angle nearest each centre (alpha + 2 pi n): continuous around it.

    A linear model c = M (alpha, d) around a neuron at alpha_i = 3.1 rad must see a target at
    -3.1 rad as 3.18 rad, not as a direction 6 rad away: :func:`angle_difference` already
    treats the two as close when choosing the winner.
    """
    return centres_rad + angle_difference(alpha_rad, centres_rad)


@register_jitable
def weighted_distance(
    alpha_rad: float, d_m: float, weights: FloatArray, gamma_alpha: float, gamma_d: float
) -> FloatArray:
    """Eq. 3: D(u_p, w_i) = (gamma_alpha (alpha - alpha_i)^2 + gamma_d (d - d_i)^2)^(1/2)."""
    d_alpha = angle_difference(alpha_rad, weights[:, 0])
    d_d = d_m - weights[:, 1]
    return np.sqrt(gamma_alpha * d_alpha * d_alpha + gamma_d * d_d * d_d)


@register_jitable
def direction_candidates(alpha_rad: float, weights: FloatArray, band_rad: float) -> FloatArray:
    """Eq. 4: the set A(alpha) of neurons encoding directions most similar to alpha.

    The paper's strict reading is ``band_rad = 0``: only the neurons nearest in angle.  A
    positive band admits every neuron within that much of the nearest; ``inf`` admits all,
    which leaves plain Eq. 3.
    """
    gap = np.abs(angle_difference(alpha_rad, weights[:, 0]))
    return gap <= gap.min() + band_rad


@register_jitable
def winner(
    alpha_rad: float,
    d_m: float,
    weights: FloatArray,
    gamma_alpha: float,
    gamma_d: float,
    band_rad: float,
) -> int:
    """Eq. 2: the neuron k nearest to u_p by Eq. 3 among the direction candidates A(alpha)."""
    distance = weighted_distance(alpha_rad, d_m, weights, gamma_alpha, gamma_d)
    if band_rad < np.inf:
        distance = np.where(direction_candidates(alpha_rad, weights, band_rad), distance, np.inf)
    return int(np.argmin(distance))


@register_jitable
def linear_command(matrix: FloatArray, alpha_rad: float, d_m: float) -> tuple[float, float]:
    """Eq. 1 for one neuron: c = M (alpha, d)^T as (v_l, v_r) [m/s]."""
    return (
        matrix[0, 0] * alpha_rad + matrix[0, 1] * d_m,
        matrix[1, 0] * alpha_rad + matrix[1, 1] * d_m,
    )


@register_jitable
def motor_command(
    matrix: FloatArray,
    alpha_rad: float,
    d_m: float,
    w_k: FloatArray,
    c_star_mps: float,
    fallback: int,
) -> tuple[float, float]:
    """Eq. 5: c_p = M_k u_p when both wheels are within c*, otherwise the fallback.

    ``FALLBACK_PAPER`` is the paper's M_k w_k.  ``FALLBACK_SCALE`` shrinks M_k u_p until the
    faster wheel is at c*, keeping the ratio of the wheels and so the turn: saturating the
    wheels separately would lose it (§2.2).  ``FALLBACK_BEARING`` treats the target as if it
    sat on the same bearing at the farthest distance d' <= d whose command is within c*
    (scaling as above when even d' = 0 is not).
    """
    left, right = linear_command(matrix, alpha_rad, d_m)
    if abs(left) <= c_star_mps and abs(right) <= c_star_mps:
        return left, right
    if fallback == FALLBACK_PAPER:
        return linear_command(matrix, w_k[0], w_k[1])
    if fallback == FALLBACK_BEARING:
        # each wheel j is within c* on an interval of d' (it is linear in d'): intersect them
        low, high = 0.0, d_m
        for j in range(2):
            a = matrix[j, 0] * alpha_rad
            b = matrix[j, 1]
            if b != 0.0:
                r1, r2 = (-c_star_mps - a) / b, (c_star_mps - a) / b
                low, high = max(low, min(r1, r2)), min(high, max(r1, r2))
            elif abs(a) > c_star_mps:
                low, high = 1.0, 0.0
        if low <= high:
            return linear_command(matrix, alpha_rad, high)
    scale = c_star_mps / max(abs(left), abs(right))
    return left * scale, right * scale


@register_jitable
def neighbourhood(lattice: FloatArray, k: int, sigma: float) -> FloatArray:
    """G(k, i): a Gaussian of the lattice distance between neurons k and i (Eqs. 6-8)."""
    d_row = lattice[:, 0] - lattice[k, 0]
    d_col = lattice[:, 1] - lattice[k, 1]
    return np.exp(-(d_row * d_row + d_col * d_col) / (2.0 * sigma * sigma))


@register_jitable
def weight_update(
    weights: FloatArray, v_alpha_rad: float, v_d_m: float, eta: float, g: FloatArray
) -> FloatArray:
    """Eq. 6: Delta w_i = eta G(k, i) (v - w_i), the angle difference taken the short way."""
    delta = np.empty_like(weights)
    delta[:, 0] = eta * g * angle_difference(v_alpha_rad, weights[:, 0])
    delta[:, 1] = eta * g * (v_d_m - weights[:, 1])
    return delta


@register_jitable
def control_matrix_update(
    matrices: FloatArray,
    v_alpha_rad: FloatArray,
    v_d_m: float,
    c_left_mps: float,
    c_right_mps: float,
    eta: float,
    g: FloatArray,
    step: int,
    epsilon: float,
) -> FloatArray:
    """Eq. 8: Delta M_i = eta G(k, i) (c_p - M_i v) v^T, the gradient of Eq. 7's error.

    ``v_alpha_rad`` is a float, or ``(N,)`` when each neuron sees v on its own branch.

    ``STEP_NORMALISED`` divides the step by |v|^2 + epsilon: the plain step is stable only
    while eta G |v|^2 < 2, and a move's |v| spans two orders of magnitude.
    """
    err_left = c_left_mps - (matrices[:, 0, 0] * v_alpha_rad + matrices[:, 0, 1] * v_d_m)
    err_right = c_right_mps - (matrices[:, 1, 0] * v_alpha_rad + matrices[:, 1, 1] * v_d_m)
    rate = eta * g
    if step == STEP_NORMALISED:
        rate = rate / (v_alpha_rad * v_alpha_rad + v_d_m * v_d_m + epsilon)
    delta = np.empty_like(matrices)
    delta[:, 0, 0] = rate * err_left * v_alpha_rad
    delta[:, 0, 1] = rate * err_left * v_d_m
    delta[:, 1, 0] = rate * err_right * v_alpha_rad
    delta[:, 1, 1] = rate * err_right * v_d_m
    return delta


@register_jitable
def direct_output_update(
    outputs: FloatArray, c_left_mps: float, c_right_mps: float, eta: float, g: FloatArray
) -> FloatArray:
    """Direct mapping's analogue of Eq. 8: Delta c_i = eta G(k, i) (c_p - c_i)."""
    delta = np.empty_like(outputs)
    delta[:, 0] = eta * g * (c_left_mps - outputs[:, 0])
    delta[:, 1] = eta * g * (c_right_mps - outputs[:, 1])
    return delta


@register_jitable
def scheduled(initial: float, final: float, step: float, anneal_steps: float, kind: int) -> float:
    """A learning rate or neighbourhood width after ``step`` updates of an annealing schedule.

    It moves from ``initial`` to ``final`` over ``anneal_steps`` updates and stays there.
    """
    if kind == SCHEDULE_CONSTANT or anneal_steps <= 0.0:
        return initial
    fraction = min(step / anneal_steps, 1.0)
    if kind == SCHEDULE_LINEAR:
        return initial + (final - initial) * fraction
    return initial * (final / initial) ** fraction


def regular_lattice(rows: int, cols: int) -> FloatArray:
    """``(rows * cols, 2)`` lattice coordinates (row, column), row-major."""
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    return np.stack([r.ravel(), c.ravel()], axis=1).astype(np.float64)


def regular_weights(rows: int, cols: int, max_distance_m: float) -> FloatArray:
    """§3.1's initial sensory weights: a regular grid over the sensory space.

    Rows span directions at the centres of ``rows`` equal sectors of the circle (an odd
    count puts a row straight ahead, and none duplicates -pi as +pi); columns span
    distances from 0 to ``max_distance_m``.
    """
    # pi (2j + 1 - rows) / rows: exactly symmetric, exactly 0 in the middle of an odd count
    alphas = math.pi * (2.0 * np.arange(rows) + 1.0 - rows) / rows
    distances = np.linspace(0.0, max_distance_m, cols)
    a, d = np.meshgrid(alphas, distances, indexing="ij")
    return np.stack([a.ravel(), d.ravel()], axis=1)
