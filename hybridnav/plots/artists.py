"""The artists a run figure (:mod:`hybridnav.plots.run`) and its animation
(:mod:`hybridnav.plots.animation`) draw alike, and the size of both figures.

The obstacles are drawn in the paper's style (black, known or not), not
:func:`~hybridnav.plots.world.draw_world`'s, which therefore draws only :func:`base_world`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.patches import Circle, Polygon

from hybridnav.plots.style import CLOSED_DURING_RUN_COLOR
from hybridnav.plots.world import door_line

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.lines import Line2D

    from hybridnav.world.model import Doorway, MovingObstacle, Obstacle, World

GID_MOVING_OBSTACLE = "moving-obstacle"


def base_world(world: World) -> World:
    """What :func:`draw_world` draws for us: walls, doorways, start and goal; the obstacles
    and checkpoints are drawn here, in the paper's style."""
    return replace(world, obstacles=(), moving_obstacles=(), checkpoints_m=np.zeros((0, 2)))


def obstacle_patch(obstacle: Obstacle, *, present: bool) -> Circle | Polygon:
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


def moving_path_patch(moving: MovingObstacle) -> Circle:
    """The circle a moving obstacle travels along, dotted."""
    path = moving.path
    circle = Circle(path.center_m, path.radius_m, fill=False, linestyle=":", edgecolor="0.45")
    circle.set(linewidth=0.8, zorder=2, gid=f"moving-path:{moving.name}")
    return circle


def mark_closed_doorway(ax: Axes, door: Doorway) -> Line2D:
    """A thick orange bar along a doorway that closed during the run."""
    line = door_line(door)
    (mark,) = ax.plot(
        line[:, 0],
        line[:, 1],
        color=CLOSED_DURING_RUN_COLOR,
        linewidth=3.0,
        solid_capstyle="butt",
        zorder=4,
        gid=f"closed-doorway:{door.name}",
    )
    return mark


def figure_size_in(world: World, width_in: float, legend_rows: int) -> tuple[float, float]:
    """A figure ``width_in`` wide whose height fits the world's aspect plus the decorations."""
    b = world.bounds
    aspect = (b.y_max_m - b.y_min_m) / (b.x_max_m - b.x_min_m)
    # margins for the y labels and the x labels, title and legend rows below (inches)
    axes_width_in = width_in - 0.75
    height_in = axes_width_in * aspect + 0.95 + 0.2 * legend_rows
    return width_in, height_in
