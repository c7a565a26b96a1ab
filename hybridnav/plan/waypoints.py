"""WaypointsPlanner: the world file's fixed checkpoints, then the goal."""

from __future__ import annotations

import numpy as np

from hybridnav.plugins import planners
from hybridnav.signals import Checkpoints, FloatArray, Pose
from hybridnav.world.model import World


@planners.register("waypoints")
class WaypointsPlanner:
    """Replays ``checkpoints_m`` from the world file and ends at the goal.

    A baseline that plans nothing: it does not look at obstacles or doorways, so after a
    change (a doorway closing) it returns the same checkpoints.
    """

    def plan(self, world: World, start: Pose, goal_xy_m: FloatArray) -> Checkpoints:
        """``(K + 1, 2)``: the world's checkpoints, then ``goal_xy_m`` [m]."""
        del start
        fixed = world.checkpoints_m.reshape(-1, 2)
        return np.vstack([fixed, np.asarray(goal_xy_m, dtype=np.float64).reshape(1, 2)])
