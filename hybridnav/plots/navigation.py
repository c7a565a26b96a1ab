"""The paper's navigation figures (Low, Leow & Ang 2002, Section 3.2, Figs. 7-9) from a run.

* :func:`draw_run`: one run onto an axes, to scale: the rooms as they were at the end of the
  run, the obstacles in black, the moving obstacle along its path, the robot's path and its
  footprint (gray) at regular intervals, the checkpoints of every plan (a replanned checkpoint
  is a triangle, as in Fig. 9), the goal and the contacts.
* :func:`figure_run`: a figure sized from the world's aspect ratio, with a legend below it.
* :func:`save_run_figure`: write that figure as PNG, PDF or SVG, each file replaced atomically.
* :func:`animate_run`: the run as a GIF (or an MP4 when ffmpeg is installed), written
  atomically.

Everything reads a :class:`~hybridnav.io.trajectory.TrajectoryRecord`; the world comes from
the copy stored in it unless one is passed.  Like :mod:`hybridnav.plots.ekm`, nothing here
touches pyplot's global state: figures are bare :class:`matplotlib.figure.Figure` objects.
"""

from __future__ import annotations

import contextlib
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib import colormaps
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.font_manager import FontProperties
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Polygon
from PIL import Image

from hybridnav.errors import HybridNavError
from hybridnav.io.files import atomic_output
from hybridnav.plots.ekm import _TEXT as TEXT_STYLE
from hybridnav.plots.ekm import FONT_FAMILY, PNG_DPI, TICK_FONT_SIZE
from hybridnav.plots.ekm import _write_atomically as write_figure_atomically
from hybridnav.plots.world import CLOSED_DOOR_COLOR, WALL_COLOR, _door_line, draw_world
from hybridnav.plots.world import ROBOT_COLOR as START_COLOR

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.text import Text

    from hybridnav.io.trajectory import TrajectoryRecord
    from hybridnav.signals import FloatArray
    from hybridnav.world.model import Doorway, MovingObstacle, Obstacle, World

DEFAULT_ROBOT_RADIUS_M = 0.025  # files written before robot_radius_m was recorded: a Khepera
FOOTPRINT_INTERVAL_MS = 2048
FIGURE_WIDTH_IN = 7.5
ANIMATION_WIDTH_IN = 6.0
ANIMATION_DPI = 100
ANIMATION_FPS = 20
# 1000 * 10.24 / 20 fps = one frame per 512 ms of simulated time
ANIMATION_SPEEDUP = 10.24
# a 120 s run at one frame per 512 ms is 236 frames; longer runs are sampled more coarsely
ANIMATION_MAX_FRAMES = 240
FIGURE_FORMATS = ("png", "pdf", "svg")

ROBOT_EDGE_COLOR = "0.35"
# outlines only: footprints of a robot standing still pile up without turning black, and the
# path shows through them
ROBOT_FACE_COLOR = "none"
PATH_COLOR = "0.15"
MOVING_CMAP = "Purples"
CLOSED_DURING_RUN_COLOR = "tab:orange"
CONTACT_COLOR = "tab:red"
ACTIVE_COLOR = "tab:blue"
# checkpoints closer than this are the same checkpoint (planners recompute doorway centres)
SAME_CHECKPOINT_M = 1e-4

_GID_FOOTPRINT = "footprint"
_GID_MOVING = "moving-obstacle"


# ---------------------------------------------------------------------------------------------
# reading the record


@dataclass(frozen=True, eq=False)
class _Track:
    """The robot's poses, one row per distinct event time (the last event at that time)."""

    t_ms: np.ndarray  # (N,) strictly increasing
    pose: np.ndarray  # (N, 3) x [m], y [m], unwrapped heading [rad]
    row: np.ndarray  # (N,) index of the event row each sample came from

    @property
    def t_start_ms(self) -> float:
        return float(self.t_ms[0])

    @property
    def t_end_ms(self) -> float:
        return float(self.t_ms[-1])

    def pose_at(self, t_ms: np.ndarray) -> np.ndarray:
        """Poses ``(Q, 3)`` at times ``t_ms``, linear between events (clamped at the ends)."""
        t = np.asarray(t_ms, dtype=float)
        return np.column_stack([np.interp(t, self.t_ms, self.pose[:, i]) for i in range(3)])

    def row_at(self, t_ms: float) -> int:
        """The event row in force at ``t_ms``: the last one at or before it."""
        i = max(int(np.searchsorted(self.t_ms, t_ms, side="right")) - 1, 0)
        return int(self.row[i])


def _track(record: TrajectoryRecord) -> _Track | None:
    """The robot's track, or None for a record without events."""
    events = record.events
    if len(events) == 0:
        return None
    t_ms = np.asarray(events.t_ms, dtype=float)
    # several modules wake at the same millisecond; the last row holds the state after them
    times, first = np.unique(t_ms, return_index=True)
    last = np.append(first[1:], len(t_ms)) - 1
    pose = np.asarray(events.pose, dtype=float)[last].copy()
    # unwrapped, so interpolating across the +-pi seam does not spin the robot round
    pose[:, 2] = np.unwrap(pose[:, 2])
    return _Track(times, pose, last)


def _robot_radius_m(record: TrajectoryRecord) -> float:
    value = record.attrs.get("robot_radius_m", DEFAULT_ROBOT_RADIUS_M)
    try:
        radius = float(value)
    except (TypeError, ValueError):
        return DEFAULT_ROBOT_RADIUS_M
    return radius if math.isfinite(radius) and radius > 0 else DEFAULT_ROBOT_RADIUS_M


def _world_at(world: World, t_ms: float) -> World:
    """``world`` after every timed change at or before ``t_ms``."""
    for change in world.changes:
        if change.t_ms <= t_ms:
            world = world.apply(change)
    return world


def _attr_float(record: TrajectoryRecord, key: str) -> float | None:
    try:
        value = float(record.attrs[key])
    except (KeyError, TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _title(record: TrajectoryRecord, world: World, track: _Track | None) -> str:
    """World name, outcome and time; whatever a damaged or old file lacks is left out."""
    name = str(record.attrs.get("world_name") or world.name)
    outcome = record.attrs.get("outcome")
    duration_ms = _attr_float(record, "duration_ms")
    if duration_ms is None and track is not None:
        duration_ms = track.t_end_ms
    parts = [name]
    head = str(outcome) if outcome is not None else "outcome not recorded"
    if duration_ms is not None:
        head += f" after {duration_ms / 1000.0:.1f} s"
    parts.append(head)
    details = []
    reached = _attr_float(record, "checkpoints_reached")
    if reached is not None:
        details.append(f"{int(reached)} checkpoint{'s' if reached != 1 else ''}")
    contacts = _attr_float(record, "contacts")
    if contacts is not None:
        details.append(f"{int(contacts)} contact{'s' if contacts != 1 else ''}")
    replans = len(record.plans) - 1
    if replans > 0:
        details.append(f"{replans} replan{'s' if replans != 1 else ''}")
    if record.plans and len(record.plans[-1].checkpoints_m) == 0:
        details.append("goal unreachable")
    text = " \N{EM DASH} ".join(parts)
    return f"{text} ({', '.join(details)})" if details else text


# ---------------------------------------------------------------------------------------------
# checkpoints across plans


def _plan_points(record: TrajectoryRecord, i: int) -> np.ndarray:
    return np.asarray(record.plans[i].checkpoints_m, dtype=float).reshape(-1, 2)


def _contains(points: np.ndarray, point: np.ndarray) -> bool:
    if len(points) == 0:
        return False
    return bool((np.linalg.norm(points - point, axis=1) <= SAME_CHECKPOINT_M).any())


def _new_masks(record: TrajectoryRecord) -> list[np.ndarray]:
    """Per plan, which of its checkpoints the plan before did not have (none for plan 0)."""
    masks = []
    for i in range(len(record.plans)):
        points = _plan_points(record, i)
        if i == 0:
            masks.append(np.zeros(len(points), dtype=bool))
        else:
            before = _plan_points(record, i - 1)
            masks.append(np.array([not _contains(before, p) for p in points], dtype=bool))
    return masks


def _active_index_before(record: TrajectoryRecord, plan: int, t_ms: float) -> int:
    """The checkpoint ``plan`` was heading for just before ``t_ms`` (0 if it never ran)."""
    events = record.events
    rows = np.flatnonzero((np.asarray(events.plan_index) == plan) & (events.t_ms <= t_ms))
    return int(events.checkpoint_index[rows[-1]]) if len(rows) else 0


@dataclass(frozen=True, eq=False)
class _CheckpointMarks:
    """Every distinct checkpoint of every plan, classified for drawing."""

    points_m: np.ndarray  # (C, 2)
    new: np.ndarray  # (C,) bool: introduced by a replan (a triangle)
    superseded: np.ndarray  # (C,) bool: dropped by a replan before it was reached (hollow)

    def without(self, point_m: np.ndarray) -> _CheckpointMarks:
        """The marks except one at ``point_m`` (the goal: its star marks it already)."""
        keep = np.linalg.norm(self.points_m - point_m, axis=1) > SAME_CHECKPOINT_M
        return _CheckpointMarks(self.points_m[keep], self.new[keep], self.superseded[keep])


def _checkpoint_marks(record: TrajectoryRecord) -> _CheckpointMarks:
    points: list[np.ndarray] = []
    new: list[bool] = []
    superseded: list[bool] = []

    def find(point: np.ndarray) -> int:
        for k, known in enumerate(points):
            if np.linalg.norm(known - point) <= SAME_CHECKPOINT_M:
                return k
        return -1

    masks = _new_masks(record)
    for i, plan in enumerate(record.plans):
        current = _plan_points(record, i)
        if i > 0:
            # only the checkpoints still ahead when the replan came can be superseded: one
            # already reached drops out of the new plan because it is behind the robot
            before = _plan_points(record, i - 1)
            ahead = before[_active_index_before(record, i - 1, plan.t_ms) :]
            for point in ahead:
                k = find(point)  # always found: every earlier plan's points are in the list
                if k >= 0 and not _contains(current, point):
                    superseded[k] = True
        for point, is_new in zip(current, masks[i], strict=True):
            k = find(point)
            if k < 0:
                points.append(point)
                new.append(bool(is_new))
                superseded.append(False)
            else:
                superseded[k] = False  # planned again
    return _CheckpointMarks(
        np.array(points).reshape(-1, 2), np.array(new, dtype=bool), np.array(superseded, bool)
    )


# ---------------------------------------------------------------------------------------------
# drawing pieces


def _base_world(world: World) -> World:
    """What :func:`draw_world` draws for us: walls, doorways, start and goal; the obstacles
    and checkpoints are drawn here, in the paper's style."""
    return replace(world, obstacles=(), moving_obstacles=(), checkpoints_m=np.zeros((0, 2)))


def _obstacle_patch(obstacle: Obstacle, *, present: bool) -> Circle | Polygon:
    """A static obstacle in black, as in Fig. 7 (known or not); an absent one dotted."""
    patch: Circle | Polygon
    if obstacle.shape == "circle":
        patch = Circle(tuple(obstacle.center_m), obstacle.radius_m)
    else:
        patch = Polygon(obstacle.polygon_m, closed=True)
    if present:
        patch.set(facecolor="black", edgecolor="black", linewidth=0.5, zorder=3)
    else:
        patch.set(facecolor="none", edgecolor="black", linestyle=":", linewidth=1.0, zorder=3)
    patch.set_gid(f"obstacle:{obstacle.name}")
    return patch


def _moving_path_patch(moving: MovingObstacle) -> Circle:
    path = moving.path
    circle = Circle(path.center_m, path.radius_m, fill=False, linestyle=":", edgecolor="0.45")
    circle.set(linewidth=0.8, zorder=2, gid=f"moving-path:{moving.name}")
    return circle


def _shades(n: int) -> np.ndarray:
    """``n`` colours from light (early) to dark (late)."""
    return colormaps[MOVING_CMAP](np.linspace(0.3, 0.95, max(n, 1)))[:n]


def _footprint_times_ms(track: _Track, interval_ms: float) -> np.ndarray:
    """Every ``interval_ms`` from the start, plus the end (once, if it falls on the grid)."""
    start, end = track.t_start_ms, track.t_end_ms
    times = start + interval_ms * np.arange(math.ceil((end - start) / interval_ms))
    return np.append(times[times < end], end)


def _heading_ticks(pose: np.ndarray, radius_m: float) -> np.ndarray:
    """Segments ``(Q, 2, 2)`` from each centre to the rim in the heading direction."""
    tip = pose[:, :2] + radius_m * np.column_stack([np.cos(pose[:, 2]), np.sin(pose[:, 2])])
    return np.stack([pose[:, :2], tip], axis=1)


def _robot_shades(n: int) -> list[str]:
    """``n`` grays from light (early) to dark (late), so that a footprint can be matched with
    the moving obstacle's disc of the same shade (drawn at the same time)."""
    return [str(round(g, 3)) for g in np.linspace(0.62, 0.1, max(n, 1))[:n]]


def _draw_footprints(ax: Axes, pose: np.ndarray, radius_m: float) -> None:
    shades = _robot_shades(len(pose))
    for (x, y, _), shade in zip(pose, shades, strict=True):
        circle = Circle((x, y), radius_m, facecolor=ROBOT_FACE_COLOR, edgecolor=shade)
        circle.set(linewidth=0.8, zorder=6, gid=_GID_FOOTPRINT)
        ax.add_patch(circle)
    ticks = LineCollection(list(_heading_ticks(pose, radius_m)), colors=shades)
    ticks.set(linewidth=0.9, zorder=6.5, gid="footprint-heading")
    ax.add_collection(ticks)


def _draw_moving(ax: Axes, world: World, times_ms: np.ndarray) -> None:
    """Each moving obstacle's path, and its disc at the footprint times, light to dark."""
    colors = _shades(len(times_ms))
    for moving in world.moving_obstacles:
        ax.add_patch(_moving_path_patch(moving))
        positions = np.atleast_2d(moving.path.position_m(times_ms))
        for (x, y), color in zip(positions, colors, strict=True):
            disc = Circle((x, y), moving.radius_m, facecolor=color, edgecolor="0.2")
            disc.set(linewidth=0.4, zorder=3, gid=_GID_MOVING)
            ax.add_patch(disc)


def _closed_during_run(start: World, end: World) -> list[Doorway]:
    """Doorways open at the start of the run and closed at its end."""
    was_open = {d.name for d in start.doorways if d.is_open}
    return [d for d in end.doorways if not d.is_open and d.name in was_open]


def _closing_time_ms(world: World, name: str, t_end_ms: float) -> float | None:
    times = [
        c.t_ms
        for c in world.changes
        if c.target == name and c.action == "close" and c.t_ms <= t_end_ms
    ]
    return float(times[-1]) if times else None


def _draw_closed_doors(ax: Axes, start: World, end: World, t_end_ms: float) -> str | None:
    """Mark the doorways that closed during the run; returns their legend label, if any."""
    doors = _closed_during_run(start, end)
    whens = []
    for door in doors:
        line = _door_line(door)
        ax.plot(
            line[:, 0],
            line[:, 1],
            color=CLOSED_DURING_RUN_COLOR,
            linewidth=3.0,
            solid_capstyle="butt",
            zorder=4,
            gid=f"closed-doorway:{door.name}",
        )
        t_ms = _closing_time_ms(start, door.name, t_end_ms)
        whens.append(
            f"{door.name} doorway closed"
            + (f" at {t_ms / 1000.0:.1f} s" if t_ms is not None else "")
        )
    # said in the legend rather than beside the door, where the robot is often standing
    return ", ".join(whens) if doors else None


def _checkpoint_style(new: bool, superseded: bool) -> dict[str, Any]:
    return {
        "marker": "^" if new else "o",
        "markersize": 6.0 if new else 3.5,
        "markerfacecolor": "white" if superseded else "black",
        "markeredgecolor": "black",
        "markeredgewidth": 0.8,
        "linestyle": "none",
    }


def _draw_checkpoints(ax: Axes, marks: _CheckpointMarks) -> None:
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
                    **_checkpoint_style(new, superseded),
                )


def _draw_contacts(ax: Axes, record: TrajectoryRecord) -> bool:
    contact = np.asarray(record.events.contact, dtype=bool)
    if not contact.any():
        return False
    # a robot pushing against a wall records hundreds of contacts at one spot: draw each
    # distinct millimetre once
    xy = np.unique(np.round(np.asarray(record.events.pose)[contact, :2], 3), axis=0)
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


def _replans_with_new(record: TrajectoryRecord) -> str:
    """When the replans that brought new checkpoints came: ``replan at 8.2 s``."""
    times_s = [
        record.plans[i].t_ms / 1000.0 for i, mask in enumerate(_new_masks(record)) if mask.any()
    ]
    if not times_s or len(times_s) > 3:
        return f"{len(times_s)} replans" if times_s else "replan"
    return (
        f"replan{'s' if len(times_s) > 1 else ''} at "
        + ", ".join(f"{t:.1f}" for t in times_s)
        + " s"
    )


def _legend_handles(
    record: TrajectoryRecord,
    world: World,
    marks: _CheckpointMarks,
    *,
    interval_ms: float,
    has_track: bool,
    has_contacts: bool,
    closed_door_label: str | None,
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
            markeredgecolor=START_COLOR,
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
                markerfacecolor=_shades(2)[1],
                markeredgecolor="0.2",
            )
        )
    labels = {
        (False, False): "checkpoint",
        (True, False): f"new checkpoint ({_replans_with_new(record)})",
        (False, True): "superseded checkpoint",
        (True, True): "superseded new checkpoint",
    }
    for (new, superseded), label in labels.items():
        if ((marks.new == new) & (marks.superseded == superseded)).any():
            handles.append(marker(label, **_checkpoint_style(new, superseded)))
    handles.append(marker("goal", marker="*", markersize=10, color="gold", markeredgecolor="black"))
    if has_contacts:
        handles.append(marker("contact", marker="x", color=CONTACT_COLOR, markeredgewidth=1.2))
    if closed_door_label is not None:
        handles.append(
            Line2D([], [], color=CLOSED_DURING_RUN_COLOR, linewidth=3.0, label=closed_door_label)
        )
    return handles


def _serif_axes(ax: Axes) -> None:
    """The house face (as in the EKM figures) on the tick and axis labels draw_world set."""
    ax.tick_params(labelsize=TICK_FONT_SIZE, labelfontfamily=FONT_FAMILY)
    for label in (ax.xaxis.label, ax.yaxis.label):
        label.set(fontfamily=FONT_FAMILY, fontsize=TEXT_STYLE["fontsize"])


def _legend_font() -> FontProperties:
    return FontProperties(family=FONT_FAMILY, size=TICK_FONT_SIZE)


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
            prop=_legend_font(),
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
    track = _track(record)
    t_end_ms = track.t_end_ms if track is not None else 0.0
    end_world = _world_at(world, t_end_ms)
    draw_world(ax, _base_world(end_world))
    for obstacle in end_world.obstacles:
        ax.add_patch(_obstacle_patch(obstacle, present=obstacle.present))
    closed_label = _draw_closed_doors(ax, world, end_world, t_end_ms)
    marks = _checkpoint_marks(record).without(np.asarray(world.goal_m, dtype=float))
    _draw_checkpoints(ax, marks)
    has_contacts = False
    if track is not None:
        radius_m = _robot_radius_m(record)
        times_ms = _footprint_times_ms(track, float(footprint_interval_ms))
        poses = np.asarray(record.events.pose)
        ax.plot(
            poses[:, 0], poses[:, 1], color=PATH_COLOR, linewidth=0.8, zorder=4, gid="robot-path"
        )
        _draw_footprints(ax, track.pose_at(times_ms), radius_m)
        _draw_moving(ax, end_world, times_ms)
        has_contacts = _draw_contacts(ax, record)
    else:
        for moving in end_world.moving_obstacles:
            ax.add_patch(_moving_path_patch(moving))
    _serif_axes(ax)
    if title:
        ax.set_title(_title(record, world, track), **TEXT_STYLE)
    return _legend_handles(
        record,
        end_world,
        marks,
        interval_ms=float(footprint_interval_ms),
        has_track=track is not None,
        has_contacts=has_contacts,
        closed_door_label=closed_label,
    )


def _legend_columns(width_in: float) -> int:
    # the longest labels are about 2.3 in wide at the legend's font size
    return max(1, min(5, int(width_in / 2.3)))


def _figure_size_in(world: World, width_in: float, legend_rows: int) -> tuple[float, float]:
    """A figure ``width_in`` wide whose height fits the world's aspect plus the decorations."""
    b = world.bounds
    aspect = (b.y_max_m - b.y_min_m) / (b.x_max_m - b.x_min_m)
    # margins for the y labels and the x labels, title and legend rows below (inches)
    axes_width_in = width_in - 0.75
    height_in = axes_width_in * aspect + 0.95 + 0.2 * legend_rows
    return width_in, height_in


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
    fig.set_size_inches(*_figure_size_in(world, width_in, math.ceil(len(handles) / columns)))
    fig.legend(
        handles=handles,
        loc="outside lower center",
        ncols=columns,
        frameon=False,
        prop=_legend_font(),
    )
    return fig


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
    for target in targets:
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise HybridNavError(f"{target}: cannot write the figure ({err})") from err
        extra = {"dpi": PNG_DPI} if target.suffix.lower() == ".png" else {}
        write_figure_atomically(fig, target, **extra)
    return targets


# ---------------------------------------------------------------------------------------------
# the animation


def _frame_times_ms(track: _Track, step_ms: float, max_frames: int) -> np.ndarray:
    """Evenly spaced times from the first to the last event, at most ``step_ms`` apart
    unless that would take more than ``max_frames`` frames."""
    span_ms = track.t_end_ms - track.t_start_ms
    n = min(math.ceil(span_ms / step_ms) + 1, max_frames) if span_ms > 0 else 1
    return np.linspace(track.t_start_ms, track.t_end_ms, max(n, 1))


@dataclass(eq=False)
class _Toggle:
    """Artists shown from ``since_ms`` until just before ``until_ms``."""

    artists: list[Artist]
    since_ms: float
    until_ms: float

    def update(self, t_ms: float) -> None:
        shown = self.since_ms <= t_ms < self.until_ms
        for artist in self.artists:
            artist.set_visible(shown)


def _state_intervals(world: World, t_end_ms: float) -> list[tuple[float, float, World]]:
    """The world's successive states: ``(since_ms, until_ms, world)``."""
    times = sorted({c.t_ms for c in world.changes if c.t_ms <= t_end_ms})
    edges = [-math.inf, *[float(t) for t in times], math.inf]
    return [(lo, hi, _world_at(world, lo)) for lo, hi in itertools.pairwise(edges)]


def _door_artists(ax: Axes, door: Doorway, *, closed_in_run: bool) -> list[Artist]:
    """A doorway as :func:`draw_world` draws it: dashed when open, filled when closed; and
    marked as in :func:`draw_run` if it was open when the run began."""
    if door.is_open:
        line = _door_line(door)
        return list(
            ax.plot(line[:, 0], line[:, 1], linestyle="--", linewidth=0.8, color=WALL_COLOR)
        )
    patch = Polygon(door.polygon_m, closed=True)
    patch.set(facecolor=CLOSED_DOOR_COLOR, edgecolor=WALL_COLOR, linewidth=0.5)
    ax.add_patch(patch)
    if not closed_in_run:
        return [patch]
    line = _door_line(door)
    (mark,) = ax.plot(
        line[:, 0],
        line[:, 1],
        color=CLOSED_DURING_RUN_COLOR,
        linewidth=3.0,
        solid_capstyle="butt",
        zorder=4,
    )
    return [patch, mark]


def _draw_world_states(ax: Axes, world: World, t_end_ms: float) -> list[_Toggle]:
    """Doorways and static obstacles for each state of the world, each shown in its time."""
    toggles = []
    was_open = {d.name for d in world.doorways if d.is_open}
    for since_ms, until_ms, state in _state_intervals(world, t_end_ms):
        artists: list[Artist] = []
        for door in state.doorways:
            artists.extend(_door_artists(ax, door, closed_in_run=door.name in was_open))
        for obstacle in state.obstacles:
            patch = _obstacle_patch(obstacle, present=obstacle.present)
            ax.add_patch(patch)
            artists.append(patch)
        toggles.append(_Toggle(artists, since_ms, until_ms))
    return toggles


@dataclass(eq=False)
class _Frames:
    """The artists an animation frame updates."""

    record: TrajectoryRecord
    world: World
    track: _Track
    radius_m: float
    new_masks: list[np.ndarray]
    toggles: list[_Toggle]
    path: Line2D
    robot: Circle
    heading: Line2D
    moving: list[tuple[MovingObstacle, Circle]]
    pending: Line2D
    pending_new: Line2D
    reached: Line2D
    active: Line2D
    contacts: Line2D
    clock: Text

    @property
    def figure(self) -> Figure:
        fig = self.path.get_figure(root=True)
        assert isinstance(fig, Figure)
        return fig

    def artists(self) -> list[Artist]:
        """Every artist a frame may change (the rest is the same in every frame)."""
        fixed: list[Artist] = [
            self.path,
            self.robot,
            self.heading,
            self.pending,
            self.pending_new,
            self.reached,
            self.active,
            self.contacts,
            self.clock,
        ]
        return (
            fixed
            + [disc for _, disc in self.moving]
            + [artist for toggle in self.toggles for artist in toggle.artists]
        )

    def freeze_layout(self, t_ms: float, dpi: float) -> None:
        """Lay the figure out once, at ``t_ms`` (the longest clock text), and keep it so:
        laying it out for every frame costs more than drawing one, and would let it move."""
        fig = self.figure
        fig.set_dpi(dpi)
        self.update(t_ms)
        fig.draw_without_rendering()
        fig.set_layout_engine("none")

    def update(self, t_ms: float) -> None:
        for toggle in self.toggles:
            toggle.update(t_ms)
        pose = self.track.pose_at(np.array([t_ms]))[0]
        row = self.track.row_at(t_ms)
        events = self.record.events
        upto = events.t_ms <= t_ms
        xy = np.vstack([np.asarray(events.pose)[upto, :2], pose[:2]])
        self.path.set_data(xy[:, 0], xy[:, 1])
        self.robot.set_center((pose[0], pose[1]))
        tick = _heading_ticks(pose[None, :], self.radius_m)[0]
        self.heading.set_data(tick[:, 0], tick[:, 1])
        for moving, disc in self.moving:
            x, y = np.asarray(moving.path.position_m(t_ms), dtype=float)
            disc.set_center((float(x), float(y)))
        hit = np.asarray(events.contact, dtype=bool) & upto
        self.contacts.set_data(np.asarray(events.pose)[hit, 0], np.asarray(events.pose)[hit, 1])
        self._update_plan(int(events.plan_index[row]), int(events.checkpoint_index[row]))
        self.clock.set_text(f"t = {t_ms / 1000.0:5.1f} s")

    def _update_plan(self, plan: int, index: int) -> None:
        empty = np.zeros((0, 2))
        points, new = empty, np.zeros(0, dtype=bool)
        if 0 <= plan < len(self.record.plans):
            points, new = _plan_points(self.record, plan), self.new_masks[plan]
        ahead = np.arange(len(points)) >= index
        for line, select in (
            (self.reached, ~ahead),
            (self.pending, ahead & ~new),
            (self.pending_new, ahead & new),
        ):
            line.set_data(points[select, 0], points[select, 1])
        current = points[index : index + 1] if 0 <= index < len(points) else empty
        self.active.set_data(current[:, 0], current[:, 1])


def _animation_figure(record: TrajectoryRecord, world: World, track: _Track) -> _Frames:
    fig = Figure(layout="constrained")
    fig.set_size_inches(*_figure_size_in(world, ANIMATION_WIDTH_IN, 0))
    ax = fig.add_subplot()
    # walls, start and goal once; the doorways and obstacles change with time
    draw_world(ax, replace(_base_world(world), doorways=()))
    toggles = _draw_world_states(ax, world, track.t_end_ms)
    _serif_axes(ax)
    radius_m = _robot_radius_m(record)
    moving = []
    for obstacle in world.moving_obstacles:
        ax.add_patch(_moving_path_patch(obstacle))
        disc = Circle((0.0, 0.0), obstacle.radius_m, facecolor=_shades(2)[1], edgecolor="0.2")
        disc.set(linewidth=0.5, zorder=3, gid=_GID_MOVING)
        ax.add_patch(disc)
        moving.append((obstacle, disc))
    robot = Circle((0.0, 0.0), radius_m, facecolor=(0.5, 0.5, 0.5, 0.6), edgecolor="0.2")
    robot.set(linewidth=0.8, zorder=6)
    ax.add_patch(robot)

    def line(**style: Any) -> Line2D:
        (artist,) = ax.plot([], [], **style)
        return artist

    frames = _Frames(
        record=record,
        world=world,
        track=track,
        radius_m=radius_m,
        new_masks=_new_masks(record),
        toggles=toggles,
        path=line(color=PATH_COLOR, linewidth=0.8, zorder=4),
        robot=robot,
        heading=line(color="0.1", linewidth=1.2, zorder=6.5),
        moving=moving,
        pending=line(zorder=7, **_checkpoint_style(False, False)),
        pending_new=line(zorder=7, **_checkpoint_style(True, False)),
        # reached ones fade to gray (hollow means superseded, as in the figure)
        reached=line(
            zorder=7,
            **{
                **_checkpoint_style(False, False),
                "markerfacecolor": "0.6",
                "markeredgecolor": "0.6",
            },
        ),
        active=line(
            marker="o",
            markersize=9,
            markerfacecolor="none",
            markeredgecolor=ACTIVE_COLOR,
            markeredgewidth=1.4,
            linestyle="none",
            zorder=7.5,
        ),
        contacts=line(marker="x", color=CONTACT_COLOR, markersize=5, linestyle="none", zorder=8),
        clock=ax.set_title("", loc="right", **TEXT_STYLE),
    )
    ax.set_title(str(record.attrs.get("world_name") or world.name), loc="left", **TEXT_STYLE)
    return frames


class _GifWriter:
    """Frames drawn over a saved background, made palette images as they come, and saved by
    Pillow at the end.

    matplotlib's ``PillowWriter`` re-renders and re-lays-out the whole figure for every frame
    (about 90 ms a frame here, 21 s for a 120 s run); redrawing only the artists that change
    takes a tenth of that, and palette frames need a third of the memory of RGB ones.
    """

    def __init__(self, fps: int) -> None:
        self.fps = fps
        self._images: list[Image.Image] = []
        self._outfile = ""
        self._canvas: Any = None
        self._background: Any = None
        self._artists: list[Artist] = []
        self._palette: Image.Image | None = None

    def setup(self, frames: _Frames, outfile: str, dpi: float) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        self._outfile = outfile
        fig = frames.figure
        fig.set_dpi(dpi)
        self._canvas = FigureCanvasAgg(fig)
        self._artists = sorted(frames.artists(), key=lambda a: a.get_zorder())
        for artist in self._artists:
            artist.set_animated(True)  # left out of the background
        self._canvas.draw()
        self._background = self._canvas.copy_from_bbox(fig.bbox)
        # one palette for every frame (a palette per frame makes colours flicker), from the
        # background and the frame the layout was frozen at, the last, which has the most in it
        # (the background alone lacks the moving things; the last frame may hide the goal)
        background = self._snapshot()
        last = self._render(frames)
        both = Image.new("RGB", (background.width, 2 * background.height))
        both.paste(background, (0, 0))
        both.paste(last, (0, background.height))
        self._palette = both.quantize(256, method=Image.Quantize.MEDIANCUT)

    def _snapshot(self) -> Image.Image:
        canvas = self._canvas
        rgba = Image.frombuffer(
            "RGBA", canvas.get_width_height(), canvas.buffer_rgba(), "raw", "RGBA", 0, 1
        )
        return rgba.convert("RGB")

    def _render(self, frames: _Frames) -> Image.Image:
        self._canvas.restore_region(self._background)
        for artist in self._artists:
            frames.figure.draw_artist(artist)
        return self._snapshot()

    def grab(self, frames: _Frames) -> None:
        image = self._render(frames).quantize(palette=self._palette, dither=Image.Dither.NONE)
        self._images.append(image)

    def finish(self) -> None:
        first, *rest = self._images
        first.save(
            self._outfile,
            format="GIF",
            save_all=True,
            append_images=rest,
            duration=round(1000 / self.fps),
            loop=0,
        )

    def abandon(self) -> None:
        self._images.clear()


class _Mp4Writer:
    """matplotlib's ``FFMpegWriter``: every frame rendered in full and piped to ffmpeg."""

    def __init__(self, fps: int) -> None:
        from matplotlib import animation

        self._writer = animation.FFMpegWriter(fps=fps)

    def setup(self, frames: _Frames, outfile: str, dpi: float) -> None:
        self._writer.setup(frames.figure, outfile, dpi=dpi)

    def grab(self, frames: _Frames) -> None:
        self._writer.grab_frame()

    def finish(self) -> None:
        self._writer.finish()

    def abandon(self) -> None:
        # close the pipe and let ffmpeg end, so no process is left behind
        with contextlib.suppress(Exception):
            self._writer.finish()


def _movie_writer(path: Path, fps: int) -> _GifWriter | _Mp4Writer:
    from matplotlib import animation

    suffix = path.suffix.lower()
    if suffix == ".gif":
        return _GifWriter(fps)
    if suffix == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise HybridNavError(
                f"{path}: writing an MP4 needs ffmpeg, which is not installed; "
                f"ask for {path.with_suffix('.gif').name} instead"
            )
        return _Mp4Writer(fps)
    raise HybridNavError(
        f"{path}: cannot write an animation as {suffix or 'a file without a suffix'!r}; "
        "use .gif (or .mp4 with ffmpeg installed)"
    )


def animate_run(
    record: TrajectoryRecord,
    path: str | Path,
    *,
    world: World | None = None,
    fps: int = ANIMATION_FPS,
    speedup: float = ANIMATION_SPEEDUP,
    max_frames: int = ANIMATION_MAX_FRAMES,
    dpi: float = ANIMATION_DPI,
) -> Path:
    """Animate one run into a GIF (or an MP4 when ffmpeg is installed).

    Frames sample simulated time evenly from the first event to the last, ``1000 * speedup /
    fps`` ms apart (512 ms by default), fewer and further apart if that would exceed
    ``max_frames``.  Each frame shows the rooms and obstacles as they were then, the path so
    far, the robot with its heading, the moving obstacles, the active plan's checkpoints (the
    one being reached ringed in blue, ones already reached hollow, replanned ones as
    triangles), the contacts so far, and the time.

    The movie is written to a temporary file beside ``path`` and renamed into place, so a
    failed animation leaves nothing behind.

    Args:
        record: the run.
        path: the file to write, ending in ``.gif`` or ``.mp4``.
        world: the world of the run; by default rebuilt from the copy stored in ``record``.
        fps: frames per second of the movie.
        speedup: simulated seconds per second of movie (before ``max_frames`` applies).
        max_frames: the most frames to render.
        dpi: pixels per inch of the 6-inch-wide frames.

    Returns:
        ``path``.

    Raises:
        HybridNavError: an unsupported suffix, MP4 without ffmpeg, bad numbers, a record
            without events, or the file cannot be written.
    """
    path = Path(path)
    if isinstance(fps, bool) or not isinstance(fps, int) or fps <= 0:
        raise HybridNavError(f"animate_run: fps must be a positive integer, got {fps!r}")
    if isinstance(max_frames, bool) or not isinstance(max_frames, int) or max_frames <= 0:
        raise HybridNavError(
            f"animate_run: max_frames must be a positive integer, got {max_frames!r}"
        )
    if not (isinstance(speedup, int | float) and math.isfinite(speedup) and speedup > 0):
        raise HybridNavError(f"animate_run: speedup must be a positive number, got {speedup!r}")
    writer = _movie_writer(path, fps)
    track = _track(record)
    if track is None:
        raise HybridNavError(f"{record.path}: the run recorded no events; nothing to animate")
    world = record.world() if world is None else world
    frames = _animation_figure(record, world, track)
    times_ms = _frame_times_ms(track, 1000.0 * speedup / fps, max_frames)
    _write_movie_atomically(path, writer, frames, times_ms, dpi)
    return path


def _write_movie_atomically(
    path: Path, writer: _GifWriter | _Mp4Writer, frames: _Frames, times_ms: FloatArray, dpi: float
) -> None:
    with atomic_output(path, "animation") as tmp:
        frames.freeze_layout(float(times_ms[-1]), dpi)
        writer.setup(frames, str(tmp), dpi)
        try:
            for t_ms in times_ms:
                frames.update(float(t_ms))
                writer.grab(frames)
        except BaseException:
            writer.abandon()
            raise
        writer.finish()
