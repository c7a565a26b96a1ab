"""One RGB frame of an environment: the world now, the plan ahead and the robot.

matplotlib loads only when a frame is first drawn (``render_mode="rgb_array"``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import numpy.typing as npt

from hybridnav.signals import Checkpoints, Pose
from hybridnav.world.model import World

FRAME_WIDTH_IN = 6.0
FRAME_DPI = 80


def draw_frame(
    world: World, pose: Pose, checkpoints_ahead_m: Checkpoints, robot_radius_m: float
) -> npt.NDArray[np.uint8]:
    """``(H, W, 3)`` uint8: ``world`` as it is now, the robot at ``pose`` and the plan ahead.

    Args:
        world: the world after the changes so far (doorways, obstacles).
        pose: the robot's pose.
        checkpoints_ahead_m: ``(K, 2)`` [m], the active checkpoint first, the goal last.
        robot_radius_m: the body radius, for the title.
    """
    # a bare Figure on the Agg canvas: no pyplot state, safe in any thread or headless
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from hybridnav.plots.world import draw_checkpoints, draw_world

    b = world.bounds
    aspect = (b.y_max_m - b.y_min_m) / (b.x_max_m - b.x_min_m)
    fig = Figure(figsize=(FRAME_WIDTH_IN, max(FRAME_WIDTH_IN * aspect, 1.5) + 0.6), dpi=FRAME_DPI)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    # the world drawn with the robot as its start and no fixed checkpoints: the plan shows them
    draw_world(ax, replace(world, start=pose, checkpoints_m=np.zeros((0, 2))))
    if len(checkpoints_ahead_m):
        draw_checkpoints(ax, pose.xy_m, checkpoints_ahead_m)
    ax.set_title(f"{world.name}: robot r = {1000 * robot_radius_m:.0f} mm", fontsize=9)
    fig.tight_layout()
    # matplotlib leaves the Agg canvas's methods unannotated
    canvas.draw()  # type: ignore[no-untyped-call]
    rgba = np.asarray(canvas.buffer_rgba())  # type: ignore[no-untyped-call]
    return rgba[..., :3].copy()
