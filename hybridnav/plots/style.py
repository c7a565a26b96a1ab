"""The house style of every figure, and the one way a figure is written to disk.

* The face and sizes: a Times-like serif (matplotlib's bundled STIX fonts) at
  :data:`FONT_SIZE` for labels and :data:`TICK_FONT_SIZE` for ticks and legends,
  :data:`TEXT_STYLE` for any text artist, PNGs at :data:`PNG_DPI`.
* The colours the world, run and animation figures share (walls, doorways, the robot, the
  path, contacts, ...).
* The small axes helpers several figures use: :func:`open_axes`, :func:`serif_axes`,
  :func:`legend_font`, :func:`checkpoint_style`, :func:`moving_shades`,
  :func:`robot_shades`.
* :func:`write_figure` writes one file atomically; :func:`save_figure` writes a figure as
  ``stem.png`` and ``stem.pdf`` through it.  Every figure of the package is saved by these two.

Nothing here touches pyplot's global state.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib import colormaps
from matplotlib.font_manager import FontProperties

from hybridnav.errors import HybridNavError
from hybridnav.io.files import atomic_output

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

FONT_FAMILY = ["STIXGeneral", "DejaVu Serif"]
FONT_SIZE = 9.0
TICK_FONT_SIZE = 8.0
PNG_DPI = 200
FIGURE_FORMATS = ("png", "pdf", "svg")

# keyword arguments for every text artist: a serif face with matching (STIX) mathtext
TEXT_STYLE: dict[str, Any] = {
    "fontfamily": FONT_FAMILY,
    "fontsize": FONT_SIZE,
    "math_fontfamily": "stix",
}

# the world
WALL_COLOR = "0.3"
CLOSED_DOOR_COLOR = "0.55"
UNKNOWN_EDGE_COLOR = "tab:red"
ROBOT_COLOR = "tab:blue"  # the start pose

# a run
ROBOT_EDGE_COLOR = "0.35"
# outlines only: footprints of a robot standing still pile up without turning black, and the
# path shows through them
ROBOT_FACE_COLOR = "none"
PATH_COLOR = "0.15"
MOVING_CMAP = "Purples"
CLOSED_DURING_RUN_COLOR = "tab:orange"
CONTACT_COLOR = "tab:red"
RECOVERY_COLOR = "tab:orange"
ACTIVE_COLOR = "tab:blue"


# ---------------------------------------------------------------------------------------------
# axes helpers


def open_axes(ax: Axes) -> None:
    """Open axes (no top or right spine), outward ticks, serif tick labels."""
    for side in ("top", "right"):
        ax.spines[side].set_visible(False)
    for side in ("left", "bottom"):
        ax.spines[side].set_linewidth(0.8)
    ax.tick_params(
        direction="out",
        length=3,
        width=0.8,
        labelsize=TICK_FONT_SIZE,
        labelfontfamily=FONT_FAMILY,
    )


def serif_axes(ax: Axes) -> None:
    """The house face on the tick labels and on the axis labels already set (by draw_world)."""
    ax.tick_params(labelsize=TICK_FONT_SIZE, labelfontfamily=FONT_FAMILY)
    for label in (ax.xaxis.label, ax.yaxis.label):
        label.set(fontfamily=FONT_FAMILY, fontsize=TEXT_STYLE["fontsize"])


def legend_font() -> FontProperties:
    """The legends' font: the house face at the tick size."""
    return FontProperties(family=FONT_FAMILY, size=TICK_FONT_SIZE)


def checkpoint_style(new: bool, superseded: bool) -> dict[str, Any]:
    """Marker keywords for a checkpoint: a dot, a triangle if a replan brought it, hollow if a
    replan dropped it before it was reached (as in the paper's Fig. 9)."""
    return {
        "marker": "^" if new else "o",
        "markersize": 6.0 if new else 3.5,
        "markerfacecolor": "white" if superseded else "black",
        "markeredgecolor": "black",
        "markeredgewidth": 0.8,
        "linestyle": "none",
    }


def moving_shades(n: int) -> np.ndarray:
    """``n`` RGBA colours ``(n, 4)`` for a moving obstacle, from light (early) to dark (late)."""
    return colormaps[MOVING_CMAP](np.linspace(0.3, 0.95, max(n, 1)))[:n]


def robot_shades(n: int) -> list[str]:
    """``n`` grays from light (early) to dark (late), so that a footprint can be matched with
    the moving obstacle's disc of the same shade (drawn at the same time)."""
    return [str(round(g, 3)) for g in np.linspace(0.62, 0.1, max(n, 1))[:n]]


# ---------------------------------------------------------------------------------------------
# writing


def write_figure(fig: Figure, path: str | Path, *, dpi: float | None = None) -> Path:
    """Write ``fig`` atomically to ``path``, its format from the suffix (png, pdf, svg).

    The figure is rendered into a temporary file beside ``path`` and renamed over it, so a
    reader sees the old file or the whole new one, and a failed write leaves no temporary file.
    Creates missing parent folders; closes nothing.

    Args:
        fig: the figure.
        path: the file to write.
        dpi: pixels per inch, for every format; by default :data:`PNG_DPI` for a PNG and
            matplotlib's default for PDF and SVG (where only rasterised artists use it).

    Returns:
        ``path``.

    Raises:
        HybridNavError: an unsupported suffix, or the file cannot be written (naming it).
    """
    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in FIGURE_FORMATS:
        raise HybridNavError(f"{path}: the image must end in .png, .pdf or .svg")
    if dpi is None and fmt == "png":
        dpi = PNG_DPI
    extra: dict[str, Any] = {} if dpi is None else {"dpi": dpi}
    with atomic_output(path, "figure") as tmp, open(tmp, "wb") as handle:
        fig.savefig(handle, format=fmt, **extra)
    return path


def save_figure(
    fig: Figure, out_dir: Path, stem: str, formats: Sequence[str] = ("png", "pdf")
) -> list[Path]:
    """Write ``fig`` to ``out_dir/stem.<format>`` for each format (PNG at 200 dpi).

    Each file goes through :func:`write_figure`, so a reader never sees half a figure and a
    failed write leaves no temporary file (a file already written stays if a later one then
    fails).  Creates ``out_dir``; closes nothing.

    Args:
        fig: the figure.
        out_dir: the folder to write into.
        stem: the file name without its suffix.
        formats: the formats, in the order they are written (png, pdf, svg).

    Returns:
        The paths written, in the order of ``formats`` (``[png, pdf]`` by default).

    Raises:
        HybridNavError: ``stem`` is not a plain file name, a format is not supported (both
            checked before anything is written), or a file cannot be written.
    """
    if not stem or Path(stem).name != stem or stem in {".", ".."}:
        raise HybridNavError(f"save_figure: stem must be a plain file name, got {stem!r}")
    paths = [Path(out_dir) / f"{stem}.{str(fmt).lower().lstrip('.')}" for fmt in formats]
    for path in paths:
        if path.suffix.lstrip(".") not in FIGURE_FORMATS:
            raise HybridNavError(f"{path}: the image must end in .png, .pdf or .svg")
    return [write_figure(fig, path) for path in paths]
