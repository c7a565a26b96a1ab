"""Timed world changes: a solid never appears on the robot (issue 14), on every backend.

A change that adds a solid (a doorway closing, an obstacle appearing) waits while the solid
would lie within ``runtime.change_clearance_m`` of the robot's body, is tried again at every
obstacle-avoidance tick and applied once the robot is clear; the delay is recorded.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from hybridnav.app.build import build_experiment
from hybridnav.errors import HybridNavError
from hybridnav.robot.spec import RobotSpec
from hybridnav.runtime.events import EventKind
from hybridnav.runtime.metrics import run_metrics
from hybridnav.runtime.rules import (
    PLAN_WORLD_CHANGE,
    REACHED,
    AppliedChange,
    RunRules,
    RuntimeSettings,
    added_solid_near,
)
from hybridnav.signals import Pose
from hybridnav.world.geometry import (
    box_polygon,
    point_in_polygon,
    point_segment_distance,
    polygon_edges,
)
from hybridnav.world.model import Bounds, Doorway, Obstacle, World, WorldChange

ROBOT = RobotSpec(noise=False)
R = ROBOT.radius_m
SIMS = ["kinematic", pytest.param("pybullet", marks=pytest.mark.bullet)]


def door_gap_m(xy_m: np.ndarray, door: Doorway) -> np.ndarray:
    """The gap between the robot's body at each ``xy_m`` ``(E, 2)`` and the doorway's solid
    (negative: overlapping; a centre inside the solid counts as -radius)."""
    gap = point_segment_distance(xy_m, polygon_edges(door.polygon_m)).min(axis=1) - R
    return np.where(point_in_polygon(xy_m, door.polygon_m), -R, gap)


# -- the rule, on its own ----------------------------------------------------------------------


def room(**parts: Any) -> World:
    door = Doorway(
        "door", box_polygon(np.array([0.5, 0.5]), np.array([0.01, 0.12])),
        np.array([0.5, 0.5]), 0.12,
    )  # fmt: skip
    return World(
        name="room",
        bounds=Bounds(0.0, 0.0, 1.0, 1.0),
        start=Pose(0.2, 0.5, 0.0),
        goal_m=np.array([0.8, 0.5]),
        doorways=(door,),
        **parts,
    )


class Planner:
    def plan(self, world: World, start: Pose, goal_xy_m: np.ndarray) -> np.ndarray:
        return np.asarray(goal_xy_m, dtype=np.float64).reshape(1, 2)


def rules(world: World, **settings: Any) -> RunRules:
    return RunRules(Planner(), ROBOT, RuntimeSettings(**settings), world, np.random.default_rng(0))


def test_only_a_solid_added_near_the_body_is_in_the_way() -> None:
    disc = Obstacle("disc", "circle", np.array([0.3, 0.3]), radius_m=0.05, present=False)
    box = Obstacle(
        "box", "polygon", np.array([0.7, 0.3]),
        polygon_m=box_polygon(np.array([0.7, 0.3]), np.array([0.1, 0.1])), present=False,
    )  # fmt: skip
    world = room(obstacles=(disc, box))
    close, reach = WorldChange(0, "close", "door"), R + 0.005
    assert added_solid_near(world, close, np.array([0.5, 0.5]), reach)  # the centre inside it
    face_x = 0.495  # the doorway's west face
    assert added_solid_near(world, close, np.array([face_x - R - 0.004, 0.5]), reach)  # 4 mm
    assert not added_solid_near(world, close, np.array([face_x - R - 0.006, 0.5]), reach)
    assert not added_solid_near(world.apply(close), close, np.array([0.5, 0.5]), reach)
    assert not added_solid_near(world, WorldChange(0, "open", "door"), np.array([0.5, 0.5]), 1.0)
    assert added_solid_near(world, WorldChange(0, "add", "disc"), np.array([0.3, 0.37]), reach)
    assert not added_solid_near(world, WorldChange(0, "add", "disc"), np.array([0.3, 0.39]), reach)
    assert added_solid_near(world, WorldChange(0, "add", "box"), np.array([0.7, 0.37]), reach)
    assert not added_solid_near(world, WorldChange(0, "add", "box"), np.array([0.7, 0.39]), reach)
    assert not added_solid_near(world, WorldChange(0, "remove", "box"), np.array([0.7, 0.3]), 1.0)


def test_a_closing_waits_for_the_robot_and_is_retried_at_the_next_avoidance_tick() -> None:
    world = room(changes=(WorldChange(200, "close", "door"),))
    run = rules(world)
    assert run.next_change_ms() == 200
    in_door = Pose(0.5, 0.5, 0.0)
    assert run.take_changes(in_door, 200) == ([], False)
    assert run.world.doorway("door").is_open
    assert run.next_change_ms() == 256  # the avoidance ticks fall on multiples of 128 ms
    assert run.take_changes(in_door, 256) == ([], False)
    assert run.next_change_ms() == 384
    clear = Pose(0.505 + R + 0.006, 0.5, 0.0)  # 6 mm east of the doorway's solid
    applied, replan = run.take_changes(clear, 384)
    assert applied == [WorldChange(200, "close", "door")]
    assert replan  # a doorway: the planner knows it
    assert not run.world.doorway("door").is_open
    assert run.changes == [AppliedChange(200, "close", "door", 384)]
    assert run.changes[0].delay_ms == 184
    assert run.next_change_ms() is None


def test_a_removal_applies_at_once_and_a_later_change_replaces_one_that_waits() -> None:
    disc = Obstacle("disc", "circle", np.array([0.5, 0.5]), radius_m=0.05, known=True)
    changes = (
        WorldChange(128, "close", "door"),
        WorldChange(128, "remove", "disc"),
        WorldChange(512, "open", "door"),
    )
    run = rules(room(obstacles=(disc,), changes=changes))
    in_door = Pose(0.5, 0.5, 0.0)  # (inside the disc too: a removal never waits)
    applied, replan = run.take_changes(in_door, 128)
    assert applied == [changes[1]]
    assert replan
    assert run.waiting == [changes[0]]
    run.take_changes(in_door, 256)
    run.take_changes(in_door, 384)
    # the doorway reopens before the robot ever left it: it never closed
    applied, _ = run.take_changes(in_door, 512)
    assert applied == [changes[2]]
    assert run.waiting == []
    assert run.world.doorway("door").is_open
    assert [c.change for c in run.changes] == [changes[1], changes[2]]
    assert [c.delay_ms for c in run.changes] == [0, 0]


def test_the_clearance_margin_is_a_checked_setting() -> None:
    with pytest.raises(HybridNavError, match=r"runtime\.change_clearance_m"):
        RuntimeSettings(change_clearance_m=-0.001).check(8)
    far = Pose(0.495 - R - 0.004, 0.5, 0.0)  # 4 mm from the doorway's solid
    waits = rules(room(changes=(WorldChange(0, "close", "door"),)))
    assert waits.take_changes(far, 0) == ([], False)
    at_once = rules(room(changes=(WorldChange(0, "close", "door"),)), change_clearance_m=0.002)
    assert at_once.take_changes(far, 0)[0] == [WorldChange(0, "close", "door")]


# -- a doorway closes while the robot stands in it: Fig. 9's world, every backend -------------


@pytest.mark.parametrize("sim", SIMS)
def test_a_doorway_closing_on_the_robot_waits_until_it_is_clear(
    compose_cfg: Callable[..., Any], sim: str
) -> None:
    """Fig. 9's lower doorway closes at the moment the robot's centre is in it: the closing
    waits until the robot is through, the delay is recorded, and the robot reaches the goal.
    Before, the kinematic robot stayed in the closed doorway until the horizon, and the
    pybullet one was overlapped by the doorway's solid until the solver threw it out."""
    if sim == "pybullet":
        pytest.importorskip("pybullet")
    cfg = compose_cfg("run", "experiment=fig9_changed_environment", "reacher=classic",
                      f"sim={sim}")  # fmt: skip
    exp = build_experiment(cfg)
    sim_backend, settings = exp.runtime.sim, exp.runtime.settings
    world = exp.world
    lower = world.doorway("lower")
    try:
        # when the robot is in the lower doorway (its centre inside the doorway's polygon)
        free = exp.runtime.run(replace(world, changes=()), np.random.default_rng(0), 30_720)
        assert free.events is not None
        in_door = point_in_polygon(free.events.pose[:, :2], lower.polygon_m)
        assert in_door.any(), "the robot never crossed the lower doorway"
        t_close = int(free.events.t_ms[np.flatnonzero(in_door)[0]])
        closing = replace(world, changes=(WorldChange(t_close, "close", "lower"),))
        result = exp.runtime.run(closing, np.random.default_rng(0), 61_440)
        assert result.outcome == REACHED
        assert result.contacts == 0  # the doorway never closed on it (before: the one contact)
        (change,) = result.changes
        assert (change.t_ms, change.action, change.target) == (t_close, "close", "lower")
        assert change.applied_t_ms > t_close
        assert change.applied_t_ms % settings.avoid_period_ms == 0  # at an avoidance tick
        assert change.delay_ms == change.applied_t_ms - t_close
        assert not sim_backend.world.doorway("lower").is_open  # type: ignore[attr-defined]
        # the body never overlaps the closed doorway: clear by the margin when it closes,
        # and never in it after (pybullet's contacts keep their own 0.1 mm slack)
        ev = result.events
        assert ev is not None
        closed = ev.t_ms >= change.applied_t_ms
        gaps = door_gap_m(ev.pose[closed, :2], lower)
        assert gaps[0] >= settings.change_clearance_m
        assert gaps.min() >= (-1e-9 if sim == "kinematic" else -2e-4)
        # the planner heard of it when it happened, and the run's metrics record it
        assert [p.t_ms for p in result.plans if p.reason == PLAN_WORLD_CHANGE] == [
            change.applied_t_ms
        ]
        world_rows = ev.t_ms[ev.event == EventKind.WORLD]
        assert world_rows[0] == t_close
        assert world_rows[-1] == change.applied_t_ms
        metrics = run_metrics(result, closing, R, ev.t_ms, ev.pose[:, :2])
        assert metrics.changes == result.changes
        assert metrics.min_clearance_m >= 0.0
    finally:
        sim_backend.close()


def test_a_doorway_closing_before_the_robot_comes_is_on_time(compose_cfg: Any) -> None:
    """Fig. 9 as shipped: the robot is still in the west room at 8.192 s, so nothing waits."""
    exp = build_experiment(
        compose_cfg("run", "experiment=fig9_changed_environment", "reacher=classic")
    )
    result = exp.runtime.run(exp.world, np.random.default_rng(0), 61_440)
    assert result.outcome == REACHED
    assert result.changes == (AppliedChange(8192, "close", "lower", 8192),)
