"""Figs. 4-6 from synthetic arrays: the artists, the labels and units (saving: test_style.py)."""

from __future__ import annotations

import math
from typing import Any

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # after use(): the backend must be chosen first
from matplotlib.collections import PathCollection, PolyCollection
from matplotlib.figure import Figure

from hybridnav.errors import HybridNavError
from hybridnav.plots.ekm import (
    EpsilonCurves,
    TrainingCurve,
    figure_4,
    figure_5,
    figure_6,
)

R, T, K, N = 3, 11, 20, 225


def _training_curve(rng: np.random.Generator, final_m: float) -> TrainingCurve:
    steps = np.arange(T) * 10_000
    base = final_m + 0.05 * np.exp(-steps / 15_000)
    return TrainingCurve(steps, base * (1.0 + 0.1 * rng.random((R, T))))


def _epsilon_curves(rng: np.random.Generator, rows: int = R) -> EpsilonCurves:
    eps = np.linspace(0.001, 0.04, K)
    prob = np.clip(1.0 - np.exp(-eps / 0.005) - 0.05 * rng.random((rows, K)), 0.0, 1.0)
    time = 9.0 + 0.1 / eps + rng.random((rows, K))
    return EpsilonCurves(eps, prob, time)


def _weights(rng: np.random.Generator, d_max_m: float) -> np.ndarray:
    weights = np.column_stack([rng.uniform(-np.pi, np.pi, N), rng.uniform(0.0, d_max_m, N)])
    weights[17, 1] = d_max_m
    return weights


def _spread(ax: Any) -> list[PolyCollection]:
    return [c for c in ax.collections if isinstance(c, PolyCollection)]


def _legend_texts(ax: Any) -> list[str]:
    legend = ax.get_legend()
    assert legend is not None
    return [text.get_text() for text in legend.get_texts()]


# ------------------------------------------------------------------------------- figure 4


def test_figure_4_lines_spread_and_labels(rng: np.random.Generator) -> None:
    curves = {"indirect": _training_curve(rng, 0.003), "direct": _training_curve(rng, 0.008)}
    fig = figure_4(curves)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 1
    ax = fig.axes[0]
    lines = ax.get_lines()
    assert len(lines) == 2  # one mean line per key
    assert len(_spread(ax)) == 2  # one min..max band per key
    assert [line.get_label() for line in lines] == ["indirect", "direct"]
    assert lines[0].get_linestyle() == "-"
    assert lines[1].get_linestyle() == "--"
    for line, curve in zip(lines, curves.values(), strict=True):
        np.testing.assert_allclose(line.get_ydata(), curve.positioning_error_m.mean(axis=0) * 1e3)
        np.testing.assert_allclose(line.get_xdata(), curve.steps / 1e4)
    assert "[mm]" in ax.get_ylabel()
    assert "training steps" in ax.get_xlabel()
    assert "10^{4}" in ax.get_xlabel()
    assert ax.get_xlim() == pytest.approx((0.0, 10.0))
    assert ax.get_ylim()[0] == 0.0
    assert _legend_texts(ax) == ["indirect", "direct"]
    # the spread spans the trials' min..max (in mm)
    band = _spread(ax)[0].get_paths()[0].vertices
    error_mm = curves["indirect"].positioning_error_m * 1e3
    assert band[:, 1].min() == pytest.approx(error_mm.min())
    assert band[:, 1].max() == pytest.approx(error_mm.max())


def test_figure_4_single_trial_and_small_step_counts() -> None:
    steps = np.array([0, 100, 200, 300])
    fig = figure_4({"direct": TrainingCurve(steps, np.array([[0.04, 0.02, 0.01, 0.008]]))})
    ax = fig.axes[0]
    assert len(ax.get_lines()) == 1
    assert _spread(ax) == []  # one trial has no spread to shade
    assert ax.get_xlabel() == "training steps"
    np.testing.assert_allclose(ax.get_lines()[0].get_xdata(), steps)


def test_figure_4_other_keys_get_distinct_styles(rng: np.random.Generator) -> None:
    keys = ["indirect", "direct", "hybrid", "random"]
    fig = figure_4({key: _training_curve(rng, 0.005) for key in keys})
    lines = fig.axes[0].get_lines()
    assert len(lines) == 4
    styles = {(str(line.get_linestyle()), str(line.get_color())) for line in lines}
    assert len(styles) == 4


def test_figures_leave_pyplot_alone(rng: np.random.Generator) -> None:
    before = plt.get_fignums()
    figure_4({"indirect": _training_curve(rng, 0.003)})
    figure_5({"indirect": _epsilon_curves(rng)})
    figure_6({"direct": _weights(rng, 0.1)})
    assert plt.get_fignums() == before


# ------------------------------------------------------------------------------- figure 5


def test_figure_5_panels_lines_and_labels(rng: np.random.Generator) -> None:
    results = {
        "indirect": _epsilon_curves(rng),
        "direct": _epsilon_curves(rng),
        "oracle": _epsilon_curves(rng, rows=1),
    }
    fig = figure_5(results)
    assert len(fig.axes) == 2
    ax_p, ax_t = fig.axes
    assert ax_p.get_title() == "(a) Target reaching probability"
    assert ax_t.get_title() == "(b) Normalized time-to-target"
    for ax in (ax_p, ax_t):
        assert len(ax.get_lines()) == 3
        assert len(_spread(ax)) == 2  # the one-trial oracle has none
        assert "[mm]" in ax.get_xlabel()
        assert ax.get_xlim() == pytest.approx((1.0, 40.0))
    assert ax_p.get_ylim() == pytest.approx((0.0, 1.05))
    assert "P(" in ax_p.get_ylabel()
    assert "[steps/m]" in ax_t.get_ylabel()
    oracle = ax_p.get_lines()[2]
    assert oracle.get_linestyle() == ":"
    assert oracle.get_color() == "0.45"
    assert oracle.get_linewidth() < ax_p.get_lines()[0].get_linewidth()
    np.testing.assert_allclose(
        ax_p.get_lines()[1].get_ydata(), results["direct"].reach_probability.mean(axis=0)
    )
    assert _legend_texts(ax_p) == ["indirect", "direct", "oracle"]


def test_figure_5_nan_time_to_target_without_warnings(rng: np.random.Generator) -> None:
    result = _epsilon_curves(rng)
    time = result.time_to_target_steps_per_m.copy()
    time[:, :2] = np.nan  # no trial reached any target within the two smallest eps
    time[0, 5] = np.nan  # one trial did not, the others did
    fig = figure_5({"direct": EpsilonCurves(result.epsilons_m, result.reach_probability, time)})
    line = fig.axes[1].get_lines()[0]
    y = np.asarray(line.get_ydata(), dtype=float)
    assert np.isnan(y[:2]).all()
    assert y[5] == pytest.approx(time[1:, 5].mean())
    np.testing.assert_allclose(y[6:], time[:, 6:].mean(axis=0))
    assert len(_spread(fig.axes[1])) == 1


def test_figure_5_all_nan_time_to_target() -> None:
    eps = np.array([0.005, 0.01, 0.02])
    fig = figure_5({"direct": EpsilonCurves(eps, np.zeros((2, 3)), np.full((2, 3), np.nan))})
    assert np.isnan(np.asarray(fig.axes[1].get_lines()[0].get_ydata(), dtype=float)).all()
    fig.canvas.draw()  # renders without warnings


# ------------------------------------------------------------------------------- figure 6


def test_figure_6_panels_dots_axes_and_annotation(rng: np.random.Generator) -> None:
    maps = {"direct": _weights(rng, 0.11), "indirect": _weights(rng, 0.159)}
    fig = figure_6(maps)
    assert len(fig.axes) == 2
    assert [ax.get_title() for ax in fig.axes] == ["(a) direct", "(b) indirect"]
    for ax, weights in zip(fig.axes, maps.values(), strict=True):
        dots = [c for c in ax.collections if isinstance(c, PathCollection)]
        assert len(dots) == 1
        np.testing.assert_allclose(dots[0].get_offsets(), weights)
        assert ax.get_xlim() == pytest.approx((-math.pi, math.pi))
        assert list(ax.get_xticks()) == [-3, -2, -1, 0, 1, 2, 3]
        assert "[rad]" in ax.get_xlabel()
        assert ax.get_ylim()[0] == 0.0
        assert ax.get_ylim()[1] >= 0.18
    assert "[m]" in fig.axes[0].get_ylabel()
    assert fig.axes[0].get_ylim() == fig.axes[1].get_ylim()  # a shared d axis
    notes = [[t.get_text() for t in ax.texts] for ax in fig.axes]
    assert notes == [["max d = 0.110 m"], ["max d = 0.159 m"]]
    # the dotted line that marks the largest d
    assert fig.axes[1].get_lines()[0].get_ydata()[0] == pytest.approx(0.159)


def test_figure_6_axis_grows_for_far_neurons(rng: np.random.Generator) -> None:
    fig = figure_6({"far": _weights(rng, 0.3)})
    assert len(fig.axes) == 1
    assert fig.axes[0].get_title() == "(a) far"
    assert fig.axes[0].get_ylim()[1] > 0.3
    assert [t.get_text() for t in fig.axes[0].texts] == ["max d = 0.300 m"]


# ------------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (
            lambda: figure_4(
                {"direct": TrainingCurve(np.arange(5) * 10_000, np.zeros((3, 4)))},
            ),
            "figure_4: curve 'direct': positioning_error_m has 4 columns, steps has 5",
        ),
        (
            lambda: figure_4({"indirect": TrainingCurve(np.arange(5), np.zeros(5))}),
            "figure_4: curve 'indirect': positioning_error_m must have 2 dimensions",
        ),
        (
            lambda: figure_4({"direct": TrainingCurve(np.array([0, 2, 1]), np.zeros((1, 3)))}),
            "figure_4: curve 'direct': steps must be strictly increasing",
        ),
        (
            lambda: figure_4({"direct": TrainingCurve(np.arange(2), np.array([[0.1, -0.1]]))}),
            "figure_4: curve 'direct': positioning_error_m must be >= 0",
        ),
        (lambda: figure_4({}), "figure_4: no curves to draw"),
        (
            lambda: figure_4({"direct": np.zeros((3, 4))}),  # type: ignore[dict-item]
            "figure_4: curve 'direct': expected a TrainingCurve, got ndarray",
        ),
        (
            lambda: figure_5(
                {
                    "oracle": EpsilonCurves(
                        np.linspace(0.01, 0.02, 3), np.ones((2, 3)), np.ones((2, 4))
                    )
                }
            ),
            "figure_5: result 'oracle': time_to_target_steps_per_m has 4 columns, epsilons_m has 3",
        ),
        (
            lambda: figure_5(
                {
                    "direct": EpsilonCurves(
                        np.linspace(0.01, 0.02, 3), np.ones((2, 3)), np.ones((1, 3))
                    )
                }
            ),
            "figure_5: result 'direct': time_to_target_steps_per_m has 1 trials, reach_probability has 2",
        ),
        (
            lambda: figure_5(
                {
                    "direct": EpsilonCurves(
                        np.linspace(0.01, 0.02, 3), np.full((1, 3), 1.5), np.ones((1, 3))
                    )
                }
            ),
            "figure_5: result 'direct': reach_probability must be in [0, 1]",
        ),
        (
            lambda: figure_5(
                {"direct": EpsilonCurves(np.array([]), np.ones((1, 0)), np.ones((1, 0)))}
            ),
            "figure_5: result 'direct': epsilons_m is empty",
        ),
        (lambda: figure_5({}), "figure_5: no results to draw"),
        (
            lambda: figure_6({"indirect": np.zeros((N, 3))}),
            "figure_6: map 'indirect': weights must have shape (N, 2)",
        ),
        (
            lambda: figure_6({"direct": np.array([[0.0, np.nan]])}),
            "figure_6: map 'direct': weights contain NaN",
        ),
        (
            lambda: figure_6({"direct": np.array([[0.0, np.inf]])}),
            "figure_6: map 'direct': weights contains infinite values",
        ),
        (lambda: figure_6({}), "figure_6: no maps to draw"),
    ],
    ids=[
        "f4-columns",
        "f4-1d",
        "f4-steps-order",
        "f4-negative",
        "f4-empty",
        "f4-type",
        "f5-columns",
        "f5-trials",
        "f5-probability",
        "f5-no-eps",
        "f5-empty",
        "f6-shape",
        "f6-nan",
        "f6-inf",
        "f6-empty",
    ],
)
def test_bad_input_names_the_key(build: Any, message: str) -> None:
    with pytest.raises(HybridNavError) as info:
        build()
    assert message in str(info.value)
