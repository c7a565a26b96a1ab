"""A robot facing a wall (or a corner) with its checkpoint behind it (issue 15).

This was the stall behind our navigation failures: the forward-only map commanded a hard
forward turn into the wall, the avoider answered backwards, and the fused command was about
zero.  With the mirror the EKM reverses toward a checkpoint close behind it (within
``mirror_max_distance_m`` in navigation) and turns to drive forward toward a farther one;
only two IR sensors look backwards, so the runs also check for contacts while reversing.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hybridnav.app.build import build_experiment
from hybridnav.runtime.rules import REACHED

# (start x, y, heading), goal, whether the map reverses toward it: the start 20 mm from the
# wall at x = 0.495 m facing it, the goal 70 mm (reverse) or 250 mm (turn) behind
FACING_WALL_NEAR = ((0.45, 0.10, 0.0), (0.38, 0.10), True)
FACING_WALL_FAR = ((0.45, 0.10, 0.0), (0.20, 0.10), False)
# 20 mm from the south-east corner of the west room, facing into it
FACING_CORNER = ((0.455, 0.045, -0.785), (0.25, 0.25), False)
HORIZON_MS = 30_720


def _run(compose_cfg: Callable[..., Any], model: Path, case: Any, seed: int) -> Any:
    (x, y, heading), (gx, gy), _ = case
    cfg = compose_cfg(
        "run",
        "reacher=ekm",
        f"model={model}",
        f"start=[{x},{y},{heading}]",
        f"goal_m=[{gx},{gy}]",
        f"seed={seed}",
    )
    exp = build_experiment(cfg)
    try:
        return exp.runtime.run(exp.world, np.random.default_rng(seed), HORIZON_MS)
    finally:
        exp.runtime.sim.close()


@pytest.mark.parametrize(
    "case", [FACING_WALL_NEAR, FACING_WALL_FAR, FACING_CORNER], ids=["wall-near", "wall", "corner"]
)
def test_a_checkpoint_behind_the_robot_at_a_wall_is_reached_without_contact(
    compose_cfg: Callable[..., Any], ci_model: Path, case: Any
) -> None:
    reverses = case[2]
    for seed in range(3):
        result = _run(compose_cfg, ci_model, case, seed)
        assert result.outcome == REACHED, (seed, result.outcome, result.final_pose)
        assert result.contacts == 0, seed
        events = result.events
        assert events is not None
        if reverses:  # the mirror drove it backwards (and it touched nothing then)
            assert (events.c_p.sum(axis=1) < 0).any(), seed
