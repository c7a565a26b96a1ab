"""The paper's EKM figures (Low, Leow & Ang 2002, Section 3.1, Figs. 4-6) from plain arrays.

* :func:`figure_4`: the mean positioning error E against training steps, one line per mapping.
* :func:`figure_5`: (a) the target reaching probability P(ε) and (b) the normalised
  time-to-target T(ε) after training, one line per reacher.
* :func:`figure_6`: the self-organised EKM weights w_i = (α_i, d_i), one panel per map.

The figures are black and grey line art in the house style of :mod:`hybridnav.plots.style` (a
Times-like serif, open axes), without figure titles: the captions belong to the document.  Each
line is the mean over the trials and the light grey band around it spans their minimum to
maximum.  Nothing here reads or writes a file or touches pyplot's global state: every figure is
a bare :class:`matplotlib.figure.Figure`, which the caller owns and saves (with
:func:`hybridnav.plots.style.save_figure`).
"""

from __future__ import annotations

import math
import string
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from hybridnav.errors import HybridNavError
from hybridnav.plots.style import TEXT_STYLE, TICK_FONT_SIZE, legend_font, open_axes

if TYPE_CHECKING:
    from matplotlib.axes import Axes

SPREAD_COLOR = "0.5"
SPREAD_ALPHA = 0.18
D_AXIS_MIN_MAX_M = 0.18  # Fig. 6's d axis reaches at least this far (a Khepera step is 0.16 m)


@dataclass(frozen=True, eq=False)
class TrainingCurve:
    """E against training steps for one mapping: one row per trial."""

    steps: np.ndarray  # (T,) int, training steps at each test point
    positioning_error_m: np.ndarray  # (R, T) mean positioning error E per trial [m]


@dataclass(frozen=True, eq=False)
class EpsilonCurves:
    """P(eps) and T(eps) after training for one reacher: one row per trial."""

    epsilons_m: np.ndarray  # (K,) [m]
    reach_probability: np.ndarray  # (R, K) in [0, 1]
    time_to_target_steps_per_m: np.ndarray  # (R, K); NaN where no target was reached within eps


@dataclass(frozen=True)
class _LineStyle:
    linestyle: Any
    color: str
    linewidth: float
    marker: str | None = None
    markerfacecolor: str = "black"


_NAMED_STYLES = {
    "indirect": _LineStyle("-", "black", 1.2, "o", "black"),
    "direct": _LineStyle("--", "black", 1.2, "s", "white"),
    "oracle": _LineStyle(":", "0.45", 0.9),
}
# for any other keys, in the order they appear
_OTHER_STYLES = (
    _LineStyle("-.", "0.3", 1.1, "^", "0.3"),
    _LineStyle((0, (5, 1.5, 1, 1.5, 1, 1.5)), "0.2", 1.1, "v", "white"),
    _LineStyle("-", "0.55", 1.1, "D", "0.55"),
    _LineStyle((0, (1, 1)), "black", 1.1, "x", "black"),
)


def _styles(keys: list[str]) -> dict[str, _LineStyle]:
    """A style per key: the named ones fixed, the others from :data:`_OTHER_STYLES` in turn."""
    styles: dict[str, _LineStyle] = {}
    others = 0
    for key in keys:
        named = _NAMED_STYLES.get(key.strip().lower())
        if named is None:
            named = _OTHER_STYLES[others % len(_OTHER_STYLES)]
            others += 1
        styles[key] = named
    return styles


# ---------------------------------------------------------------------------------------------
# validation


def _array(where: str, name: str, value: object, ndim: int) -> np.ndarray:
    """``value`` as a float array with ``ndim`` dimensions, no infinities and no empty axis."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise HybridNavError(f"{where}: {name} is not an array of numbers ({err})") from None
    if array.ndim != ndim:
        raise HybridNavError(
            f"{where}: {name} must have {ndim} dimension{'s' if ndim > 1 else ''}, "
            f"got shape {array.shape}"
        )
    if array.size == 0:
        raise HybridNavError(f"{where}: {name} is empty (shape {array.shape})")
    if np.isinf(array).any():
        raise HybridNavError(f"{where}: {name} contains infinite values")
    return array


def _axis(where: str, name: str, value: object) -> np.ndarray:
    """A strictly increasing, finite, non-negative 1-D x axis."""
    axis = _array(where, name, value, 1)
    if np.isnan(axis).any():
        raise HybridNavError(f"{where}: {name} contains NaN")
    if (axis < 0).any():
        raise HybridNavError(f"{where}: {name} must be >= 0, got {axis.min():g}")
    if (np.diff(axis) <= 0).any():
        raise HybridNavError(f"{where}: {name} must be strictly increasing")
    return axis


def _rows(where: str, name: str, value: object, axis: np.ndarray, axis_name: str) -> np.ndarray:
    """A ``(trials, len(axis))`` array; NaN is allowed (a missing value)."""
    rows = _array(where, name, value, 2)
    if rows.shape[1] != axis.shape[0]:
        raise HybridNavError(
            f"{where}: {name} has {rows.shape[1]} columns, {axis_name} has {axis.shape[0]}"
        )
    return rows


def _check_range(where: str, name: str, values: np.ndarray, lo: float, hi: float) -> None:
    known = values[~np.isnan(values)]
    if known.size and (known.min() < lo or known.max() > hi):
        bounds = f"in [{lo:g}, {hi:g}]" if math.isfinite(hi) else f">= {lo:g}"
        raise HybridNavError(
            f"{where}: {name} must be {bounds}, got values from {known.min():g} to {known.max():g}"
        )


def _check_mapping(figure: str, what: str, mapping: object, kind: type) -> None:
    if not isinstance(mapping, Mapping):
        raise HybridNavError(
            f"{figure}: expected a mapping of {what}s, got {type(mapping).__name__}"
        )
    if not mapping:
        raise HybridNavError(f"{figure}: no {what}s to draw (the mapping is empty)")
    for key, value in mapping.items():
        if not isinstance(key, str):
            raise HybridNavError(f"{figure}: {what} keys must be strings, got {key!r}")
        if not isinstance(value, kind):
            raise HybridNavError(
                f"{figure}: {what} {key!r}: expected a {kind.__name__}, got {type(value).__name__}"
            )


# ---------------------------------------------------------------------------------------------
# drawing helpers


def _summary(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per column of ``(R, C)`` values: the mean, minimum and maximum over the rows, ignoring
    NaN; NaN where a whole column is NaN (without numpy's all-NaN warnings)."""
    known = ~np.isnan(values)
    count = known.sum(axis=0)
    some = count > 0
    mean = np.full(values.shape[1], np.nan)
    np.divide(np.where(known, values, 0.0).sum(axis=0), count, out=mean, where=some)
    lo = np.where(known, values, np.inf).min(axis=0)
    hi = np.where(known, values, -np.inf).max(axis=0)
    lo[~some] = np.nan
    hi[~some] = np.nan
    return mean, lo, hi


def _legend(ax: Axes) -> None:
    # long handles: the dashed and dotted styles need room to tell apart
    ax.legend(
        loc="best",
        frameon=False,
        prop=legend_font(),
        handlelength=2.6,
        borderaxespad=0.3,
    )


def _mean_line(
    ax: Axes,
    x: np.ndarray,
    values: np.ndarray,
    label: str,
    style: _LineStyle,
    *,
    markers: bool,
) -> None:
    """The mean over trials as a line; the min..max band under it when there are 2+ trials."""
    mean, lo, hi = _summary(values)
    if values.shape[0] > 1:
        ax.fill_between(x, lo, hi, color=SPREAD_COLOR, alpha=SPREAD_ALPHA, linewidth=0, zorder=1)
    marker = style.marker if markers else None
    ax.plot(
        x,
        mean,
        label=label,
        linestyle=style.linestyle,
        color=style.color,
        linewidth=style.linewidth,
        marker=marker,
        markersize=3.5,
        markerfacecolor=style.markerfacecolor,
        markeredgecolor=style.color,
        markeredgewidth=0.8,
        zorder=3,
    )


_SUPERSCRIPT_FREE = 1000  # steps below this are labelled as they are


def _steps_scale(max_steps: float) -> int:
    """The power of ten to divide training steps by, so that the ticks read 0..10-ish."""
    if max_steps < _SUPERSCRIPT_FREE:
        return 0
    return math.floor(math.log10(max_steps)) - 1


# ---------------------------------------------------------------------------------------------
# the figures


def figure_4(curves: Mapping[str, TrainingCurve]) -> Figure:
    """Fig. 4, "Mean positioning error at various training stages".

    Args:
        curves: one :class:`TrainingCurve` per mapping, keyed by its legend label
            (``"indirect"`` is drawn solid, ``"direct"`` dashed, other keys in other styles).

    Returns:
        A new figure with one axes: E [mm] against training steps, the mean over the trials
        per key with the trials' min..max shaded.

    Raises:
        HybridNavError: an empty mapping or arrays of the wrong shape (naming the key).
    """
    _check_mapping("figure_4", "curve", curves, TrainingCurve)
    checked: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for key, curve in curves.items():
        where = f"figure_4: curve {key!r}"
        steps = _axis(where, "steps", curve.steps)
        error = _rows(where, "positioning_error_m", curve.positioning_error_m, steps, "steps")
        _check_range(where, "positioning_error_m", error, 0.0, math.inf)
        checked[key] = (steps, error)

    max_steps = max(float(steps[-1]) for steps, _ in checked.values())
    min_steps = min(float(steps[0]) for steps, _ in checked.values())
    power = _steps_scale(max_steps)
    scale = 10.0**power

    fig = Figure(figsize=(3.5, 2.6), layout="constrained")
    ax = fig.subplots()
    open_axes(ax)
    styles = _styles(list(checked))
    for key, (steps, error) in checked.items():
        _mean_line(ax, steps / scale, error * 1000.0, key, styles[key], markers=True)

    ax.set_xlim(min_steps / scale, max_steps / scale)
    errors_mm = np.concatenate([error.ravel() for _, error in checked.values()]) * 1000.0
    positive = errors_mm[np.isfinite(errors_mm) & (errors_mm > 0)]
    if positive.size and positive.max() > 100.0 * positive.min():
        # an untrained map runs metres off: a linear axis would flatten the millimetres
        ax.set_yscale("log")
    else:
        ax.set_ylim(bottom=0.0)
    x_label = "training steps"
    if power:
        x_label += rf" ($\times 10^{{{power}}}$)"
    ax.set_xlabel(x_label, **TEXT_STYLE)
    ax.set_ylabel(r"mean positioning error $E$ [mm]", **TEXT_STYLE)
    _legend(ax)
    return fig


def figure_5(results: Mapping[str, EpsilonCurves]) -> Figure:
    """Fig. 5, "Performance comparison after training".

    Args:
        results: one :class:`EpsilonCurves` per reacher, keyed by its legend label
            (``"indirect"`` solid, ``"direct"`` dashed, ``"oracle"`` thin dotted grey).

    Returns:
        A new figure with two axes side by side: (a) P(ε) and (b) T(ε) [steps/m] against
        ε [mm].  Each line is the mean over the trials (for T, over the trials that reached
        the targets at all: a gap where none did), with the trials' min..max shaded.

    Raises:
        HybridNavError: an empty mapping, arrays of the wrong shape, or values out of range
            (naming the key).
    """
    _check_mapping("figure_5", "result", results, EpsilonCurves)
    checked: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
    for key, result in results.items():
        where = f"figure_5: result {key!r}"
        eps = _axis(where, "epsilons_m", result.epsilons_m)
        prob = _rows(where, "reach_probability", result.reach_probability, eps, "epsilons_m")
        _check_range(where, "reach_probability", prob, 0.0, 1.0)
        time = _rows(
            where,
            "time_to_target_steps_per_m",
            result.time_to_target_steps_per_m,
            eps,
            "epsilons_m",
        )
        _check_range(where, "time_to_target_steps_per_m", time, 0.0, math.inf)
        if time.shape[0] != prob.shape[0]:
            raise HybridNavError(
                f"{where}: time_to_target_steps_per_m has {time.shape[0]} trials, "
                f"reach_probability has {prob.shape[0]}"
            )
        checked[key] = (eps, prob, time)

    fig = Figure(figsize=(7.0, 2.7), layout="constrained")
    ax_p, ax_t = fig.subplots(1, 2)
    styles = _styles(list(checked))
    for key, (eps, prob, time) in checked.items():
        _mean_line(ax_p, eps * 1000.0, prob, key, styles[key], markers=False)
        _mean_line(ax_t, eps * 1000.0, time, key, styles[key], markers=False)

    eps_lo = min(float(eps[0]) for eps, _, _ in checked.values()) * 1000.0
    eps_hi = max(float(eps[-1]) for eps, _, _ in checked.values()) * 1000.0
    eps_label = r"distance to target $\varepsilon$ [mm]"
    for ax in (ax_p, ax_t):
        open_axes(ax)
        ax.set_xlim(eps_lo, eps_hi)
        ax.set_xlabel(eps_label, **TEXT_STYLE)
    ax_p.set_ylim(0.0, 1.05)
    ax_p.set_ylabel(r"target reaching probability $P(\varepsilon)$", **TEXT_STYLE)
    ax_p.set_title("(a) Target reaching probability", **TEXT_STYLE)
    ax_t.set_ylim(bottom=0.0)
    ax_t.set_ylabel(r"time-to-target $T(\varepsilon)$ [steps/m]", **TEXT_STYLE)
    ax_t.set_title("(b) Normalized time-to-target", **TEXT_STYLE)
    _legend(ax_p)
    return fig


def _nice_ceiling(value: float, step: float = 0.02) -> float:
    return math.ceil(round(value / step, 9)) * step


def figure_6(
    maps: Mapping[str, np.ndarray], mirrored: Mapping[str, np.ndarray] | None = None
) -> Figure:
    """Fig. 6, "Self-organization results of EKM": each dot one neuron's w_i = (α_i, d_i).

    Args:
        maps: the trained weights ``(N, 2)`` per panel (column 0 α [rad], column 1 d [m]),
            keyed by the panel's name; the panels are lettered (a), (b), ... in key order.
        mirrored: for a panel whose map drives targets behind the robot by the reversal
            symmetry (``reversal=mirror``), the points ``(M, 2)`` it drives by there: drawn
            as hollow circles and named in a legend, so they are not mistaken for neurons.

    Returns:
        A new figure with one axes per key, side by side, sharing the d axis (0 up to at least
        0.18 m; further, or below 0, only if a weight lies there) on α from -π to π.  A dotted
        line in each panel marks its largest d_i, labelled ``"max d = 0.159 m"``.

    Raises:
        HybridNavError: an empty mapping (or more than 26 panels), or weights that are not a
            finite ``(N, 2)`` array (naming the key).
    """
    if isinstance(maps, Mapping) and len(maps) > len(string.ascii_lowercase):
        raise HybridNavError(f"figure_6: at most 26 panels, got {len(maps)}")
    _check_mapping("figure_6", "map", maps, object)
    checked: dict[str, np.ndarray] = {}
    for key, value in maps.items():
        where = f"figure_6: map {key!r}"
        weights = _array(where, "weights", value, 2)
        if weights.shape[1] != 2:
            raise HybridNavError(
                f"{where}: weights must have shape (N, 2) (alpha, d), got {weights.shape}"
            )
        if np.isnan(weights).any():
            raise HybridNavError(f"{where}: weights contain NaN")
        checked[key] = weights
    images = {
        key: _array(f"figure_6: mirror images {key!r}", "points", value, 2)
        for key, value in (mirrored or {}).items()
    }
    unknown = sorted(set(images) - set(checked))
    if unknown:
        raise HybridNavError(f"figure_6: mirror images for {unknown[0]!r}, which has no map")

    every = np.concatenate([*checked.values(), *images.values()])
    d_bottom = min(0.0, float(every[:, 1].min()))
    # room above the largest d for its label: the top 12 % of the axis
    headroom = (float(every[:, 1].max()) - 0.12 * d_bottom) / 0.88
    d_top = max(D_AXIS_MIN_MAX_M, _nice_ceiling(headroom))
    alpha_lo = min(-math.pi, float(every[:, 0].min()))
    alpha_hi = max(math.pi, float(every[:, 0].max()))

    n = len(checked)
    fig = Figure(figsize=(3.0 * n + 0.4, 2.7), layout="constrained")
    axes = fig.subplots(1, n, sharey=True, squeeze=False)[0]
    for index, (ax, (key, weights)) in enumerate(zip(axes, checked.items(), strict=True)):
        open_axes(ax)
        ax.scatter(
            weights[:, 0],
            weights[:, 1],
            s=5,
            c="black",
            marker="o",
            linewidths=0,
            zorder=3,
            clip_on=False,  # neurons at alpha = +-pi or d = 0 are whole dots on the frame
            label="neurons $w_i$",
        )
        if key in images:
            ax.scatter(
                images[key][:, 0],
                images[key][:, 1],
                s=6,
                facecolors="none",
                edgecolors="0.5",
                marker="o",
                linewidths=0.5,
                zorder=2,
                clip_on=False,
                label=r"mirror images $(\pi-\alpha_i, d_i)$",
            )
            ax.legend(loc="upper left", frameon=False, prop=legend_font(), handletextpad=0.2)
        # a dotted line at the largest d, labelled just above it: the space there is empty
        d_max = float(weights[:, 1].max())
        ax.axhline(d_max, linestyle=":", linewidth=0.7, color="0.45", zorder=2)
        ax.annotate(
            f"max d = {d_max:.3f} m",
            xy=(1.0, d_max),
            xycoords=("axes fraction", "data"),
            xytext=(-2, 2),
            textcoords="offset points",
            ha="right",
            va="bottom",
            **{**TEXT_STYLE, "fontsize": TICK_FONT_SIZE},
        )
        ax.set_xlim(alpha_lo, alpha_hi)
        ax.set_xticks(range(-3, 4))
        ax.set_ylim(d_bottom, d_top)
        ax.yaxis.set_major_locator(MaxNLocator(nbins=6, steps=[1, 2, 4, 5, 10]))
        ax.set_xlabel(r"$\alpha$ [rad]", **TEXT_STYLE)
        ax.set_title(f"({string.ascii_lowercase[index]}) {key}", **TEXT_STYLE)
    axes[0].set_ylabel(r"$d$ [m]", **TEXT_STYLE)
    return fig
