"""DoorwaysPlanner: a checkpoint at the centre of each doorway on the way to the goal."""

from __future__ import annotations

import numpy as np

from hybridnav.signals import Checkpoints, FloatArray, Pose
from hybridnav.world.model import World


class DoorwaysPlanner:
    """Open doorways ordered along the start-goal line, then the goal.

    Doorways less than ``alternative_m`` apart along that line are alternatives (two ways
    through one wall): of those it keeps the one that makes the route shortest.

    Args:
        alternative_m: doorways closer than this along the start-goal line are alternatives.
    """

    def __init__(self, alternative_m: float = 0.05) -> None:
        if alternative_m < 0:
            raise ValueError(f"alternative_m: must be >= 0, got {alternative_m}")
        self.alternative_m = alternative_m

    def plan(self, world: World, start: Pose, goal_xy_m: FloatArray) -> Checkpoints:
        """``(K, 2)`` [m]: one doorway centre per wall crossed, then the goal."""
        goal = np.asarray(goal_xy_m, dtype=np.float64)
        axis = goal - start.xy_m
        axis /= max(float(np.linalg.norm(axis)), 1e-12)
        centres = [d.center_m for d in world.known().doorways if d.is_open]
        centres.sort(key=lambda c: float((c - start.xy_m) @ axis))
        route: list[FloatArray] = []
        previous, i = start.xy_m, 0
        while i < len(centres):
            along = float((centres[i] - start.xy_m) @ axis)
            group = [
                c
                for c in centres[i:]
                if float((c - start.xy_m) @ axis) - along < self.alternative_m
            ]
            best = min(group, key=lambda c: np.linalg.norm(c - previous) + np.linalg.norm(goal - c))
            route.append(best)
            previous, i = best, i + len(group)
        return np.vstack([*route, goal]).astype(np.float64)
