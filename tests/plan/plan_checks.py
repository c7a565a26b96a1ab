"""What the planners' own tests share beyond the contract: where a path crosses the walls.

The contract's checks (a valid plan, the three rooms with doorways closed) are
:mod:`hybridnav.plan.contract`'s.
"""

from __future__ import annotations

import itertools

import numpy as np

from hybridnav.plan.contract import ROBOT_RADIUS_M as RADIUS_M
from hybridnav.plan.contract import check_plan as assert_valid_plan
from hybridnav.plan.contract import three_rooms
from hybridnav.signals import FloatArray

__all__ = ["LOWER_GAP", "RADIUS_M", "UPPER_GAP", "WEST_GAP", "assert_valid_plan", "crossings_y",
           "three_rooms", "within"]  # fmt: skip

WEST_GAP, LOWER_GAP, UPPER_GAP = (0.29, 0.41), (0.07, 0.19), (0.33, 0.45)


def crossings_y(start_xy: FloatArray, plan: FloatArray, x_m: float) -> list[float]:
    """Where the path start -> checkpoints crosses the vertical line x = ``x_m``."""
    legs = np.vstack([start_xy, plan])
    ys = []
    for a, c in itertools.pairwise(legs):
        if (a[0] - x_m) * (c[0] - x_m) <= 0.0 and a[0] != c[0]:
            ys.append(float(a[1] + (x_m - a[0]) / (c[0] - a[0]) * (c[1] - a[1])))
    return ys


def within(ys: list[float], gap: tuple[float, float]) -> bool:
    return bool(ys) and all(gap[0] < y < gap[1] for y in ys)
