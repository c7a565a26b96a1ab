"""A sweep's metric against one swept parameter: means over seeds with std error bars.

In the house style of :mod:`hybridnav.plots.style`, like the EKM figures (black and grey line
art, a Times-like serif, open axes, no title): one line per combination of the other swept
parameters, each point the mean over the seeds with a bar of ± one sample standard deviation,
and every job's own value as a small grey dot behind it.  Works from plain arrays; the caller
owns the figure.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from hybridnav.errors import HybridNavError
from hybridnav.plots.style import FONT_FAMILY, FONT_SIZE, legend_font, open_axes, save_figure

_MARKERS = ("o", "s", "^", "D", "v", "P", "X")
_LINESTYLES = ("-", "--", ":", "-.")
_GREYS = ("black", "0.35", "0.6")
LOG_SPAN = 20.0  # positive x values spanning this factor or more get a log axis


@dataclass(frozen=True, eq=False)
class Series:
    """One line: x positions, the mean and std at each, and the single jobs' values."""

    x: np.ndarray  # (K,) float
    mean: np.ndarray  # (K,) float, NaN where no job finished
    std: np.ndarray  # (K,) float, NaN where fewer than two
    points_x: np.ndarray  # (J,) float
    points_y: np.ndarray  # (J,) float


def sweep_figure(
    series: Mapping[str, Series],
    x_label: str,
    y_label: str,
    categories: Sequence[str] | None = None,
) -> Figure:
    """The metric against the parameter, one line per entry of ``series`` (its label).

    ``categories``: tick labels for x = 0, 1, ... when the parameter is not a number.
    """
    if not series:
        raise HybridNavError("sweep plot: no job has finished, so there is nothing to plot")
    fig = Figure(figsize=(3.6, 2.7))
    ax = fig.add_subplot()
    for i, (label, s) in enumerate(series.items()):
        color = _GREYS[i % len(_GREYS)]
        ax.plot(s.points_x, s.points_y, ".", color="0.7", markersize=3, zorder=1)
        ax.errorbar(
            s.x,
            s.mean,
            yerr=np.where(np.isnan(s.std), 0.0, s.std),
            label=label or None,
            color=color,
            linestyle=_LINESTYLES[i % len(_LINESTYLES)],
            linewidth=1.0,
            marker=_MARKERS[i % len(_MARKERS)],
            markersize=3.5,
            markerfacecolor="white",
            capsize=2.5,
            elinewidth=0.8,
            zorder=3,
        )
    ax.set_xlabel(x_label, fontfamily=FONT_FAMILY, fontsize=FONT_SIZE)
    ax.set_ylabel(y_label, fontfamily=FONT_FAMILY, fontsize=FONT_SIZE)
    if categories is not None:
        ax.set_xticks(range(len(categories)), list(categories))
        ax.set_xlim(-0.5, len(categories) - 0.5)
    else:
        xs = np.concatenate([s.x for s in series.values()])
        if xs.size and xs.min() > 0 and xs.max() / xs.min() >= LOG_SPAN:
            ax.set_xscale("log")
    open_axes(ax)
    if any(series):
        ax.legend(loc="best", frameon=False, prop=legend_font())
    fig.tight_layout()
    return fig


def save_sweep_figure(fig: Figure, out_dir: Path, stem: str) -> list[Path]:
    """Write ``out_dir/stem.png`` and ``.pdf`` atomically (see :func:`plots.style.save_figure`)."""
    return save_figure(fig, out_dir, stem)
