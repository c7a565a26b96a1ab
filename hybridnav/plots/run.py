"""The paper's navigation figures (Low, Leow & Ang 2002, Section 3.2, Figs. 7-9) from a run.

* :func:`draw_run`: one run onto an axes, to scale: the rooms as they were at the end of the
  run, the obstacles in black, the moving obstacle along its path, the robot's path and its
  footprint (gray) at regular intervals, the checkpoints of every plan (a replanned checkpoint
  is a triangle, as in Fig. 9), the goal and the contacts.
* :func:`figure_run`: a figure sized from the world's aspect ratio, with a legend below it.
* :func:`save_run_figure`: write that figure as PNG, PDF or SVG, each file replaced atomically.

Everything reads a :class:`~hybridnav.io.trajectory.TrajectoryRecord`; the world comes from
the copy stored in it unless one is passed.  What is drawn is worked out in
:mod:`hybridnav.plots.trajectory`; the pieces the animation draws alike are in
:mod:`hybridnav.plots.artists`.  Nothing here touches pyplot's global state: figures are bare
:class:`matplotlib.figure.Figure` objects.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle

from hybridnav.errors import HybridNavError
from hybridnav.plots import trajectory as derived
from hybridnav.plots.artists import (
    GID_MOVING_OBSTACLE,
    base_world,
    figure_size_in,
    mark_closed_doorway,
    moving_path_patch,
    obstacle_patch,
)
from hybridnav.plots.style import (
    CLOSED_DURING_RUN_COLOR,
    CONTACT_COLOR,
    FIGURE_FORMATS,
    PATH_COLOR,
    RECOVERY_COLOR,
    ROBOT_COLOR,
    ROBOT_EDGE_COLOR,
    ROBOT_FACE_COLOR,
    TEXT_STYLE,
    checkpoint_style,
    legend_font,
    moving_shades,
    robot_shades,
    serif_axes,
    write_figure,
)
from hybridnav.plots.world import draw_world
from hybridnav.runtime.events import EventKind

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes

    from hybridnav.io.trajectory import TrajectoryRecord
    from hybridnav.world.model import World

FOOTPRINT_INTERVAL_MS = 2048
FIGURE_WIDTH_IN = 7.5
GID_FOOTPRINT = "footprint"


# ---------------------------------------------------------------------------------------------
# drawing pieces


def _draw_footprints(ax: Axes, pose: np.ndarray, radius_m: float) -> None:
    shades = robot_shades(len(pose))
    for (x, y, _), shade in zip(pose, shades, strict=True):
        circle = Circle((x, y), radius_m, facecolor=ROBOT_FACE_COLOR, edgecolor=shade)
        circle.set(linewidth=0.8, zorder=6, gid=GID_FOOTPRINT)
        ax.add_patch(circle)
    ticks = LineCollection(list(derived.heading_ticks(pose, radius_m)), colors=shades)
    ticks.set(linewidth=0.9, zorder=6.5, gid="footprint-heading")
    ax.add_collection(ticks)


def _draw_moving(ax: Axes, world: World, times_ms: np.ndarray) -> None:
    """Each moving obstacle's path, and its disc at the footprint times, light to dark."""
    colors = moving_shades(len(times_ms))
    for moving in world.moving_obstacles:
        ax.add_patch(moving_path_patch(moving))
        positions = np.atleast_2d(moving.path.position_m(times_ms))
        for (x, y), color in zip(positions, colors, strict=True):
            disc = Circle((x, y), moving.radius_m, facecolor=color, edgecolor="0.2")
            disc.set(linewidth=0.4, zorder=3, gid=GID_MOVING_OBSTACLE)
            ax.add_patch(disc)


def _draw_closed_doors(ax: Axes, start: World, end: World, t_end_ms: float) -> str | None:
    """Mark the doorways that closed during the run; returns their legend label, if any."""
    doors = derived.closed_during_run(start, end)
    whens = []
    for door in doors:
        mark_closed_doorway(ax, door)
        t_ms = derived.closing_time_ms(start, door.name, t_end_ms)
        whens.append(
            f"{door.name} doorway closed"
            + (f" at {t_ms / 1000.0:.1f} s" if t_ms is not None else "")
        )
    # said in the legend rather than beside the door, where the robot is often standing
    return ", ".join(whens) if doors else None


def _draw_checkpoints(ax: Axes, marks: derived.CheckpointMarks) -> None:
    for new in (False, True):
        for superseded in (False, True):
            select = (marks.new == new) & (marks.superseded == superseded)
            if select.any():
                gid = (
                    "checkpoints" + ("-new" if new else "") + ("-superseded" if superseded else "")
                )
                points = marks.points_m[select]
                ax.plot(
                    points[:, 0],
                    points[:, 1],
                    zorder=7,
                    gid=gid,
                    **checkpoint_style(new, superseded),
                )


def _draw_contacts(ax: Axes, record: TrajectoryRecord) -> bool:
    xy = derived.contact_points_m(record)
    if len(xy) == 0:
        return False
    ax.plot(
        xy[:, 0],
        xy[:, 1],
        "x",
        color=CONTACT_COLOR,
        markersize=5,
        markeredgewidth=1.2,
        zorder=8,
        gid="contacts",
    )
    return True


def _draw_recoveries(ax: Axes, record: TrajectoryRecord) -> bool:
    """A diamond where each recovery behaviour started, labelled with its name."""
    rows = np.flatnonzero(np.asarray(record.events.event) == EventKind.RECOVERY)
    if len(rows) == 0:
        return False
    xy = np.asarray(record.events.pose)[rows, :2]
    ax.plot(xy[:, 0], xy[:, 1], "D", color=RECOVERY_COLOR, markersize=4, zorder=8,
            gid="recoveries")  # fmt: skip
    for point, recovery in zip(xy, record.recoveries, strict=False):
        ax.annotate(recovery.behaviour.replace("_", " "), point, xytext=(3, 3),
                    textcoords="offset points", fontsize=6, color=RECOVERY_COLOR)  # fmt: skip
    return True


def _legend_handles(
    record: TrajectoryRecord,
    world: World,
    marks: derived.CheckpointMarks,
    *,
    interval_ms: float,
    has_track: bool,
    has_contacts: bool,
    closed_door_label: str | None,
    has_recoveries: bool = False,
) -> list[Artist]:
    """Proxy artists for what was drawn, nothing more."""

    def marker(label: str, **style: Any) -> Line2D:
        return Line2D([], [], label=label, **{"linestyle": "none", **style})

    handles: list[Artist] = [
        marker(
            "start",
            marker="o",
            markersize=8,
            markerfacecolor="white",
            markeredgecolor=ROBOT_COLOR,
        )
    ]
    if has_track:
        handles.append(Line2D([], [], color=PATH_COLOR, linewidth=0.8, label="robot path"))
        handles.append(
            marker(
                f"robot every {interval_ms / 1000.0:g} s, darker later",
                marker="o",
                markersize=8,
                markerfacecolor=ROBOT_FACE_COLOR,
                markeredgecolor=ROBOT_EDGE_COLOR,
            )
        )
    if world.obstacles:
        handles.append(marker("obstacle", marker="s", markersize=6, color="black"))
    if world.moving_obstacles:
        handles.append(
            marker(
                "moving obstacle, at the same times",
                marker="o",
                markersize=7,
                markerfacecolor=moving_shades(2)[1],
                markeredgecolor="0.2",
            )
        )
    labels = {
        (False, False): "checkpoint",
        (True, False): f"new checkpoint ({derived.replans_label(record)})",
        (False, True): "superseded checkpoint",
        (True, True): "superseded new checkpoint",
    }
    for (new, superseded), label in labels.items():
        if ((marks.new == new) & (marks.superseded == superseded)).any():
            handles.append(marker(label, **checkpoint_style(new, superseded)))
    handles.append(marker("goal", marker="*", markersize=10, color="gold", markeredgecolor="black"))
    if has_contacts:
        handles.append(marker("contact", marker="x", color=CONTACT_COLOR, markeredgewidth=1.2))
    if has_recoveries:
        handles.append(marker("recovery (stalled)", marker="D", markersize=4, color=RECOVERY_COLOR))
    if closed_door_label is not None:
        handles.append(
            Line2D([], [], color=CLOSED_DURING_RUN_COLOR, linewidth=3.0, label=closed_door_label)
        )
    return handles


# ---------------------------------------------------------------------------------------------
# the figure


def draw_run(
    ax: Axes,
    record: TrajectoryRecord,
    world: World | None = None,
    *,
    footprint_interval_ms: float = FOOTPRINT_INTERVAL_MS,
    legend: bool = True,
    title: bool = True,
) -> Axes:
    """Draw one navigation run onto ``ax`` like the paper's Figs. 7-9, to scale.

    Shows the rooms as they were at the end of the run (a doorway that closed during it is
    drawn closed and marked, with the time it closed), static obstacles in black, each moving
    obstacle's path with its disc at the footprint times (light to dark), the robot's path,
    its footprint (a gray disc of the robot's radius with a heading tick) every
    ``footprint_interval_ms`` from the first event plus one at the last, the checkpoints
    (the first plan's as black dots, ones a replan introduced as triangles, ones a replan
    dropped before they were reached hollow), the goal, and a red x where the robot touched
    something.  The axes are equal-aspect with limits at the world's bounds.

    Args:
        ax: the axes to draw on.
        record: the run, as :func:`~hybridnav.io.trajectory.read_trajectory` returns it.
        world: the world of the run; by default rebuilt from the copy stored in ``record``.
        footprint_interval_ms: simulated time between two footprints.
        legend: add a legend outside the axes, to their right.
        title: title the axes with the world's name, the outcome and the time.

    Returns:
        ``ax``, for chaining.

    Raises:
        HybridNavError: ``footprint_interval_ms`` is not positive, or no world is given and
            the record holds none.
    """
    handles = _draw_run(ax, record, world, footprint_interval_ms, title=title)
    if legend:
        ax.legend(
            handles=handles,
            loc="upper left",
            bbox_to_anchor=(1.01, 1.0),
            frameon=False,
            prop=legend_font(),
            borderaxespad=0.0,
        )
    return ax


def _draw_run(
    ax: Axes,
    record: TrajectoryRecord,
    world: World | None,
    footprint_interval_ms: float,
    *,
    title: bool,
) -> list[Artist]:
    """:func:`draw_run` without the legend; returns the legend's handles."""
    if not footprint_interval_ms > 0:
        raise HybridNavError(f"footprint_interval_ms: must be > 0, got {footprint_interval_ms!r}")
    world = record.world() if world is None else world
    track = derived.robot_track(record)
    t_end_ms = track.t_end_ms if track is not None else 0.0
    end_world = world.at(t_end_ms)
    draw_world(ax, base_world(end_world))
    for obstacle in end_world.obstacles:
        ax.add_patch(obstacle_patch(obstacle, present=obstacle.present))
    closed_label = _draw_closed_doors(ax, world, end_world, t_end_ms)
    marks = derived.checkpoint_marks(record).without(np.asarray(world.goal_m, dtype=float))
    _draw_checkpoints(ax, marks)
    has_contacts = has_recoveries = False
    if track is not None:
        radius_m = derived.robot_radius_m(record)
        times_ms = derived.footprint_times_ms(track, float(footprint_interval_ms))
        poses = np.asarray(record.events.pose)
        ax.plot(
            poses[:, 0], poses[:, 1], color=PATH_COLOR, linewidth=0.8, zorder=4, gid="robot-path"
        )
        _draw_footprints(ax, track.pose_at(times_ms), radius_m)
        _draw_moving(ax, end_world, times_ms)
        has_contacts = _draw_contacts(ax, record)
        has_recoveries = _draw_recoveries(ax, record)
    else:
        for moving in end_world.moving_obstacles:
            ax.add_patch(moving_path_patch(moving))
    serif_axes(ax)
    if title:
        ax.set_title(derived.run_title(record, world, track), **TEXT_STYLE)
    return _legend_handles(
        record,
        end_world,
        marks,
        interval_ms=float(footprint_interval_ms),
        has_track=track is not None,
        has_contacts=has_contacts,
        closed_door_label=closed_label,
        has_recoveries=has_recoveries,
    )


def _legend_columns(width_in: float) -> int:
    # the longest labels are about 2.3 in wide at the legend's font size
    return max(1, min(5, int(width_in / 2.3)))


def figure_run(
    record: TrajectoryRecord,
    world: World | None = None,
    *,
    width_in: float = FIGURE_WIDTH_IN,
    footprint_interval_ms: float = FOOTPRINT_INTERVAL_MS,
) -> Figure:
    """One run as a figure ``width_in`` wide, its height from the world's aspect ratio.

    The three rooms (1.5 m x 0.5 m) give a wide, low figure; the legend sits below the rooms
    so it covers none of them.  See :func:`draw_run` for what is drawn.
    """
    world = record.world() if world is None else world
    fig = Figure(layout="constrained")
    ax = fig.add_subplot()
    handles = _draw_run(ax, record, world, footprint_interval_ms, title=True)
    columns = _legend_columns(width_in)
    fig.set_size_inches(*figure_size_in(world, width_in, math.ceil(len(handles) / columns)))
    fig.legend(
        handles=handles,
        loc="outside lower center",
        ncols=columns,
        frameon=False,
        prop=legend_font(),
    )
    return fig


# ---------------------------------------------------------------------------------------------
# saving


def _figure_targets(out: str | Path | Sequence[str | Path], formats: Sequence[str]) -> list[Path]:
    """The files to write: the paths given, or ``out.<format>`` for a stem."""
    if isinstance(out, str | Path):
        path = Path(out)
        if path.is_dir():
            raise HybridNavError(f"{path}: is a folder; give a file name such as {path / 'run'}")
        if path.suffix.lower().lstrip(".") in FIGURE_FORMATS:
            targets = [path]
        else:
            # a stem such as "run" or "run.v2": append the formats, keep what it ends with
            targets = [path.with_name(f"{path.name}.{fmt}") for fmt in formats]
    else:
        targets = [Path(p) for p in out]
    if not targets:
        raise HybridNavError("save_run_figure: no files to write (formats is empty)")
    for target in targets:
        fmt = target.suffix.lower().lstrip(".")
        if fmt not in FIGURE_FORMATS:
            raise HybridNavError(
                f"{target}: cannot write a figure as {fmt or 'a file without a suffix'!r}; "
                f"use one of {', '.join(FIGURE_FORMATS)}"
            )
        if not target.name.removesuffix(target.suffix):
            raise HybridNavError(f"{target}: the figure needs a file name")
    return targets


def save_run_figure(
    record: TrajectoryRecord,
    out: str | Path | Sequence[str | Path],
    formats: Sequence[str] = ("png", "pdf"),
    *,
    world: World | None = None,
    width_in: float = FIGURE_WIDTH_IN,
    footprint_interval_ms: float = FOOTPRINT_INTERVAL_MS,
) -> list[Path]:
    """Write :func:`figure_run` of ``record``; each file is written atomically.

    Args:
        record: the run.
        out: a path ending in ``.png``, ``.pdf`` or ``.svg`` (just that file is written); a
            stem such as ``runs/fig9`` (one file per entry of ``formats``, the format appended:
            ``runs/fig9.png``, ``runs/fig9.pdf``); or a sequence of paths with suffixes.
        formats: the formats for a stem (ignored otherwise).
        world, width_in, footprint_interval_ms: as for :func:`figure_run`.

    Returns:
        The paths written, in order.  Creates missing parent folders.

    Raises:
        HybridNavError: a format is not supported, or a file cannot be written (a file
            already written stays; the one that failed leaves nothing behind).
    """
    targets = _figure_targets(out, tuple(str(f).lower().lstrip(".") for f in formats))
    fig = figure_run(record, world, width_in=width_in, footprint_interval_ms=footprint_interval_ms)
    return [write_figure(fig, target) for target in targets]
