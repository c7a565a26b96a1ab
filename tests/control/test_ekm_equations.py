"""The EKM's equations (§2.2-2.3, Eqs. 1-8) against hand-computed values, and the compiled steps.

Every expected value below is worked by hand in the comments next to it (small numbers,
mostly exact in binary); none is copied from running the code.  The last sections check
the compiled motor-control and training steps make physical sense and agree with a plain
Python composition of the same equation functions.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from hybridnav.control.ekm_equations import (
    FALLBACK_BEARING,
    FALLBACK_PAPER,
    FALLBACK_SCALE,
    SCHEDULE_CONSTANT,
    SCHEDULE_EXPONENTIAL,
    SCHEDULE_LINEAR,
    STEP_GRADIENT,
    STEP_NORMALISED,
    angle_difference,
    control_matrix_update,
    direct_output_update,
    direction_candidates,
    linear_command,
    motor_command,
    neighbourhood,
    on_branch,
    regular_lattice,
    regular_weights,
    scheduled,
    weight_update,
    weighted_distance,
    winner,
)
from hybridnav.control.ekm_kernel import ekm_command, ekm_learn, nearest_neuron
from hybridnav.control.ekm_params import (
    DIRECT,
    E_ANNEAL_STEPS,
    E_BAND,
    E_BRANCH,
    E_C_STAR,
    E_EPSILON,
    E_ETA_FINAL,
    E_ETA_INITIAL,
    E_FALLBACK,
    E_GAMMA_ALPHA,
    E_GAMMA_D,
    E_MAPPING,
    E_MATRIX_STEP,
    E_SCHEDULE,
    E_SIGMA_FINAL,
    E_SIGMA_INITIAL,
    INDIRECT,
    N_PARAMS,
)

PI = math.pi
INF = math.inf
E12 = math.exp(-0.5)  # G between lattice neighbours one step apart, sigma = 1
E1 = math.exp(-1.0)  # G between diagonal lattice neighbours (squared distance 2), sigma = 1
# G(0, i) on the 2x2 lattice [(0,0), (0,1), (1,0), (1,1)] with sigma = 1
G_2X2 = np.array([1.0, E12, E12, E1])

_PARAM_INDEX = {
    "mapping": E_MAPPING,
    "gamma_alpha": E_GAMMA_ALPHA,
    "gamma_d": E_GAMMA_D,
    "band": E_BAND,
    "fallback": E_FALLBACK,
    "c_star": E_C_STAR,
    "eta_initial": E_ETA_INITIAL,
    "eta_final": E_ETA_FINAL,
    "sigma_initial": E_SIGMA_INITIAL,
    "sigma_final": E_SIGMA_FINAL,
    "anneal_steps": E_ANNEAL_STEPS,
    "schedule": E_SCHEDULE,
    "matrix_step": E_MATRIX_STEP,
    "epsilon": E_EPSILON,
    "branch": E_BRANCH,
}


def make_params(**values: float) -> np.ndarray:
    """The packed parameter vector: indirect, plain Eq. 3, paper fallback, constant eta 0.5."""
    defaults = {
        "mapping": INDIRECT,
        "gamma_alpha": 1.0,
        "gamma_d": 1.0,
        "band": INF,
        "fallback": FALLBACK_PAPER,
        "c_star": 0.16,
        "eta_initial": 0.5,
        "eta_final": 0.5,
        "sigma_initial": 1.0,
        "sigma_final": 1.0,
        "anneal_steps": 0.0,
        "schedule": SCHEDULE_CONSTANT,
        "matrix_step": STEP_NORMALISED,
        "epsilon": 1e-3,
        "branch": 0.0,
    }
    unknown = set(values) - set(defaults)
    assert not unknown, unknown
    defaults.update(values)
    params = np.zeros(N_PARAMS)
    for name, value in defaults.items():
        params[_PARAM_INDEX[name]] = value
    return params


# --------------------------------------------------------------------------- angles


@pytest.mark.parametrize(
    ("a", "b", "expected"),
    [
        (0.5, 0.25, 0.25),  # no wrap needed
        (3.1, -3.1, 6.2 - 2 * PI),  # 6.2 rad is -0.0832 rad the short way
        (-3.1, 3.1, 2 * PI - 6.2),  # +0.0832
        (PI, 0.0, -PI),  # +pi itself is outside [-pi, pi): it maps to -pi
        (-PI, 0.0, -PI),  # -pi stays
        (5.0, 0.0, 5.0 - 2 * PI),  # -1.2832
        (0.0, 7.0, 4 * PI - 7.0 - 2 * PI),  # -7 + 2 pi = -0.7168
    ],
)
def test_angle_difference_wraps_into_half_open_interval(
    a: float, b: float, expected: float
) -> None:
    got = angle_difference(a, b)
    assert got == pytest.approx(expected, abs=1e-12)
    assert -PI <= got < PI


def test_angle_difference_of_arrays_stays_in_range() -> None:
    a = np.linspace(-20.0, 20.0, 4001)
    got = angle_difference(a, 0.3)
    assert np.all(got >= -PI)
    assert np.all(got < PI)
    # the same angle up to whole turns: cos and sin agree
    np.testing.assert_allclose(np.cos(got), np.cos(a - 0.3), atol=1e-12)
    np.testing.assert_allclose(np.sin(got), np.sin(a - 0.3), atol=1e-12)


@pytest.mark.parametrize(
    ("alpha", "centre", "expected"),
    [
        (-3.1, 3.1, 2 * PI - 3.1),  # 3.1832: just past +pi, next to the centre
        (3.1, -3.1, 3.1 - 2 * PI),  # -3.1832
        (0.2, 0.5, 0.2),  # already the nearest branch
        (0.2 + 4 * PI, 0.0, 0.2),  # two whole turns removed
    ],
)
def test_on_branch_writes_alpha_nearest_the_centre(
    alpha: float, centre: float, expected: float
) -> None:
    got = on_branch(alpha, centre)
    assert got == pytest.approx(expected, abs=1e-12)
    assert abs(got - centre) <= PI


def test_on_branch_is_per_neuron_for_an_array_of_centres() -> None:
    # -3.1 near 3.1 is 2 pi - 3.1; near 0 it is -3.1; near -3.0 it is -3.1
    got = on_branch(-3.1, np.array([3.1, 0.0, -3.0]))
    np.testing.assert_allclose(got, [2 * PI - 3.1, -3.1, -3.1], atol=1e-12)


# --------------------------------------------------------------------------- Eq. 3


def test_weighted_distance_weighs_angle_and_distance_separately() -> None:
    # u = (0.5, 3), gamma_alpha = 4, gamma_d = 0.25
    # (0, 3):   4 * 0.5^2 + 0.25 * 0^2  = 1        -> 1
    # (1.5, 1): 4 * 1^2   + 0.25 * 2^2  = 4 + 1    -> sqrt(5)
    # (0.5, 7): 4 * 0^2   + 0.25 * 4^2  = 4        -> 2
    weights = np.array([[0.0, 3.0], [1.5, 1.0], [0.5, 7.0]])
    got = weighted_distance(0.5, 3.0, weights, 4.0, 0.25)
    np.testing.assert_allclose(got, [1.0, math.sqrt(5.0), 2.0], rtol=1e-12)


def test_weighted_distance_takes_the_angle_the_short_way() -> None:
    # u = (-3.0, 1), w = (3.0, 1): angle gap 2 pi - 6 = 0.2832, not 6; gamma_alpha = 4
    # D = sqrt(4 * (2 pi - 6)^2) = 2 (2 pi - 6)
    weights = np.array([[3.0, 1.0]])
    got = weighted_distance(-3.0, 1.0, weights, 4.0, 1.0)
    np.testing.assert_allclose(got, [2.0 * (2 * PI - 6.0)], rtol=1e-12)


# --------------------------------------------------------------------------- Eq. 4


@pytest.mark.parametrize(
    ("band", "expected"),
    [
        (0.0, [True, False, False, True]),  # only the nearest gap, 0.1 (twice)
        (0.15, [True, False, True, True]),  # gaps <= 0.1 + 0.15 = 0.25: 0.1, 0.2, 0.1
        (INF, [True, True, True, True]),  # all
    ],
    ids=["strict", "band", "all"],
)
def test_direction_candidates(band: float, expected: list[bool]) -> None:
    # alpha = 0; neuron directions 0.1, 0.3, -0.2, 0.1 -> gaps 0.1, 0.3, 0.2, 0.1
    weights = np.array([[0.1, 0.0], [0.3, 1.0], [-0.2, 2.0], [0.1, 3.0]])
    got = direction_candidates(0.0, weights, band)
    assert got.tolist() == expected


def test_direction_candidates_across_the_wrap() -> None:
    # alpha = 3.1; directions -3.1 (gap 2 pi - 6.2 = 0.0832) and 2.9 (gap 0.2)
    weights = np.array([[-3.1, 0.0], [2.9, 0.0]])
    assert direction_candidates(3.1, weights, 0.0).tolist() == [True, False]


# --------------------------------------------------------------------------- Eq. 2


@pytest.mark.parametrize(
    ("band", "expected"),
    [
        (0.0, 0),  # strict: A = {0} (gap 0.05 < 0.25), whatever the distances
        (0.1, 0),  # gaps <= 0.05 + 0.1 = 0.15: still only neuron 0
        (0.3, 1),  # gaps <= 0.35: both compete, and Eq. 3 picks neuron 1
        (INF, 1),  # plain Eq. 3: D_0 = sqrt(0.05^2 + 4^2) = 4.0003, D_1 = sqrt(0.25^2) = 0.25
    ],
)
def test_winner_direction_has_priority_over_distance(band: float, expected: int) -> None:
    # u = (0.05, 1); neuron 0 = (0, 5) points the right way but is far; neuron 1 = (0.3, 1)
    weights = np.array([[0.0, 5.0], [0.3, 1.0]])
    assert winner(0.05, 1.0, weights, 1.0, 1.0, band) == expected


@pytest.mark.parametrize(("band", "expected"), [(0.0, 1), (INF, 0)], ids=["strict", "plain"])
def test_winner_across_the_wrap(band: float, expected: int) -> None:
    # u = (-3.1, 1); neurons (2.9, 1), (3.1, 2), (-2.8, 1)
    # angle gaps the short way: 2 pi - 6.0 = 0.2832, 2 pi - 6.2 = 0.0832, 0.3
    #   (naively |alpha - alpha_i| = 6.0, 6.2, 0.3 would pick neuron 2)
    # strict: A = {1}                                        -> 1
    # plain Eq. 3 (gammas 1): D = 0.2832, sqrt(0.0832^2 + 1) = 1.003, 0.3 -> 0
    weights = np.array([[2.9, 1.0], [3.1, 2.0], [-2.8, 1.0]])
    assert winner(-3.1, 1.0, weights, 1.0, 1.0, band) == expected


def test_winner_strict_picks_by_distance_within_the_nearest_direction() -> None:
    # three neurons share the nearest direction 0: among them d = 0.2 is nearest to 0.19
    weights = np.array([[0.0, 0.0], [0.0, 0.1], [0.0, 0.2], [0.05, 0.19]])
    # alpha = 0.01: gaps 0.01 (x3) and 0.04 -> A = {0, 1, 2} -> neuron 2
    assert winner(0.01, 0.19, weights, 1.0, 1000.0, 0.0) == 2


# --------------------------------------------------------------------------- Eqs. 1 and 5

# M = [[-0.25, 0.5], [0.25, 0.5]]: left = -0.25 alpha + 0.5 d, right = 0.25 alpha + 0.5 d
TURN_M = np.array([[-0.25, 0.5], [0.25, 0.5]])
TURN_W = np.array([0.25, 0.5])  # the winner's w_k


def test_linear_command() -> None:
    # [[1, 2], [3, 4]] (0.5, 0.25) = (0.5 + 0.5, 1.5 + 1.0) = (1.0, 2.5)
    assert linear_command(np.array([[1.0, 2.0], [3.0, 4.0]]), 0.5, 0.25) == (1.0, 2.5)


@pytest.mark.parametrize("fallback", [FALLBACK_PAPER, FALLBACK_SCALE, FALLBACK_BEARING])
@pytest.mark.parametrize(
    ("matrix", "alpha", "d", "c_star", "expected"),
    [
        # (-0.125 + 0.25, 0.125 + 0.25) = (0.125, 0.375): well inside c* = 0.5
        (TURN_M, 0.5, 0.5, 0.5, (0.125, 0.375)),
        # the same with c* = 0.375 exactly: the boundary counts as inside
        (TURN_M, 0.5, 0.5, 0.375, (0.125, 0.375)),
        # [[-0.5, 0.25], [0.5, 0.25]] (1, 0) = (-0.5, 0.5) with c* = 0.5: both wheels on +-c*
        (np.array([[-0.5, 0.25], [0.5, 0.25]]), 1.0, 0.0, 0.5, (-0.5, 0.5)),
    ],
    ids=["inside", "at-c-star", "at-minus-c-star"],
)
def test_motor_command_within_c_star_is_m_u(
    matrix: np.ndarray,
    alpha: float,
    d: float,
    c_star: float,
    expected: tuple[float, float],
    fallback: int,
) -> None:
    assert motor_command(matrix, alpha, d, TURN_W, c_star, fallback) == expected


def test_motor_command_beyond_c_star_paper_returns_m_w() -> None:
    # M u = (-0.125 + 1, 0.125 + 1) = (0.875, 1.125), beyond c* = 0.5
    # M w_k = M (0.25, 0.5) = (-0.0625 + 0.25, 0.0625 + 0.25) = (0.1875, 0.3125)
    got = motor_command(TURN_M, 0.5, 2.0, TURN_W, 0.5, FALLBACK_PAPER)
    assert got == (0.1875, 0.3125)


@pytest.mark.parametrize(
    ("matrix", "alpha", "d", "expected"),
    [
        # M u = (0.875, 1.125): scale 0.5 / 1.125 = 4/9 -> (3.5/9, 0.5)
        (TURN_M, 0.5, 2.0, (3.5 / 9.0, 0.5)),
        # [[0.5, -0.25], [0.25, 0.25]] (-2, 1) = (-1 - 0.25, -0.5 + 0.25) = (-1.25, -0.25)
        # the faster wheel is the negative one: scale 0.5 / 1.25 = 0.4 -> (-0.5, -0.1)
        (np.array([[0.5, -0.25], [0.25, 0.25]]), -2.0, 1.0, (-0.5, -0.1)),
    ],
)
def test_motor_command_beyond_c_star_scale_keeps_the_wheel_ratio(
    matrix: np.ndarray, alpha: float, d: float, expected: tuple[float, float]
) -> None:
    unscaled = linear_command(matrix, alpha, d)
    left, right = motor_command(matrix, alpha, d, TURN_W, 0.5, FALLBACK_SCALE)
    assert (left, right) == pytest.approx(expected, abs=1e-12)
    assert max(abs(left), abs(right)) == pytest.approx(0.5, abs=1e-15)
    assert left * unscaled[1] == pytest.approx(right * unscaled[0], abs=1e-12)


@pytest.mark.parametrize(
    ("matrix", "alpha", "d", "expected"),
    [
        # left(d') = -0.125 + 0.5 d' in [-0.5, 0.5]  <=>  d' in [-0.75, 1.25]
        # right(d') = 0.125 + 0.5 d' in [-0.5, 0.5]  <=>  d' in [-1.25, 0.75]
        # with 0 <= d' <= 2: d' = 0.75 -> (-0.125 + 0.375, 0.125 + 0.375) = (0.25, 0.5)
        (TURN_M, 0.5, 2.0, (0.25, 0.5)),
        # [[-0.5, 0.25], [0.5, 0.25]], alpha = 1, d = 1: M u = (-0.25, 0.75)
        # left(d') = -0.5 + 0.25 d' in [-0.5, 0.5] <=> d' in [0, 4]
        # right(d') = 0.5 + 0.25 d' in [-0.5, 0.5] <=> d' in [-4, 0]   -> d' = 0: (-0.5, 0.5)
        (np.array([[-0.5, 0.25], [0.5, 0.25]]), 1.0, 1.0, (-0.5, 0.5)),
        # [[0.25, 0], [0, 1]], alpha = 1, d = 1: M u = (0.25, 1.0)
        # left does not depend on d' and is within c*; right(d') = d' <= 0.5 -> (0.25, 0.5)
        (np.array([[0.25, 0.0], [0.0, 1.0]]), 1.0, 1.0, (0.25, 0.5)),
    ],
    ids=["two-sided", "turn-on-the-spot", "wheel-independent-of-d"],
)
def test_motor_command_beyond_c_star_bearing_uses_the_farthest_reachable_distance(
    matrix: np.ndarray, alpha: float, d: float, expected: tuple[float, float]
) -> None:
    got = motor_command(matrix, alpha, d, TURN_W, 0.5, FALLBACK_BEARING)
    assert got == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(
    ("matrix", "alpha", "d", "expected"),
    [
        # TURN_M at alpha = 3: left(0) = -0.75 already beyond c* = 0.5 for every d' >= 0
        # M u = (-0.75 + 1, 0.75 + 1) = (0.25, 1.75): scaled by 0.5 / 1.75 = 2/7
        # -> (0.5/7, 0.5)
        (TURN_M, 3.0, 2.0, (0.5 / 7.0, 0.5)),
        # [[0.5, 0], [0, 0.5]] at alpha = 2: left = 1.0 whatever d' -> scale 0.5 / 1 = 0.5
        # M u = (1.0, 0.25) -> (0.5, 0.125)
        (np.array([[0.5, 0.0], [0.0, 0.5]]), 2.0, 0.5, (0.5, 0.125)),
    ],
    ids=["d-zero-too-far", "wheel-independent-of-d"],
)
def test_motor_command_bearing_falls_back_to_scaling_when_no_distance_fits(
    matrix: np.ndarray, alpha: float, d: float, expected: tuple[float, float]
) -> None:
    got = motor_command(matrix, alpha, d, TURN_W, 0.5, FALLBACK_BEARING)
    assert got == pytest.approx(expected, abs=1e-12)
    assert got == pytest.approx(motor_command(matrix, alpha, d, TURN_W, 0.5, FALLBACK_SCALE))


def test_motor_command_fallbacks_stay_within_c_star(rng: np.random.Generator) -> None:
    # scale and bearing promise |c| <= c* (to rounding: the bearing's d' is a root of
    # a + b d' = c*, and a + b d' recomputed may land an ulp beyond)
    for _ in range(2000):
        matrix = rng.uniform(-1.0, 1.0, (2, 2))
        alpha, d, c_star = rng.uniform(-3.0, 3.0), rng.uniform(0.0, 2.0), rng.uniform(0.05, 1.0)
        for fallback in (FALLBACK_SCALE, FALLBACK_BEARING):
            left, right = motor_command(matrix, alpha, d, TURN_W, c_star, fallback)
            assert max(abs(left), abs(right)) <= c_star * (1.0 + 1e-12)


# --------------------------------------------------------------------------- G(k, i)


@pytest.mark.parametrize(
    ("k", "sigma", "expected"),
    [
        # squared lattice distances from (0, 0): 0, 1, 1, 2; exp(-s / 2)
        (0, 1.0, [1.0, E12, E12, E1]),
        # from (1, 1): 2, 1, 1, 0; exp(-s / (2 * 4))
        (3, 2.0, [math.exp(-0.25), math.exp(-0.125), math.exp(-0.125), 1.0]),
    ],
)
def test_neighbourhood_on_a_2x2_lattice(k: int, sigma: float, expected: list[float]) -> None:
    got = neighbourhood(regular_lattice(2, 2), k, sigma)
    np.testing.assert_allclose(got, expected, rtol=1e-15)


# --------------------------------------------------------------------------- Eq. 6


def test_weight_update_moves_each_neuron_towards_v() -> None:
    # v = (0.5, 1), eta = 0.5, G = (1, e^-1/2, e^-1/2, e^-1); Delta w_i = eta G_i (v - w_i)
    weights = np.array([[0.0, 0.0], [0.5, 2.0], [-0.5, 1.0], [3.0, 1.0]])
    expected = np.array(
        [
            [0.5 * 1.0 * 0.5, 0.5 * 1.0 * 1.0],  # v - w = (0.5, 1)   -> (0.25, 0.5)
            [0.0, 0.5 * E12 * -1.0],  # v - w = (0, -1)
            [0.5 * E12 * 1.0, 0.0],  # v - w = (1, 0)
            [0.5 * E1 * -2.5, 0.0],  # v - w = (-2.5, 0): within pi, no wrap
        ]
    )
    got = weight_update(weights, 0.5, 1.0, 0.5, G_2X2)
    np.testing.assert_allclose(got, expected, atol=1e-15)


def test_weight_update_takes_the_angle_the_short_way() -> None:
    # v_alpha = -3, w_alpha = 3: the neuron moves by +(2 pi - 6) = +0.2832, not by -6
    got = weight_update(np.array([[3.0, 1.0]]), -3.0, 1.0, 1.0, np.array([1.0]))
    np.testing.assert_allclose(got, [[2 * PI - 6.0, 0.0]], atol=1e-12)


# --------------------------------------------------------------------------- Eq. 8

# four neurons' control matrices, v = (0.5, 1), c_p = (1, 2)
MATRICES = np.array(
    [
        [[0.0, 0.0], [0.0, 0.0]],  # M v = (0, 0)      -> c_p - M v = (1, 2)
        [[1.0, 0.0], [0.0, 1.0]],  # M v = (0.5, 1)    -> (0.5, 1)
        [[0.0, 1.0], [0.0, 2.0]],  # M v = (1, 2)      -> (0, 0): already right
        [[-2.0, 0.0], [0.0, 0.0]],  # M v = (-1, 0)    -> (2, 2)
    ]
)
# (c_p - M_i v) v^T for v = (0.5, 1)
OUTER_SCALAR_V = np.array(
    [
        [[0.5, 1.0], [1.0, 2.0]],
        [[0.25, 0.5], [0.5, 1.0]],
        [[0.0, 0.0], [0.0, 0.0]],
        [[1.0, 2.0], [1.0, 2.0]],
    ]
)
# per-neuron v_i = (alpha_i, 1) with alpha = (0.5, 1, 0, -0.5); c_p = (1, 2)
V_ALPHA_PER_NEURON = np.array([0.5, 1.0, 0.0, -0.5])
OUTER_PER_NEURON_V = np.array(
    [
        [[0.5, 1.0], [1.0, 2.0]],  # M v = (0, 0), err (1, 2), v = (0.5, 1)
        [[0.0, 0.0], [1.0, 1.0]],  # I (1, 1) = (1, 1), err (0, 1), v = (1, 1)
        [[0.0, 0.0], [0.0, 0.0]],  # (1, 2), err (0, 0)
        [[0.0, 0.0], [-1.0, 2.0]],  # M (-0.5, 1) = (1, 0), err (0, 2), v = (-0.5, 1)
    ]
)


@pytest.mark.parametrize(
    ("v_alpha", "outer", "step", "rate"),
    [
        # plain gradient: rate_i = eta G_i = 0.5 G_i
        (0.5, OUTER_SCALAR_V, STEP_GRADIENT, 0.5 * G_2X2),
        # normalised, epsilon = 0.75: |v|^2 + epsilon = 0.25 + 1 + 0.75 = 2
        (0.5, OUTER_SCALAR_V, STEP_NORMALISED, 0.5 * G_2X2 / 2.0),
        (V_ALPHA_PER_NEURON, OUTER_PER_NEURON_V, STEP_GRADIENT, 0.5 * G_2X2),
        # |v_i|^2 + 0.75 = 1.25 + 0.75, 2 + 0.75, 1 + 0.75, 1.25 + 0.75
        (
            V_ALPHA_PER_NEURON,
            OUTER_PER_NEURON_V,
            STEP_NORMALISED,
            0.5 * G_2X2 / np.array([2.0, 2.75, 1.75, 2.0]),
        ),
    ],
    ids=["scalar-gradient", "scalar-normalised", "per-neuron-gradient", "per-neuron-normalised"],
)
def test_control_matrix_update(
    v_alpha: float | np.ndarray, outer: np.ndarray, step: int, rate: np.ndarray
) -> None:
    # Delta M_i = rate_i (c_p - M_i v) v^T
    got = control_matrix_update(MATRICES, v_alpha, 1.0, 1.0, 2.0, 0.5, G_2X2, step, 0.75)
    np.testing.assert_allclose(got, rate[:, None, None] * outer, atol=1e-15)


def test_normalised_step_with_eta_one_fits_v_exactly() -> None:
    # one neuron, M = 0, v = (0.5, 1), c_p = (1, 2), eta = G = 1, epsilon = 0:
    # Delta M = [[0.5, 1], [1, 2]] / 1.25 = [[0.4, 0.8], [0.8, 1.6]]
    # then M v = (0.2 + 0.8, 0.4 + 1.6) = (1, 2) = c_p
    matrices = np.zeros((1, 2, 2))
    delta = control_matrix_update(
        matrices, 0.5, 1.0, 1.0, 2.0, 1.0, np.ones(1), STEP_NORMALISED, 0.0
    )
    np.testing.assert_allclose(delta[0], [[0.4, 0.8], [0.8, 1.6]], atol=1e-15)
    assert linear_command(delta[0], 0.5, 1.0) == pytest.approx((1.0, 2.0), abs=1e-15)


def test_direct_output_update() -> None:
    # c_p = (1, 0), eta = 0.5: Delta c_i = 0.5 G_i (c_p - c_i)
    outputs = np.array([[0.0, 0.0], [1.0, 1.0], [0.5, -0.5], [2.0, 0.0]])
    expected = np.array(
        [
            [0.5, 0.0],  # c_p - c = (1, 0)
            [0.0, -0.5 * E12],  # (0, -1)
            [0.25 * E12, 0.25 * E12],  # (0.5, 0.5)
            [-0.5 * E1, 0.0],  # (-1, 0)
        ]
    )
    got = direct_output_update(outputs, 1.0, 0.0, 0.5, G_2X2)
    np.testing.assert_allclose(got, expected, atol=1e-15)


# --------------------------------------------------------------------------- schedules


@pytest.mark.parametrize(
    ("kind", "expected"),
    [
        (SCHEDULE_CONSTANT, (1.0, 1.0, 1.0)),
        # 1 + (0.01 - 1) * 0.5 = 0.505
        (SCHEDULE_LINEAR, (1.0, 0.505, 0.01)),
        # 1 * (0.01 / 1)^0.5 = 0.1
        (SCHEDULE_EXPONENTIAL, (1.0, 0.1, 0.01)),
    ],
    ids=["constant", "linear", "exponential"],
)
def test_scheduled(kind: int, expected: tuple[float, float, float]) -> None:
    # from 1 to 0.01 over 100 updates: at 0, at 50 (half), and at 200 (past: stays at final)
    got = tuple(scheduled(1.0, 0.01, step, 100.0, kind) for step in (0.0, 50.0, 200.0))
    assert got == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("kind", [SCHEDULE_LINEAR, SCHEDULE_EXPONENTIAL])
def test_scheduled_without_annealing_stays_initial(kind: int) -> None:
    assert scheduled(1.0, 0.01, 500.0, 0.0, kind) == 1.0


# --------------------------------------------------------------------------- initial map


def test_regular_lattice_is_row_major() -> None:
    got = regular_lattice(2, 3)
    assert got.shape == (6, 2)
    assert got.dtype == np.float64
    assert got.tolist() == [[0, 0], [0, 1], [0, 2], [1, 0], [1, 1], [1, 2]]


def test_regular_weights_grid_matches_the_lattice() -> None:
    rows, cols = 15, 5
    weights = regular_weights(rows, cols, 0.5)
    lattice = regular_lattice(rows, cols)
    assert weights.shape == (rows * cols, 2)
    # neuron i*cols + j sits at lattice (i, j): direction row i, distance column j
    alphas = weights[::cols, 0]
    distances = weights[:cols, 1]
    for n, (i, j) in enumerate(lattice.astype(int)):
        assert weights[n].tolist() == [alphas[i], distances[j]]
    # distances 0, 0.125, ..., 0.5 (exact in binary)
    assert distances.tolist() == [0.0, 0.125, 0.25, 0.375, 0.5]


def test_regular_weights_directions_cover_the_circle_once() -> None:
    rows = 15
    alphas = regular_weights(rows, 2, 0.5)[::2, 0]
    # sector centres -pi + 2 pi (i + 1/2) / 15: spacing 2 pi / 15, first -pi + pi / 15
    np.testing.assert_allclose(np.diff(alphas), 2 * PI / rows, rtol=1e-12)
    assert alphas[0] == pytest.approx(-PI + PI / rows, abs=1e-12)
    assert len(np.unique(alphas)) == rows
    # none at +-pi (no duplicate of -pi as +pi), all strictly inside
    assert np.all(alphas > -PI)
    assert np.all(alphas < PI)
    # symmetric about 0 and the middle row (7) straight ahead, to rounding
    np.testing.assert_allclose(alphas, -alphas[::-1], atol=1e-15)
    assert abs(alphas[7]) < 1e-15


def test_regular_weights_odd_rows_have_a_row_at_exactly_zero() -> None:
    alphas = regular_weights(15, 2, 0.5)[::2, 0]
    assert alphas[7] == 0.0
    assert alphas.tolist() == (-alphas[::-1]).tolist()


def test_regular_weights_even_rows() -> None:
    # 4 sectors: centres -3 pi / 4, -pi / 4, pi / 4, 3 pi / 4; no row at 0 or +-pi
    alphas = regular_weights(4, 3, 0.2)[::3, 0]
    np.testing.assert_allclose(alphas, [-0.75 * PI, -0.25 * PI, 0.25 * PI, 0.75 * PI], atol=1e-15)
    np.testing.assert_allclose(regular_weights(4, 3, 0.2)[:3, 1], [0.0, 0.1, 0.2], atol=1e-15)


# --------------------------------------------------------------------------- compiled: sense


def _map_3x3(rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """A 3x3 map: directions about -2.09, 0, 2.09 rad by row, distances 0, 0.1, 0.2 m."""
    weights = regular_weights(3, 3, 0.2)
    matrices = rng.uniform(-0.05, 0.05, (9, 2, 2))
    outputs = np.arange(18.0).reshape(9, 2) * 0.01
    return weights, matrices, outputs, regular_lattice(3, 3)


def test_repeated_learning_converges_to_the_training_pair(rng: np.random.Generator) -> None:
    # v = (0.3, 0.12): strict Eq. 4 picks the straight-ahead row 1, then d = 0.1 -> neuron 4.
    # With eta 0.5 the gap w_4 - v halves each step; with the normalised step the error
    # c_p - M_4 v shrinks by 1 - 0.5 |v|^2 / (|v|^2 + 1e-3) = 0.505 each step: 80 steps
    # leave ~1e-24 of both.
    weights, matrices, outputs, lattice = _map_3x3(rng)
    params = make_params(band=0.0, gamma_d=1000.0, branch=1.0)
    v, c_p = (0.3, 0.12), (0.05, 0.08)
    for step in range(80):
        k = ekm_learn(*v, *c_p, weights, matrices, outputs, lattice, params, float(step))
        assert k == 4
    np.testing.assert_allclose(weights[4], v, atol=1e-12)
    np.testing.assert_allclose(matrices[4] @ np.array(v), c_p, atol=1e-12)
    # the trained neuron then commands c_p for u_p = v (within c* = 0.16: Eq. 5's M_k u_p)
    assert ekm_command(*v, weights, matrices, outputs, params) == pytest.approx(c_p, abs=1e-12)


@pytest.mark.parametrize("mapping", [INDIRECT, DIRECT])
def test_learning_with_eta_zero_changes_nothing(rng: np.random.Generator, mapping: int) -> None:
    weights = np.column_stack([rng.uniform(-PI, PI, 9), rng.uniform(0.0, 0.2, 9)])
    matrices = rng.uniform(-0.05, 0.05, (9, 2, 2))
    outputs = rng.uniform(-0.16, 0.16, (9, 2))
    before = weights.copy(), matrices.copy(), outputs.copy()
    params = make_params(mapping=mapping, eta_initial=0.0, eta_final=0.0, branch=1.0)
    ekm_learn(0.3, 0.1, 0.05, 0.08, weights, matrices, outputs, regular_lattice(3, 3), params, 0.0)
    np.testing.assert_array_equal(matrices, before[1])
    np.testing.assert_array_equal(outputs, before[2])
    np.testing.assert_array_equal(weights, before[0])


def test_learning_with_eta_zero_leaves_weights_bitwise_unchanged() -> None:
    weights = np.array([[0.1, 0.05], [0.3, 0.1], [-0.1, 0.15], [1.0, 0.2]])
    before = weights.copy()
    params = make_params(eta_initial=0.0, eta_final=0.0)
    ekm_learn(
        0.3,
        0.1,
        0.05,
        0.08,
        weights,
        np.zeros((4, 2, 2)),
        np.zeros((4, 2)),
        regular_lattice(2, 2),
        params,
        0.0,
    )
    np.testing.assert_array_equal(weights, before)


def test_command_direct_returns_the_winner_output(rng: np.random.Generator) -> None:
    # u = (0.1, 0.19): strict Eq. 4 -> row 1 (direction ~0), nearest distance 0.2 -> column 2
    # neuron 1 * 3 + 2 = 5, whose output row is (0.10, 0.11)
    weights, matrices, outputs, _ = _map_3x3(rng)
    params = make_params(mapping=DIRECT, band=0.0, gamma_d=1000.0)
    assert ekm_command(0.1, 0.19, weights, matrices, outputs, params) == (0.10, 0.11)


@pytest.mark.parametrize("fallback", [FALLBACK_PAPER, FALLBACK_SCALE, FALLBACK_BEARING])
@pytest.mark.parametrize("c_star", [10.0, 0.01])
def test_command_indirect_is_motor_command_of_the_winner(
    rng: np.random.Generator, fallback: int, c_star: float
) -> None:
    weights, _, outputs, _ = _map_3x3(rng)
    matrices = rng.uniform(-1.0, 1.0, (9, 2, 2))
    params = make_params(band=0.0, gamma_d=1000.0, fallback=fallback, c_star=c_star)
    # same u = (0.1, 0.19) -> neuron 5, as above
    expected = motor_command(matrices[5], 0.1, 0.19, weights[5], c_star, fallback)
    assert ekm_command(0.1, 0.19, weights, matrices, outputs, params) == expected


@pytest.mark.parametrize(
    ("branch", "expected"),
    [
        # the neuron at 3.1 reads -3.1 as 2 pi - 3.1: (0.1 (2 pi - 3.1), 1 * 0.1)
        (1.0, (0.1 * (2 * PI - 3.1), 0.1)),
        # as sensed: (0.1 * -3.1, 0.1) = (-0.31, 0.1)
        (0.0, (-0.31, 0.1)),
    ],
    ids=["neuron-branch", "wrapped"],
)
def test_command_reads_alpha_on_the_winner_branch(
    branch: float, expected: tuple[float, float]
) -> None:
    # u = (-3.1, 0.1): the winner is neuron 0 at 3.1 (gap 0.0832, vs 3.1 for neuron 1)
    weights = np.array([[3.1, 0.1], [0.0, 0.1]])
    matrices = np.array([[[0.1, 0.0], [0.0, 1.0]], [[0.0, 0.0], [0.0, 0.0]]])
    params = make_params(band=0.0, branch=branch, c_star=10.0)
    got = ekm_command(-3.1, 0.1, weights, matrices, np.zeros((2, 2)), params)
    assert got == pytest.approx(expected, abs=1e-12)


# --------------------------------------------------------------------------- compiled = Python


def reference_command(
    alpha: float,
    d: float,
    weights: np.ndarray,
    matrices: np.ndarray,
    outputs: np.ndarray,
    params: np.ndarray,
) -> tuple[float, float]:
    """Motor control (Eqs. 2-5) composed in plain Python from the equation functions."""
    k = winner(alpha, d, weights, params[E_GAMMA_ALPHA], params[E_GAMMA_D], params[E_BAND])
    if int(params[E_MAPPING]) == DIRECT:
        return float(outputs[k, 0]), float(outputs[k, 1])
    alpha_k = on_branch(alpha, weights[k, 0]) if params[E_BRANCH] > 0.5 else alpha
    return motor_command(
        matrices[k], alpha_k, d, weights[k], params[E_C_STAR], int(params[E_FALLBACK])
    )


def reference_learn(
    v_alpha: float,
    v_d: float,
    c_left: float,
    c_right: float,
    weights: np.ndarray,
    matrices: np.ndarray,
    outputs: np.ndarray,
    lattice: np.ndarray,
    params: np.ndarray,
    step: float,
) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """One training step (Eqs. 2-4, 6, 8) in plain Python; new arrays and the winner."""
    k = winner(v_alpha, v_d, weights, params[E_GAMMA_ALPHA], params[E_GAMMA_D], params[E_BAND])
    kind, anneal = int(params[E_SCHEDULE]), params[E_ANNEAL_STEPS]
    eta = scheduled(params[E_ETA_INITIAL], params[E_ETA_FINAL], step, anneal, kind)
    sigma = scheduled(params[E_SIGMA_INITIAL], params[E_SIGMA_FINAL], step, anneal, kind)
    g = neighbourhood(lattice, k, sigma)
    matrices, outputs = matrices.copy(), outputs.copy()
    if int(params[E_MAPPING]) == DIRECT:
        outputs = outputs + direct_output_update(outputs, c_left, c_right, eta, g)
    else:
        v_alphas = (
            on_branch(v_alpha, weights[:, 0])
            if params[E_BRANCH] > 0.5
            else np.full(len(weights), v_alpha)
        )
        matrices = matrices + control_matrix_update(
            matrices,
            v_alphas,
            v_d,
            c_left,
            c_right,
            eta,
            g,
            int(params[E_MATRIX_STEP]),
            params[E_EPSILON],
        )
    weights = weights + weight_update(weights, v_alpha, v_d, eta, g)
    weights[:, 0] = angle_difference(weights[:, 0], 0.0)
    return k, weights, matrices, outputs


def _random_map(rng: np.random.Generator, regular: bool) -> tuple[np.ndarray, ...]:
    """A 4x3 map: on the regular grid (ties within a direction row) or scattered."""
    n = 12
    if regular:
        weights = regular_weights(4, 3, 0.2)
    else:
        weights = np.column_stack([rng.uniform(-PI, PI, n), rng.uniform(0.0, 0.2, n)])
    matrices = rng.uniform(-1.0, 1.0, (n, 2, 2))
    outputs = rng.uniform(-0.16, 0.16, (n, 2))
    return weights, matrices, outputs, regular_lattice(4, 3)


@pytest.mark.parametrize("regular", [True, False], ids=["grid", "scattered"])
def test_compiled_command_matches_python(rng: np.random.Generator, regular: bool) -> None:
    options = itertools.product(
        (INDIRECT, DIRECT),
        (FALLBACK_PAPER, FALLBACK_SCALE, FALLBACK_BEARING),
        (0.0, 1.0),  # branch
        (0.0, 0.3, INF),  # band
    )
    for mapping, fallback, branch, band in options:
        params = make_params(
            mapping=mapping,
            fallback=fallback,
            branch=branch,
            band=band,
            gamma_alpha=rng.uniform(0.5, 2.0),
            gamma_d=rng.uniform(1.0, 1000.0),
            c_star=rng.uniform(0.05, 0.5),
        )
        for _ in range(5):
            weights, matrices, outputs, _ = _random_map(rng, regular)
            alpha, d = rng.uniform(-PI, PI), rng.uniform(0.0, 0.4)
            got = ekm_command(alpha, d, weights, matrices, outputs, params)
            expected = reference_command(alpha, d, weights, matrices, outputs, params)
            np.testing.assert_allclose(got, expected, rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("regular", [True, False], ids=["grid", "scattered"])
def test_compiled_learn_matches_python(rng: np.random.Generator, regular: bool) -> None:
    options = itertools.product(
        (INDIRECT, DIRECT),
        (0.0, 1.0),  # branch
        (STEP_GRADIENT, STEP_NORMALISED),
        (SCHEDULE_CONSTANT, SCHEDULE_LINEAR, SCHEDULE_EXPONENTIAL),
        (0.0, 0.3, INF),  # band
    )
    for mapping, branch, matrix_step, schedule, band in options:
        params = make_params(
            mapping=mapping,
            branch=branch,
            matrix_step=matrix_step,
            schedule=schedule,
            band=band,
            gamma_alpha=rng.uniform(0.5, 2.0),
            gamma_d=rng.uniform(1.0, 1000.0),
            eta_initial=0.5,
            eta_final=0.02,
            sigma_initial=3.0,
            sigma_final=0.5,
            anneal_steps=100.0,
            epsilon=1e-3,
        )
        weights, matrices, outputs, lattice = _random_map(rng, regular)
        for step in (0.0, 37.0, 250.0):
            v_alpha, v_d = rng.uniform(-PI, PI), rng.uniform(0.0, 0.2)
            c_left, c_right = rng.uniform(-0.16, 0.16, 2)
            args = (v_alpha, v_d, c_left, c_right)
            k_ref, w_ref, m_ref, o_ref = reference_learn(
                *args, weights, matrices, outputs, lattice, params, step
            )
            k = ekm_learn(*args, weights, matrices, outputs, lattice, params, step)
            assert k == k_ref
            np.testing.assert_allclose(weights, w_ref, rtol=0.0, atol=1e-12)
            np.testing.assert_allclose(matrices, m_ref, rtol=0.0, atol=1e-12)
            np.testing.assert_allclose(outputs, o_ref, rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("band", [math.inf, 0.0, 0.3])
def test_the_compiled_one_pass_winner_is_eq_2(rng: np.random.Generator, band: float) -> None:
    """The kernel's winner search, one pass without temporaries, picks Eq. 2's neuron."""
    weights = np.stack([rng.uniform(-math.pi, math.pi, 225), rng.uniform(0, 0.16, 225)], axis=1)
    for alpha, d in zip(rng.uniform(-math.pi, math.pi, 200), rng.uniform(0, 0.4, 200), strict=True):
        assert nearest_neuron(alpha, d, weights, 1.0, 1000.0, band) == winner(
            alpha, d, weights, 1.0, 1000.0, band
        )


def test_a_target_behind_gets_the_mirror_of_the_command_in_front(
    rng: np.random.Generator,
) -> None:
    """reversal=mirror: (alpha, d) behind, at least mirror_min_distance_m away, is served by
    the negated command for (pi - alpha, d); closer in, and in front, the map itself."""
    from dataclasses import replace

    from hybridnav.control.ekm import EkmModel, EkmSettings

    mirror = EkmModel.initial(EkmSettings(reversal="mirror"), rng)
    plain = replace(mirror, settings=EkmSettings(reversal="none"))
    plain.__post_init__()
    args = (mirror.sensory_weights, mirror.control_matrices, mirror.direct_outputs)
    for alpha in (2.0, -2.5, 3.1):
        left, right = ekm_command(alpha, 0.1, *args, mirror.packed)
        front = math.pi - alpha if alpha > 0 else -math.pi - alpha
        ref_left, ref_right = ekm_command(front, 0.1, *args, plain.packed)
        assert (left, right) == pytest.approx((-ref_left, -ref_right))
        assert ekm_command(alpha, 0.01, *args, mirror.packed) == ekm_command(
            alpha, 0.01, *args, plain.packed
        )
    assert ekm_command(0.4, 0.1, *args, mirror.packed) == ekm_command(0.4, 0.1, *args, plain.packed)
    # beyond mirror_max_distance_m the map itself serves a target behind (it turns)
    near = replace(mirror, settings=EkmSettings(reversal="mirror", mirror_max_distance_m=0.05))
    near.__post_init__()
    assert ekm_command(2.5, 0.1, *args, near.packed) == ekm_command(2.5, 0.1, *args, plain.packed)
    assert ekm_command(2.5, 0.04, *args, near.packed) == ekm_command(
        2.5, 0.04, *args, mirror.packed
    )


@pytest.mark.parametrize("command", [(0.1, 0.12), (0.16, -0.05), (-0.03, 0.14)])
def test_from_rest_the_reversed_command_makes_the_mirrored_move(
    command: tuple[float, float],
) -> None:
    """The premise of reversal=mirror: from rest, -c moves a differential drive (lag
    motors included) from the origin to (-x, y), that is from (alpha, d) to (pi - alpha, d)."""
    from hybridnav.robot.spec import RobotSpec
    from hybridnav.sim.kernel import advance_packed
    from hybridnav.trials.arena import Arena
    from hybridnav.world.files import load_world, resolve_world

    arena = Arena.of(
        RobotSpec(noise=False), load_world(resolve_world("open_field")), 8, "slide", 1024, 128
    )
    ends = []
    for sign in (1.0, -1.0):
        state = np.zeros(5)
        target = np.array([sign * command[0], sign * command[1]])
        advance_packed(
            state,
            target,
            128,
            0.008,
            0.0,
            arena.robot,
            np.zeros((0, 4)),
            np.zeros((0, 3)),
            np.zeros((0, 7)),
        )
        ends.append(state[:2].copy())
    forward, reverse = ends
    np.testing.assert_allclose(reverse, [-forward[0], forward[1]], atol=1e-12)
