"""Runtime outcomes beyond reaching: unreachable goals, stalled progress, contacts; fusion's ends."""

from __future__ import annotations

import numpy as np
import pytest

from hybridnav.control.avoid import NoAvoider
from hybridnav.control.classic import ClassicReacher
from hybridnav.control.fusion import WeightedFusion
from hybridnav.robot.spec import RobotSpec
from hybridnav.runtime.events import EventKind
from hybridnav.runtime.rules import (
    COLLIDED,
    PLAN_NO_PROGRESS,
    PLAN_START,
    PLAN_WORLD_CHANGE,
    UNREACHABLE,
    RuntimeSettings,
)
from hybridnav.runtime.scheduler import Runtime
from hybridnav.signals import Pose, WheelSpeeds
from hybridnav.sim.kinematic import KinematicBackend
from hybridnav.world.geometry import box_polygon
from hybridnav.world.model import Bounds, Obstacle, Wall, World, WorldChange


def arena(**parts: object) -> World:
    return World(
        name="arena",
        bounds=Bounds(0.0, 0.0, 1.0, 1.0),
        start=Pose(0.2, 0.5, 0.0),
        goal_m=np.array([0.8, 0.5]),
        **parts,  # type: ignore[arg-type]
    )


class ScriptedPlanner:
    """Returns the plans it is given, one per call (the last one repeats)."""

    def __init__(self, *plans: list[list[float]]) -> None:
        self.plans = [np.array(p, dtype=np.float64).reshape(-1, 2) for p in plans]
        self.calls: list[Pose] = []

    def plan(self, world: World, start: Pose, goal_xy_m: np.ndarray) -> np.ndarray:
        self.calls.append(start)
        return self.plans[min(len(self.calls) - 1, len(self.plans) - 1)]


def runtime(planner: object, settings: RuntimeSettings | None = None, beta: float = 1.0) -> Runtime:
    return Runtime(
        KinematicBackend(),
        planner,  # type: ignore[arg-type]
        ClassicReacher(),
        NoAvoider(),
        WeightedFusion(beta),
        RobotSpec(noise=False),
        settings,
    )


def test_an_empty_plan_stops_the_robot_and_ends_the_run_unreachable() -> None:
    result = runtime(ScriptedPlanner([])).run(arena(), np.random.default_rng(0), 20_480)
    assert result.outcome == UNREACHABLE
    assert result.duration_ms == 0
    assert result.path_length_m == 0.0
    assert result.events is not None
    assert np.all(result.events.c == 0.0)
    assert [p.reason for p in result.plans] == [PLAN_START]


def test_a_world_change_that_leaves_no_way_ends_unreachable_where_the_robot_is() -> None:
    planner = ScriptedPlanner([[0.8, 0.5]], [])
    world = arena(
        obstacles=(
            Obstacle(
                "lid", "circle", np.array([0.5, 0.9]), radius_m=0.05, known=True, present=False
            ),
        ),
        changes=(WorldChange(2048, "add", "lid"),),
    )
    result = runtime(planner).run(world, np.random.default_rng(0), 20_480)
    assert result.outcome == UNREACHABLE
    assert result.duration_ms == 2048
    assert [p.reason for p in result.plans] == [PLAN_START, PLAN_WORLD_CHANGE]
    assert result.path_length_m > 0.05  # it had started moving
    assert result.events is not None
    np.testing.assert_array_equal(result.events.c[-1], [0.0, 0.0])


def test_a_change_the_planner_cannot_know_of_does_not_replan() -> None:
    world = arena(
        obstacles=(
            Obstacle("ghost", "circle", np.array([0.5, 0.9]), radius_m=0.05, present=False),
        ),
        changes=(WorldChange(2048, "add", "ghost"),),
    )
    planner = ScriptedPlanner([[0.8, 0.5]])
    result = runtime(planner).run(world, np.random.default_rng(0), 8192)
    assert len(result.plans) == 1


def test_no_progress_asks_for_a_new_plan_from_the_current_pose() -> None:
    # a wall between the robot and its only checkpoint: it pushes against it and stalls
    wall = Wall(box_polygon(np.array([0.5, 0.5]), np.array([0.02, 0.9])))
    planner = ScriptedPlanner([[0.8, 0.5]])
    settings = RuntimeSettings(no_progress_ms=8192, progress_m=0.01)
    result = runtime(planner, settings).run(arena(walls=(wall,)), np.random.default_rng(0), 40_960)
    reasons = [p.reason for p in result.plans]
    assert reasons[0] == PLAN_START
    assert PLAN_NO_PROGRESS in reasons
    # the replans come from where the robot got stuck, not from the start
    assert all(abs(pose.x_m - 0.5) < 0.05 for pose in planner.calls[1:])
    times = [p.t_ms for p in result.plans[1:]]
    assert min(np.diff([0, *times])) >= 8192
    assert result.replans == len(result.plans) - 1


def test_steady_progress_never_replans() -> None:
    settings = RuntimeSettings(no_progress_ms=4096)
    result = runtime(ScriptedPlanner([[0.8, 0.5]]), settings).run(
        arena(), np.random.default_rng(0), 30_720
    )
    assert result.outcome == "reached"
    assert len(result.plans) == 1


def test_stop_on_contact_ends_the_run_collided() -> None:
    wall = Wall(box_polygon(np.array([0.5, 0.5]), np.array([0.02, 0.9])))
    settings = RuntimeSettings(stop_on_contact=True)
    result = runtime(ScriptedPlanner([[0.8, 0.5]]), settings).run(
        arena(walls=(wall,)), np.random.default_rng(0), 40_960
    )
    assert result.outcome == COLLIDED
    assert result.contacts == 1
    assert result.events is not None
    assert result.events.contact[-1]
    assert result.duration_ms < 10_000


@pytest.mark.parametrize("beta", [0.0, 1.0])
def test_fusion_ends_give_one_module_alone(beta: float) -> None:
    c_p, c_o = WheelSpeeds(0.1, 0.05), WheelSpeeds(-0.2, 0.3)
    c = WeightedFusion(beta).fuse(c_p, c_o)
    assert c == (c_p if beta == 1.0 else c_o)


def test_fusion_in_the_runtime_uses_beta_on_every_emission() -> None:
    class ConstantAvoider:
        def command(self, u_o: np.ndarray) -> WheelSpeeds:
            return WheelSpeeds(0.04, -0.04)

    rt = Runtime(
        KinematicBackend(), ScriptedPlanner([[0.8, 0.5]]), ClassicReacher(), ConstantAvoider(),
        WeightedFusion(0.7), RobotSpec(noise=False),
    )  # fmt: skip
    result = rt.run(arena(), np.random.default_rng(0), 4096)
    ev = result.events
    assert ev is not None
    np.testing.assert_allclose(ev.c, 0.7 * ev.c_p + 0.3 * ev.c_o)
    assert np.any(ev.event == EventKind.AVOID)
