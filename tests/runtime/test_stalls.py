"""Navigation that does not stall: stall detection, recovery, the sensed map in a run (issue 16).

The reacher here is a stand-in that can only drive forward on a wide arc, as the forward-only
map did: facing a wall with its checkpoint behind, it drives into the wall, obstacle avoidance
pushes back, and the fused command is about zero.  That is the stall; what the runtime does
about it is the recovery slot's.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hybridnav.app.build import build_experiment
from hybridnav.runtime.events import EventKind
from hybridnav.runtime.rules import REACHED
from hybridnav.signals import SensoryInput, WheelSpeeds
from hybridnav.world.geometry import point_segment_distance

HORIZON_MS = 30_720


class ForwardOnly:
    """Drives forward only, slower near the checkpoint, on arcs no tighter than the axle."""

    def command(self, u_p: SensoryInput) -> WheelSpeeds:
        speed = min(0.06, 0.5 * u_p.d_m)
        turn = 0.3 * speed * float(np.clip(u_p.alpha_rad, -1.0, 1.0))
        return WheelSpeeds(speed - turn, speed + turn)


def _run(
    compose_cfg: Callable[..., Any], *overrides: str, seed: int = 0, stand_in: bool = True
) -> Any:
    exp = build_experiment(compose_cfg("run", *overrides))
    if stand_in:
        exp.runtime.reacher = ForwardOnly()
    try:
        return exp.runtime.run(exp.world, np.random.default_rng(seed), HORIZON_MS)
    finally:
        exp.runtime.sim.close()


FACING_WALL = ("start=[0.45,0.20,0.0]", "goal_m=[0.25,0.20]")  # 20 mm from the wall at x = 0.495


def test_facing_a_wall_with_the_checkpoint_behind_stalls_without_recovery(compose_cfg) -> None:
    result = _run(compose_cfg, *FACING_WALL, "recovery=none")
    assert result.outcome != REACHED
    assert result.stalls >= 1
    assert result.recoveries == ()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_facing_a_wall_with_the_checkpoint_behind_recovers(compose_cfg, seed: int) -> None:
    result = _run(compose_cfg, *FACING_WALL, "recovery=escalating", seed=seed)
    assert result.outcome == REACHED
    assert result.contacts == 0
    assert result.recoveries[0].behaviour == "turn"
    events = result.events
    rows = np.flatnonzero(events.event == EventKind.RECOVERY)
    assert len(rows) == len(result.recoveries)  # each recovery is an event of the trajectory
    assert list(events.t_ms[rows]) == [r.t_ms for r in result.recoveries]


def test_a_stall_at_an_unforeseen_trap_marks_it_and_the_replan_goes_round(compose_cfg) -> None:
    # the U-trap sits across the line between the two doorways, open toward the robot
    world = build_experiment(compose_cfg("run", "world=three_rooms_u_trap")).world
    # the middle of the trap's inner back face, which the robot's IR saw when it stalled in
    # the trap (not always its ends or sides: the sensed map knows only what was seen)
    trap = np.array([[0.79, 0.18, 0.79, 0.25]])

    def gap_m(checkpoints: Any, start: Any) -> float:
        points = np.vstack([start, checkpoints])
        legs = itertools.pairwise(points)
        samples = np.concatenate([np.linspace(a, b, 50) for a, b in legs])
        return float(point_segment_distance(samples, trap).min())

    recovered = 0
    for seed in range(4):
        result = _run(
            compose_cfg, "world=three_rooms_u_trap", "reacher=classic", seed=seed, stand_in=False
        )
        first = result.plans[0]
        assert gap_m(first.checkpoints_m, world.start.xy_m) < 0.025  # as told: through the trap
        for plan in result.plans[1:]:
            if plan.reason != "recovery":
                continue
            recovered += 1  # with what was sensed: clear of it
            stall_xy = result.events.pose[np.searchsorted(result.events.t_ms, plan.t_ms), :2]
            assert gap_m(plan.checkpoints_m, stall_xy) >= 0.025, (seed, plan.checkpoints_m)
    assert recovered >= 2


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_doorway_found_closed_is_marked_and_routed_around(
    compose_cfg, ci_model: Path, seed: int
) -> None:
    exp = build_experiment(
        compose_cfg("run", "experiment=fig9_changed_environment", f"model={ci_model}")
    )
    told_nothing = replace(
        exp.world, changes=tuple(replace(c, announced=False) for c in exp.world.changes)
    )
    try:
        result = exp.runtime.run(told_nothing, np.random.default_rng(seed), 61_440)
    finally:
        exp.runtime.sim.close()
    assert result.outcome == REACHED
    sensed = [p for p in result.plans if p.reason == "sensed"]
    assert len(sensed) == 1
    through = sensed[0].checkpoints_m
    at_wall = through[np.abs(through[:, 0] - 1.0) < 0.1]
    assert len(at_wall)
    assert np.all(at_wall[:, 1] > 0.3)
