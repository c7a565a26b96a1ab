"""Checks every backend makes: the robot must begin clear; time moves in whole substeps."""

from __future__ import annotations

import numpy as np

from hybridnav.errors import HybridNavError
from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import Pose
from hybridnav.world.geometry import SolidGeometry, clearance, inside_solid, solid_geometry
from hybridnav.world.model import World

_TOL_M = 1e-9


def check_start(
    world: World, robot: RobotSpec, start: Pose, geometry: SolidGeometry | None = None
) -> None:
    """Raise HybridNavError naming the world file if the body at ``start`` overlaps a solid.

    Moving obstacles count where they are at t = 0.  ``geometry``: the world's
    :func:`solid_geometry`, if the caller has it already.
    """
    g = solid_geometry(world) if geometry is None else geometry
    xy = np.array([start.x_m, start.y_m])
    clear = float(clearance(xy, g)[0])
    for m in world.moving_obstacles:
        centre = m.path.position_m(0.0)
        clear = min(clear, float(np.hypot(*(xy - centre))) - m.radius_m)
    b = world.bounds
    # a centre inside a thick wall (or outside the bounds) can be far from every edge
    inside = inside_solid(xy, g, np.array([b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m]))[0]
    if inside or clear < robot.radius_m - _TOL_M:
        raise HybridNavError(
            f"{world.source}: start: the robot (radius {robot.radius_m} m) at "
            f"({start.x_m}, {start.y_m}) overlaps a wall or obstacle (clearance {clear:.4f} m)"
        )


def check_duration(duration_ms: int, substep_ms: int) -> None:
    """Raise HybridNavError unless ``duration_ms`` is a positive multiple of ``substep_ms``."""
    if duration_ms < 0 or duration_ms % substep_ms:
        raise HybridNavError(
            f"sim: advance by {duration_ms} ms is not a positive multiple of "
            f"sim.substep_ms={substep_ms}"
        )
