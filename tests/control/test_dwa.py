"""DynamicWindow: the DWA baseline, driven closed loop on the robot's own noise-free model.

Each tick the planner sees the goal and the obstacle points in its body frame and its wheel
speeds, and its command is held for 128 ms through :func:`motor_step` and
:func:`drive_step` at the simulator's 8 ms substeps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from hybridnav.control.dwa import DwaSettings, DynamicWindow
from hybridnav.errors import HybridNavError
from hybridnav.robot.kinematics import drive_step
from hybridnav.robot.motors import MOTOR_MODELS, motor_step
from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import WheelSpeeds

PERIOD_S, SUBSTEP_S = 0.128, 0.008
ROBOT = RobotSpec(noise=False)
C_STAR = ROBOT.max_wheel_speed_mps
KEEP_M = ROBOT.radius_m + DwaSettings().safety_margin_m
NO_POINTS = np.zeros((0, 2))


@dataclass
class Run:
    error_mm: float  # final distance to the goal
    reached_tick: int | None  # first tick after which the robot rests within 0.1 mm
    min_distance_m: float  # closest the body's centre came to any obstacle point
    final_speed_mps: float
    commands: list[WheelSpeeds]
    wheels_mps: list[tuple[float, float]]  # the wheel speeds each command was chosen at
    x_m: float


def hold(
    robot: RobotSpec, pose: list[float], wheels: list[float], command: WheelSpeeds
) -> list[tuple[float, float]]:
    """Hold ``command`` for one period; ``pose`` and ``wheels`` are updated in place."""
    model = MOTOR_MODELS[robot.motor_model]
    visited = []
    for _ in range(round(PERIOD_S / SUBSTEP_S)):
        left, mean_left = motor_step(
            wheels[0],
            command.left_mps,
            SUBSTEP_S,
            model,
            robot.motor_time_constant_s,
            robot.max_accel_mps2,
        )
        right, mean_right = motor_step(
            wheels[1],
            command.right_mps,
            SUBSTEP_S,
            model,
            robot.motor_time_constant_s,
            robot.max_accel_mps2,
        )
        wheels[:] = [left, right]
        pose[:] = drive_step(*pose, mean_left, mean_right, SUBSTEP_S, robot.wheel_base_m)
        visited.append((pose[0], pose[1]))
    return visited


def to_body(pose: list[float], points: np.ndarray) -> np.ndarray:
    c, s = math.cos(pose[2]), math.sin(pose[2])
    rel = np.reshape(points, (-1, 2)) - (pose[0], pose[1])
    return np.stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]], axis=1)


def drive(
    goal: tuple[float, float],
    obstacles_m: np.ndarray = NO_POINTS,
    ticks: int = 80,
    robot: RobotSpec = ROBOT,
) -> Run:
    planner = DynamicWindow(robot)
    pose, wheels = [0.0, 0.0, 0.0], [0.0, 0.0]
    min_distance, reached, commands, speeds = math.inf, None, [], []
    for tick in range(ticks):
        speeds.append((wheels[0], wheels[1]))
        command = planner.command(
            to_body(pose, np.array(goal))[0], to_body(pose, obstacles_m), wheels
        )
        commands.append(command)
        for x, y in hold(robot, pose, wheels, command):
            if len(obstacles_m):
                gaps = np.hypot(obstacles_m[:, 0] - x, obstacles_m[:, 1] - y)
                min_distance = min(min_distance, float(gaps.min()))
        error = math.hypot(goal[0] - pose[0], goal[1] - pose[1])
        settled = error < 1e-4 and max(map(abs, wheels)) < 1e-4
        if not settled:
            reached = None
        elif reached is None:
            reached = tick + 1
    return Run(
        1000.0 * error, reached, min_distance, max(map(abs, wheels)), commands, speeds, pose[0]
    )


def wall(x_m: float, y0_m: float, y1_m: float) -> np.ndarray:
    ys = np.arange(y0_m, y1_m + 1e-9, 0.005)
    return np.stack([np.full(len(ys), x_m), ys], axis=1)


@pytest.mark.parametrize(
    ("goal", "max_ticks"),
    [((0.3, 0.0), 30), ((-0.3, 0.0), 34), ((0.0, 0.3), 38), ((0.0, -0.3), 38)],
    ids=["ahead", "behind", "left", "right"],
)
def test_a_goal_is_reached_and_the_robot_rests_on_it(
    goal: tuple[float, float], max_ticks: int
) -> None:
    # measured: 0.003-0.013 mm rest error, settled (within 0.1 mm, wheels < 0.1 mm/s) after
    # 26 (ahead), 29 (behind), 35 (sides) ticks; 0.3 m at c* alone takes 15 ticks
    run = drive(goal)
    assert run.error_mm <= 0.05
    assert run.final_speed_mps < 1e-4
    assert run.reached_tick is not None
    assert run.reached_tick <= max_ticks


@pytest.mark.parametrize("goal", [(0.01, 0.0), (0.0, 0.01), (0.1, 0.05)])
def test_near_and_oblique_goals_are_reached_too(goal: tuple[float, float]) -> None:
    run = drive(goal, ticks=60)
    assert run.error_mm <= 0.05
    assert run.reached_tick is not None


def test_the_accel_motor_model_is_planned_with_its_own_window() -> None:
    robot = RobotSpec(noise=False, motor_model="accel")
    run = drive((0.3, 0.1), robot=robot)
    assert run.error_mm <= 0.05
    assert run.reached_tick is not None
    # each command within reach of the wheels in one period, as the window says
    reach = robot.max_accel_mps2 * PERIOD_S
    for command, (left, right) in zip(run.commands, run.wheels_mps, strict=True):
        assert abs(command.left_mps - left) <= reach + 1e-12
        assert abs(command.right_mps - right) <= reach + 1e-12


def test_the_rest_pose_is_where_the_simulated_robot_stops() -> None:
    planner = DynamicWindow(ROBOT)
    for command, wheels in (((0.16, 0.05), (0.0, 0.0)), ((-0.1, 0.12), (0.14, 0.02))):
        pose, speeds = [0.0, 0.0, 0.0], list(wheels)
        hold(ROBOT, pose, speeds, WheelSpeeds(*command))
        for _ in range(40):  # 5 s of commanded zero: the lag's e^-25
            hold(ROBOT, pose, speeds, WheelSpeeds(0.0, 0.0))
        predicted = planner.rest_pose(command, wheels)
        assert predicted[:2] == pytest.approx(pose[:2], abs=1e-8)
        assert predicted[2] == pytest.approx(pose[2], abs=1e-8)


def test_a_wall_across_the_way_is_driven_around_without_touching_it() -> None:
    # the wall blocks the straight line (its end 3 cm left of it) and the robot must pass
    # its end; measured: 0.007 mm rest error, settled after 31 ticks, centre >= 28.3 mm
    # from every point (radius 25 mm + margin 3 mm)
    obstacles = wall(0.15, -0.1, 0.03)
    run = drive((0.3, 0.0), obstacles, ticks=120)
    assert run.min_distance_m >= ROBOT.radius_m
    assert run.min_distance_m >= KEEP_M - 1e-6  # the safety margin held too
    assert run.error_mm <= 0.05
    assert run.reached_tick is not None


def test_a_goal_behind_a_wall_it_faces_stops_it_short_of_the_wall() -> None:
    # DWA is a local planner: a wall squarely across the way with the goal behind it is a
    # local minimum (Fox et al. 1997 leave it to a global planner's checkpoints).  What it
    # must do is stop as close as is safe, facing the goal, and not touch the wall.
    obstacles = wall(0.06, -0.1, 0.1)
    run = drive((0.2, 0.0), obstacles, ticks=60)
    assert run.min_distance_m >= KEEP_M - 1e-6
    assert run.final_speed_mps < 1e-4
    assert 0.06 - run.x_m == pytest.approx(KEEP_M, abs=0.002)  # as near as it may go


def test_when_every_candidate_collides_it_backs_away_within_c_star() -> None:
    planner = DynamicWindow(ROBOT)
    # driving at c* into points 1 mm inside the safety margin, all around it
    angles = np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False)
    ring = (KEEP_M - 0.001) * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    ahead = np.array([[KEEP_M + 0.004, 0.0], [KEEP_M + 0.004, 0.01], [KEEP_M + 0.004, -0.01]])
    for obstacles, wheels in ((ring, (C_STAR, C_STAR)), (ahead, (C_STAR, C_STAR))):
        command = planner.command((0.3, 0.0), obstacles, wheels)
        values = (command.left_mps, command.right_mps)
        assert all(math.isfinite(v) and abs(v) <= C_STAR for v in values)
        assert command.left_mps + command.right_mps < 0.0  # braking hard, backing away
    # a point on the robot itself: still a finite command
    command = planner.command((0.3, 0.0), np.zeros((1, 2)), (0.0, 0.0))
    assert abs(command.left_mps) <= C_STAR
    assert abs(command.right_mps) <= C_STAR


def test_commands_stay_within_c_star_whatever_it_is_told() -> None:
    planner = DynamicWindow(ROBOT)
    rng = np.random.default_rng(7)
    for _ in range(200):
        goal = rng.uniform(-0.5, 0.5, 2) * rng.choice([1.0, 0.05])
        obstacles = rng.uniform(-0.08, 0.08, (int(rng.integers(0, 9)), 2))
        wheels = rng.uniform(-C_STAR, C_STAR, 2)
        command = planner.command(goal, obstacles, wheels)
        for value in (command.left_mps, command.right_mps):
            assert math.isfinite(value)
            assert -C_STAR <= value <= C_STAR


def test_commands_are_rounded_to_the_motor_resolution() -> None:
    robot = RobotSpec(noise=False, command_resolution_mps=0.008)
    command = DynamicWindow(robot).command((0.02, 0.005), NO_POINTS, (0.03, 0.01))
    for value in (command.left_mps, command.right_mps):
        assert value / 0.008 == pytest.approx(round(value / 0.008), abs=1e-9)


def test_the_planner_is_pure() -> None:
    planner = DynamicWindow(ROBOT)
    obstacles = wall(0.07, -0.03, 0.03)
    first = planner.command((0.2, 0.05), obstacles, (0.05, 0.08))
    planner.command((-0.3, 0.1), NO_POINTS, (0.1, -0.1))
    assert planner.command((0.2, 0.05), obstacles, (0.05, 0.08)) == first


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("period_s", 0.0),
        ("horizon_s", 0.05),
        ("samples_per_wheel", 1),
        ("samples_per_wheel", 4.5),
        ("predict_substep_s", 0.5),
        ("safety_margin_m", -0.001),
        ("heading_weight", math.nan),
        ("refine_samples", 2),
        ("clearance_cap_m", 0.0),
    ],
)
def test_bad_settings_name_the_field(field: str, value: float) -> None:
    with pytest.raises(HybridNavError, match=f"dwa.{field}"):
        DwaSettings(**{field: value})


def test_settings_from_a_mapping_reject_unknown_keys() -> None:
    assert DwaSettings.from_mapping({"horizon_s": 1.5}).horizon_s == 1.5
    with pytest.raises(HybridNavError, match=r"dwa\.horizon: unknown key.*horizon_s"):
        DwaSettings.from_mapping({"horizon": 1.5})
