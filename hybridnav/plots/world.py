"""Draw a world to scale: walls, doorways, obstacles, the start pose, checkpoints and the goal.

* :func:`draw_world`, :func:`draw_checkpoints`: onto an axes (the gym renderer's frames too).
* :func:`save_world_figure`: a world on its own, as ``hnav worlds show`` draws it.
* :func:`save_plan_figure`: the known world with a plan's checkpoints.

Both figures are written through :func:`hybridnav.plots.style.write_figure`.  Only the CLI, the
gym renderer and the plotting commands import this module, so matplotlib stays out of a plain
``import hybridnav``.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, FancyArrowPatch, Polygon, Rectangle

from hybridnav.plots.style import (
    CLOSED_DOOR_COLOR,
    PNG_DPI,
    ROBOT_COLOR,
    UNKNOWN_EDGE_COLOR,
    WALL_COLOR,
    write_figure,
)
from hybridnav.world.geometry import polygon_edges

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes

    from hybridnav.signals import FloatArray, Pose
    from hybridnav.world.model import Doorway, MovingObstacle, Obstacle, World

# a Khepera; drawn at true size so the figure shows how tight the doorways are
ROBOT_RADIUS_M = 0.025
WORLD_FIGURE_DPI = 150  # what `hnav worlds show` has always written


def door_line(door: Doorway) -> np.ndarray:
    """The doorway's centre line ``(2, 2)``: through its centre, along its longest edge."""
    edges = polygon_edges(door.polygon_m)
    vectors = edges[:, 2:] - edges[:, :2]
    along = vectors[np.argmax(np.linalg.norm(vectors, axis=1))]
    half = along / np.linalg.norm(along) * door.width_m / 2.0
    return np.array([door.center_m - half, door.center_m + half])


def _obstacle_patch(obstacle: Obstacle) -> Circle | Polygon:
    if obstacle.shape == "circle":
        return Circle(tuple(obstacle.center_m), obstacle.radius_m)
    return Polygon(obstacle.polygon_m, closed=True)


def _style(patch: Circle | Polygon, *, known: bool, present: bool = True) -> None:
    """Known solids are plain black; unknown ones hatched with a red edge; absent ones outlined."""
    if not present:
        patch.set(facecolor="none", edgecolor="black", linestyle=":", linewidth=1.0)
    elif known:
        patch.set(facecolor="black", edgecolor="black", linewidth=0.5)
    else:
        patch.set(facecolor="white", edgecolor=UNKNOWN_EDGE_COLOR, hatch="////", linewidth=1.0)


def _draw_moving(ax: Axes, moving: MovingObstacle) -> None:
    path = moving.path
    ax.add_patch(
        Circle(path.center_m, path.radius_m, fill=False, linestyle=":", edgecolor="0.4", zorder=2)
    )
    disc = Circle(tuple(path.position_m(0.0)), moving.radius_m, zorder=3)
    _style(disc, known=moving.known)
    ax.add_patch(disc)
    # an arrow half a lap ahead of the disc, tangent to the path, in the direction of travel
    sign = 1.0 if path.anticlockwise else -1.0
    angle = path.phase_rad + np.pi
    centre = np.asarray(path.center_m)
    middle = centre + path.radius_m * np.array([np.cos(angle), np.sin(angle)])
    tangent = sign * np.array([-np.sin(angle), np.cos(angle)]) * path.radius_m * 0.25
    ax.add_patch(
        FancyArrowPatch(
            tuple(middle - tangent),
            tuple(middle + tangent),
            arrowstyle="-|>",
            mutation_scale=10,
            color="0.4",
            zorder=2,
        )
    )


def draw_doorway(ax: Axes, door: Doorway) -> list[Artist]:
    """A doorway as :func:`draw_world` draws it: a dashed line when open, filled when closed.

    Returns:
        The artists added.
    """
    if door.is_open:
        line = door_line(door)
        return list(
            ax.plot(line[:, 0], line[:, 1], linestyle="--", linewidth=0.8, color=WALL_COLOR)
        )
    patch = Polygon(door.polygon_m, closed=True)
    patch.set(facecolor=CLOSED_DOOR_COLOR, edgecolor=WALL_COLOR, linewidth=0.5)
    ax.add_patch(patch)
    return [patch]


def draw_world(ax: Axes, world: World, *, show_unknown: bool = True) -> Axes:
    """Draw ``world`` at t = 0 onto ``ax``, to scale, with axis limits at its bounds.

    Args:
        ax: the axes to draw on.
        world: the world.
        show_unknown: also draw the obstacles the planner is not told about.

    Returns:
        ``ax``, for chaining.
    """
    b = world.bounds
    width_m, height_m = b.x_max_m - b.x_min_m, b.y_max_m - b.y_min_m
    # not clipped, so the frame is as thick outside the limits as inside
    frame = Rectangle((b.x_min_m, b.y_min_m), width_m, height_m, fill=False, linewidth=3.0)
    frame.set(edgecolor="black", clip_on=False, zorder=4)
    ax.add_patch(frame)
    for wall in world.walls:
        ax.add_patch(Polygon(wall.polygon_m, closed=True, facecolor=WALL_COLOR, edgecolor="none"))
    for door in world.doorways:
        draw_doorway(ax, door)
    for obstacle in world.obstacles:
        if obstacle.known or show_unknown:
            shape = _obstacle_patch(obstacle)
            _style(shape, known=obstacle.known, present=obstacle.present)
            ax.add_patch(shape)
    for moving in world.moving_obstacles:
        if moving.known or show_unknown:
            _draw_moving(ax, moving)

    start = world.start
    ax.add_patch(
        Circle(
            (start.x_m, start.y_m),
            ROBOT_RADIUS_M,
            facecolor="white",
            edgecolor=ROBOT_COLOR,
            zorder=5,
        )
    )
    tip = start.xy_m + ROBOT_RADIUS_M * np.array(
        [np.cos(start.heading_rad), np.sin(start.heading_rad)]
    )
    ax.plot([start.x_m, tip[0]], [start.y_m, tip[1]], color=ROBOT_COLOR, linewidth=1.5, zorder=6)
    if len(world.checkpoints_m):
        points = world.checkpoints_m
        ax.plot(points[:, 0], points[:, 1], "o", markersize=3, color="tab:green", zorder=5)
    ax.plot(
        world.goal_m[0],
        world.goal_m[1],
        "*",
        markersize=12,
        color="gold",
        markeredgecolor="black",
        zorder=6,
    )

    ax.set_aspect("equal")
    ax.set_xlim(b.x_min_m, b.x_max_m)
    ax.set_ylim(b.y_min_m, b.y_max_m)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    return ax


def draw_checkpoints(ax: Axes, start_xy_m: FloatArray, checkpoints_m: FloatArray) -> None:
    """The plan as dots joined by dashed lines from the start (the paper's black dots)."""
    points = np.vstack([np.asarray(start_xy_m).reshape(1, 2), checkpoints_m.reshape(-1, 2)])
    ax.plot(points[:, 0], points[:, 1], linestyle="--", linewidth=0.8, color="0.2", zorder=5)
    ax.plot(checkpoints_m[:, 0], checkpoints_m[:, 1], "o", markersize=4, color="black", zorder=6)
    for i, (x, y) in enumerate(checkpoints_m[:-1]):
        ax.annotate(f"{i + 1}", (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)


def _world_figure(world: World) -> tuple[Figure, Axes]:
    """A bare figure whose axes fit ``world`` to scale: 8 in along its longer side, at least
    3 in x 2.5 in, plus room for the title."""
    width_m = world.bounds.x_max_m - world.bounds.x_min_m
    height_m = world.bounds.y_max_m - world.bounds.y_min_m
    scale_in_per_m = 8.0 / max(width_m, height_m)
    fig = Figure(
        figsize=(max(width_m * scale_in_per_m, 3.0), max(height_m * scale_in_per_m, 2.5) + 0.6)
    )
    return fig, fig.add_subplot()


def save_world_figure(world: World, out: Path) -> Path:
    """Draw ``world`` to scale, titled with its name, and write it atomically to ``out``.

    Args:
        world: the world, drawn at t = 0 with every obstacle (known or not).
        out: the image to write, ending in ``.png``, ``.pdf`` or ``.svg`` (150 dpi).

    Returns:
        ``out``.

    Raises:
        HybridNavError: an unsupported suffix, or the file cannot be written (naming it; a
            file already there is left as it was).
    """
    fig, ax = _world_figure(world)
    draw_world(ax, world)
    ax.set_title(world.name)
    fig.tight_layout()
    return write_figure(fig, out, dpi=WORLD_FIGURE_DPI)


def save_plan_figure(
    world: World, start: Pose, checkpoints_m: FloatArray, path: str | Path
) -> Path:
    """Draw the world with a plan's checkpoints and write it atomically to ``path``.

    Args:
        world: the world the plan was made in.
        start: the pose the plan starts from (drawn as the robot).
        checkpoints_m: the plan ``(K, 2)`` [m], the goal last; empty if the goal is unreachable.
        path: the image to write, ending in ``.png``, ``.pdf`` or ``.svg`` (200 dpi).

    Returns:
        ``path``.

    Raises:
        HybridNavError: an unsupported suffix, or the file cannot be written (naming it).
    """
    fig, ax = _world_figure(world)
    draw_world(ax, replace(world, start=start, checkpoints_m=np.zeros((0, 2))))
    if len(checkpoints_m):
        draw_checkpoints(ax, start.xy_m, checkpoints_m)
        ax.set_title(f"{world.name}: {len(checkpoints_m)} checkpoint(s)")
    else:
        ax.set_title(f"{world.name}: goal unreachable")
    fig.tight_layout()
    return write_figure(fig, path, dpi=PNG_DPI)
