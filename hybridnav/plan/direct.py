"""DirectPlanner: the goal alone, the "decapitated" architecture without a planner (§2.1)."""

from __future__ import annotations

import numpy as np

from hybridnav.plugins import planners
from hybridnav.signals import Checkpoints, FloatArray, Pose
from hybridnav.world.model import World


@planners.register("direct")
class DirectPlanner:
    """The goal as the only checkpoint: reactive control alone must find the way (§2.1).

    Low, Leow & Ang (2002, §2.1) contrast their hybrid architecture with a "decapitated" one
    whose deliberative module is removed: target reaching heads straight for the goal and
    only obstacle avoidance keeps the robot off the walls.  This planner is that baseline.
    """

    def plan(self, world: World, start: Pose, goal_xy_m: FloatArray) -> Checkpoints:
        """``(1, 2)``: ``goal_xy_m`` [m], whatever the world and the start."""
        del world, start
        return np.asarray(goal_xy_m, dtype=np.float64).reshape(1, 2).copy()
