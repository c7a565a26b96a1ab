"""A robot facing a wall (or a corner) with its checkpoint behind it (issue 15).

This was the stall behind our navigation failures: the forward-only map commanded a hard
forward turn into the wall, the avoider answered backwards, and the fused command was about
zero.  With the mirror the EKM reverses toward the checkpoint; only two IR sensors look
backwards, so the runs also count the contacts made while reversing.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hybridnav.app.build import build_experiment
from hybridnav.runtime.rules import REACHED

# (start x, y, heading), goal: the start 20 mm from the wall at x = 0.495 m, facing it
FACING_WALL = ((0.45, 0.10, 0.0), (0.20, 0.10))
# 20 mm from the south-east corner of the west room, facing into it
FACING_CORNER = ((0.455, 0.045, -0.785), (0.25, 0.25))
HORIZON_MS = 30_720


def _run(compose_cfg: Callable[..., Any], model: Path, case: Any, seed: int) -> Any:
    (x, y, heading), (gx, gy) = case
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


@pytest.mark.parametrize("case", [FACING_WALL, FACING_CORNER], ids=["wall", "corner"])
def test_a_checkpoint_behind_the_robot_at_a_wall_is_reached_without_contact(
    compose_cfg: Callable[..., Any], ci_model: Path, case: Any
) -> None:
    for seed in range(3):
        result = _run(compose_cfg, ci_model, case, seed)
        assert result.outcome == REACHED, (seed, result.outcome, result.final_pose)
        assert result.contacts == 0, seed
        events = result.events
        assert events is not None
        # the map drove it backwards for a while (the mirror), and no contact was made then
        reversing = events.c_p.sum(axis=1) < 0
        assert reversing.any(), seed
        assert not events.contact[reversing].any(), seed
