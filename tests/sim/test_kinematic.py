"""KinematicBackend against closed forms: motors, drive, collisions and IR by hand geometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybridnav.errors import HybridNavError
from hybridnav.robot.ir import ir_reading
from hybridnav.robot.kinematics import drive_step
from hybridnav.robot.motors import ACCEL, LAG, motor_step, shape_command
from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import STOP, Observation, Pose, WheelSpeeds, wrap_angle
from hybridnav.sim.kinematic import KinematicBackend
from hybridnav.world.files import load_world, resolve_world
from hybridnav.world.geometry import box_polygon, clearance, inside_solid, solid_geometry
from hybridnav.world.model import (
    Bounds,
    CircularPath,
    Doorway,
    MovingObstacle,
    Obstacle,
    Wall,
    World,
    WorldChange,
)

ENGINES = ("numba", "numpy")
TAU = 0.2
L = 0.052
R = 0.025
C_STAR = 0.16
RANGE = 0.05
MAX = 1023.0
FRONT_X = math.sqrt(0.025**2 - 0.0075**2)
"""Where sensors 2 and 3 (at y = +-7.5 mm, pointing ahead) leave the 25 mm body disc [m]."""
REAR_X = -math.sqrt(0.025**2 - 0.009**2)
"""Where sensors 6 and 7 (at (-26, +-9) mm, pointing back) leave the body disc [m]."""
QUIET = RobotSpec(noise=False)


def open_world(*, walls: tuple[Wall, ...] = (), **parts: object) -> World:
    """A 20 m x 20 m arena around the origin, empty unless given walls or obstacles."""
    return World(
        name="open",
        bounds=Bounds(-10.0, -10.0, 10.0, 10.0),
        start=Pose(0.0, 0.0, 0.0),
        goal_m=np.array([5.0, 0.0]),
        walls=walls,
        **parts,  # type: ignore[arg-type]
    )


def start(
    world: World,
    robot: RobotSpec = QUIET,
    pose: Pose | None = None,
    engine: str = "numba",
    seed: int = 0,
    **kwargs: object,
) -> tuple[KinematicBackend, Observation]:
    sim = KinematicBackend(engine=engine, **kwargs)  # type: ignore[arg-type]
    obs = sim.reset(world, robot, pose or world.start, np.random.default_rng(seed))
    return sim, obs


def lag_distance(v: float, t_s: float, tau: float = TAU) -> float:
    """Integral of a first-order lag from rest to target ``v`` over ``t_s``."""
    return v * (t_s - tau * (1.0 - math.exp(-t_s / tau)))


def front_wall(face_x: float, reflectance: float = 1.0) -> Wall:
    """A 0.1 m thick wall whose west face is the line x = ``face_x``, |y| <= 0.3."""
    return Wall(box_polygon(np.array([face_x + 0.05, 0.0]), np.array([0.1, 0.6])), reflectance)


def expected_reading(distance_m: float, reflectance: float = 1.0) -> float:
    return MAX * (1.0 - distance_m / RANGE) * reflectance if distance_m < RANGE else 0.0


def diagonal_distance(gap_m: float, sensor: int) -> float:
    """Distance along sensor 1's or 4's 45-degree ray to a wall ``gap_m`` ahead of the front
    rays' start (robot at the origin facing +x), solved by hand: where the ray leaves the disc."""
    px, py = (0.021, 0.0185) if sensor == 1 else (0.021, -0.0185)
    dx, dy = math.sqrt(0.5), math.sqrt(0.5) * (1.0 if sensor == 1 else -1.0)
    b = px * dx + py * dy
    t_exit = -b + math.sqrt(b * b - (px * px + py * py - R * R))
    ox = px + t_exit * dx
    return (FRONT_X + gap_m - ox) / dx


# -- motion --------------------------------------------------------------------------------------


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize(("v", "duration_ms", "steps"), [(0.1, 1024, 1), (0.16, 2048, 16)])
def test_equal_speeds_go_straight_by_the_lagged_integral(
    engine: str, v: float, duration_ms: int, steps: int
) -> None:
    sim, _ = start(open_world(), engine=engine)
    for _ in range(steps):
        obs = sim.advance(duration_ms // steps, WheelSpeeds(v, v))
    expected = lag_distance(v, duration_ms / 1000.0)
    assert obs.pose.x_m == pytest.approx(expected, rel=1e-9)
    assert abs(obs.pose.y_m) < 1e-15
    assert obs.pose.heading_rad == 0.0
    assert obs.wheels.left_mps == pytest.approx(v * (1 - math.exp(-duration_ms / 1000 / TAU)))


@pytest.mark.parametrize("engine", ENGINES)
def test_straight_along_any_heading(engine: str) -> None:
    heading = 2.5
    sim, _ = start(open_world(), pose=Pose(0.1, -0.2, heading), engine=engine)
    obs = sim.advance(1024, WheelSpeeds(-0.12, -0.12))
    d = lag_distance(-0.12, 1.024)
    assert obs.pose.x_m == pytest.approx(0.1 + d * math.cos(heading), rel=1e-9)
    assert obs.pose.y_m == pytest.approx(-0.2 + d * math.sin(heading), rel=1e-9)
    assert obs.pose.heading_rad == pytest.approx(heading, abs=1e-12)


@pytest.mark.parametrize("engine", ENGINES)
def test_opposite_speeds_spin_in_place(engine: str) -> None:
    sim, _ = start(open_world(), pose=Pose(0.3, 0.4, -1.0), engine=engine)
    v = 0.1
    obs = sim.advance(512, WheelSpeeds(-v, v))
    assert abs(obs.pose.x_m - 0.3) < 1e-12
    assert abs(obs.pose.y_m - 0.4) < 1e-12
    turned = 2.0 * lag_distance(v, 0.512) / L
    assert wrap_angle(obs.pose.heading_rad - (-1.0 + turned)) == pytest.approx(0.0, abs=1e-9)
    # and on for a few turns, the other way: the heading stays wrapped
    for _ in range(10):
        obs = sim.advance(1024, WheelSpeeds(v, -v))
        assert -math.pi <= obs.pose.heading_rad < math.pi
        assert math.hypot(obs.pose.x_m - 0.3, obs.pose.y_m - 0.4) < 1e-12


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize(("v_l", "v_r"), [(0.05, 0.1), (0.12, -0.04), (-0.1, -0.03)])
def test_unequal_speeds_trace_a_circle(engine: str, v_l: float, v_r: float) -> None:
    sim, _ = start(open_world(), engine=engine)
    command = WheelSpeeds(v_l, v_r)
    obs = sim.advance(3072, command)  # let the lag settle
    radius = (L / 2.0) * (v_r + v_l) / (v_r - v_l)
    p = obs.pose
    centre = np.array(
        [p.x_m - radius * math.sin(p.heading_rad), p.y_m + radius * math.cos(p.heading_rad)]
    )
    # both wheels lag alike, so the curvature was constant from the start: centre (0, radius)
    np.testing.assert_allclose(centre, [0.0, radius], atol=1e-6)
    positions = []
    for _ in range(100):
        positions.append(sim.advance(128, command).pose.xy_m)
    distances = np.linalg.norm(np.array(positions) - centre, axis=1)
    np.testing.assert_allclose(distances, abs(radius), atol=1e-6)
    # it went round: the positions spread over the circle
    assert np.ptp(np.array(positions)[:, 0]) > abs(radius)


@pytest.mark.parametrize("engine", ENGINES)
def test_lag_reaches_one_minus_one_over_e_after_tau(engine: str) -> None:
    sim, _ = start(open_world(), engine=engine)
    assert TAU * 1000 % sim.substep_ms == 0
    obs = sim.advance(int(TAU * 1000), WheelSpeeds(0.1, -0.05))
    assert obs.wheels.left_mps == pytest.approx(0.1 * (1 - 1 / math.e), abs=1e-9)
    assert obs.wheels.right_mps == pytest.approx(-0.05 * (1 - 1 / math.e), abs=1e-9)
    # from there, one more tau covers (1 - 1/e) of the remaining gap
    obs = sim.advance(int(TAU * 1000), STOP)
    assert obs.wheels.left_mps == pytest.approx(0.1 * (1 - 1 / math.e) / math.e, abs=1e-9)


@pytest.mark.parametrize("engine", ENGINES)
def test_accel_model_ramps_at_max_accel(engine: str) -> None:
    a = 0.8
    robot = RobotSpec(noise=False, motor_model="accel", max_accel_mps2=a)
    sim, _ = start(open_world(), robot=robot, engine=engine)
    v_l, v_r = 0.1, -0.06
    for k in range(1, 31):
        t = k * sim.substep_ms / 1000.0
        obs = sim.advance(sim.substep_ms, WheelSpeeds(v_l, v_r))
        assert obs.wheels.left_mps == pytest.approx(min(a * t, v_l), abs=1e-12)
        assert obs.wheels.right_mps == pytest.approx(-min(a * t, -v_r), abs=1e-12)


@pytest.mark.parametrize("engine", ENGINES)
def test_accel_model_distance_is_the_ramp_integral(engine: str) -> None:
    a, v = 0.8, 0.1
    robot = RobotSpec(noise=False, motor_model="accel", max_accel_mps2=a)
    sim, _ = start(open_world(), robot=robot, engine=engine)
    t = 0.0
    for duration in (40, 64, 120, 1000):  # 0.125 s to reach v falls inside a substep
        obs = sim.advance(duration, WheelSpeeds(v, v))
        t += duration / 1000.0
        ramp = v / a
        expected = 0.5 * a * t * t if t < ramp else 0.5 * v * ramp + v * (t - ramp)
        assert obs.pose.x_m == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("engine", ENGINES)
def test_commands_saturate_at_c_star(engine: str) -> None:
    robot = RobotSpec(noise=False, motor_model="accel")
    sim, _ = start(open_world(), robot=robot, engine=engine)
    obs = sim.advance(1024, WheelSpeeds(0.5, -3.0))
    assert obs.wheels == WheelSpeeds(C_STAR, -C_STAR)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize(
    ("command", "expected"),
    [
        ((0.0123, -0.0501), (0.016, -0.048)),
        ((0.5, 0.0039), (0.16, 0.0)),
        ((-0.0045, 0.101), (-0.008, 0.104)),
    ],
)
def test_commands_round_to_the_resolution(
    engine: str, command: tuple[float, float], expected: tuple[float, float]
) -> None:
    robot = RobotSpec(noise=False, motor_model="accel", command_resolution_mps=0.008)
    sim, _ = start(open_world(), robot=robot, engine=engine)
    obs = sim.advance(1024, WheelSpeeds(*command))
    np.testing.assert_allclose(obs.wheels.as_array(), expected, atol=1e-12)
    shaped = [shape_command(c, C_STAR, 0.008) for c in command]
    np.testing.assert_allclose(obs.wheels.as_array(), shaped, atol=1e-15)


@pytest.mark.parametrize("engine", ENGINES)
def test_rounding_never_exceeds_c_star(engine: str) -> None:
    robot = RobotSpec(
        noise=False, motor_model="accel", max_wheel_speed_mps=0.15, command_resolution_mps=0.008
    )
    sim, _ = start(open_world(), robot=robot, engine=engine)
    obs = sim.advance(1024, WheelSpeeds(1.0, -0.15))
    np.testing.assert_allclose(obs.wheels.as_array(), [0.144, -0.144], rtol=1e-12)


def test_motor_noise_is_relative_and_seeded() -> None:
    robot = RobotSpec(motor_model="accel", motor_noise_rel=0.02, ir_noise_rel=0.0)
    speeds = []
    for seed in range(40):
        sim, _ = start(open_world(), robot=robot, seed=seed)
        speeds.append(sim.advance(512, WheelSpeeds(0.1, 0.1)).wheels.as_array())
    ratio = np.array(speeds) / 0.1
    assert np.std(ratio) == pytest.approx(0.02, rel=0.35)
    assert np.ptp(ratio) > 0.0
    sim, _ = start(open_world(), robot=robot, seed=3)
    assert np.array_equal(sim.advance(512, WheelSpeeds(0.1, 0.1)).wheels.as_array(), speeds[3])


# -- collisions ------------------------------------------------------------------------------------


def random_walk(
    world: World, pose: Pose, n: int, seed: int, **kwargs: object
) -> tuple[np.ndarray, np.ndarray, int]:
    """``n`` uniform commands in [-c*, c*], each held 128 ms: (times, poses, contacts)."""
    sim, obs = start(world, robot=RobotSpec(), pose=pose, seed=seed, **kwargs)
    commands = np.random.default_rng(seed + 1000).uniform(-C_STAR, C_STAR, (n, 2))
    times, poses, contacts = [obs.t_ms], [obs.pose.as_array()], 0
    for c in commands:
        obs = sim.advance(128, WheelSpeeds(c[0], c[1]))
        times.append(obs.t_ms)
        poses.append(obs.pose.as_array())
        contacts += obs.contact
    return np.array(times), np.array(poses), contacts


def assert_clear(world: World, poses: np.ndarray) -> None:
    g = solid_geometry(world)
    b = world.bounds
    assert clearance(poses[:, :2], g).min() >= R - 1e-6
    assert not inside_solid(poses[:, :2], g, (b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m)).any()
    assert np.all((poses[:, 2] >= -math.pi) & (poses[:, 2] < math.pi))


@pytest.mark.parametrize("contact", ["slide", "stop"])
def test_random_commands_never_enter_a_wall(contact: str) -> None:
    world = load_world(resolve_world("three_rooms"))
    # from the west doorway, so the walk explores two rooms and the doorway's edges
    _, poses, contacts = random_walk(world, Pose(0.5, 0.35, 0.3), 10_000, seed=1, contact=contact)
    assert_clear(world, poses)
    assert contacts > 0
    assert poses[:, 0].min() < 0.45
    assert poses[:, 0].max() > 0.55


def test_random_commands_never_enter_the_moving_obstacle() -> None:
    world = load_world(resolve_world("three_rooms_moving_obstacle"))
    # from the centre of the rover's circle, where it keeps passing
    times, poses, contacts = random_walk(world, Pose(0.75, 0.25, 0.0), 10_000, seed=2)
    assert_clear(world, poses)
    assert contacts > 0
    (rover,) = world.moving_obstacles
    gap = np.linalg.norm(poses[:, :2] - rover.path.position_m(times), axis=1) - rover.radius_m
    assert gap.min() >= R - 1e-6
    assert (gap < R + 1e-3).sum() > 10  # the rover did reach the robot


def test_numba_and_numpy_engines_agree() -> None:
    world = load_world(resolve_world("three_rooms_moving_obstacle"))
    robot = RobotSpec()  # noise on
    commands = np.random.default_rng(7).uniform(-C_STAR, C_STAR, (300, 2))
    runs = {}
    for engine in ENGINES:
        sim, obs = start(world, robot=robot, pose=Pose(0.75, 0.25, 0.0), engine=engine, seed=5)
        rows, contacts = [], []
        for c in [None, *commands]:
            if c is not None:
                obs = sim.advance(128, WheelSpeeds(c[0], c[1]))
            rows.append(np.concatenate([obs.pose.as_array(), obs.wheels.as_array(), obs.ir]))
            contacts.append(obs.contact)
        runs[engine] = (np.array(rows), np.array(contacts))
    (a, contact_a), (b, contact_b) = runs["numba"], runs["numpy"]
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)
    assert np.array_equal(contact_a, contact_b)
    assert contact_a.any()
    assert (a[:, 5:] > 0).any()


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("contact", ["slide", "stop"])
def test_driving_into_a_wall_stops_at_the_surface(engine: str, contact: str) -> None:
    world = open_world(walls=(front_wall(0.3),))
    sim, _ = start(world, engine=engine, contact=contact)
    obs = sim.advance(4096, WheelSpeeds(0.16, 0.16))
    assert obs.contact
    # it halts at the last clear substep: at most one substep's move short of the surface
    assert 0.3 - R - C_STAR * sim.substep_ms / 1000 <= obs.pose.x_m <= 0.3 - R + 1e-9
    assert sim.advance(1024, WheelSpeeds(-0.1, -0.1)).pose.x_m < obs.pose.x_m - 0.01


@pytest.mark.parametrize("engine", ENGINES)
def test_slide_keeps_the_tangential_move_and_stop_drops_it(engine: str) -> None:
    world = open_world(walls=(front_wall(0.3),))
    heading = math.radians(30)
    pose = Pose(0.3 - R - 0.001, 0.0, heading)
    slide, _ = start(world, pose=pose, engine=engine, contact="slide")
    stop, _ = start(world, pose=pose, engine=engine, contact="stop")
    a = slide.advance(1024, WheelSpeeds(0.1, 0.1))
    b = stop.advance(1024, WheelSpeeds(0.1, 0.1))
    assert a.contact
    assert b.contact
    # sliding keeps the whole move along the wall's face
    assert a.pose.y_m == pytest.approx(lag_distance(0.1, 1.024) * math.sin(heading), rel=1e-9)
    # stopping drops every move that would touch: it never left its heading's line
    assert b.pose.y_m == pytest.approx((b.pose.x_m - pose.x_m) * math.tan(heading), rel=1e-9)
    assert b.pose.y_m < 0.001
    assert a.pose.x_m <= 0.3 - R + 1e-9


@pytest.mark.parametrize("engine", ENGINES)
def test_start_overlapping_a_wall_raises(engine: str) -> None:
    world = open_world(walls=(front_wall(0.3),))
    for x in (0.3 - R + 0.001, 0.35):
        with pytest.raises(HybridNavError, match="overlaps"):
            start(world, pose=Pose(x, 0.0, 0.0), engine=engine)
    disc = Obstacle("disc", "circle", np.array([0.0, 0.0]), radius_m=0.03)
    with pytest.raises(HybridNavError, match="overlaps"):
        start(open_world(obstacles=(disc,)), pose=Pose(0.05, 0.0, 0.0), engine=engine)
    with pytest.raises(HybridNavError, match="overlaps"):
        start(open_world(), pose=Pose(-10.0 + R / 2, 0.0, 0.0), engine=engine)


# -- IR --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("gap", [0.0012, 0.002, 0.01, 0.025, 0.049])
def test_ir_wall_ahead(engine: str, gap: float) -> None:
    face = 0.3
    world = open_world(walls=(front_wall(face),))
    _, obs = start(world, pose=Pose(face - FRONT_X - gap, 0.0, 0.0), engine=engine)
    expected = np.zeros(8)
    expected[[2, 3]] = MAX * (1.0 - gap / RANGE)
    expected[1] = expected_reading(diagonal_distance(gap, 1))
    expected[4] = expected_reading(diagonal_distance(gap, 4))
    np.testing.assert_allclose(obs.ir, expected, rtol=1e-9, atol=1e-9)
    if gap < 0.03:
        assert expected[1] > 0.0  # the diagonal sensors see it too


@pytest.mark.parametrize("engine", ENGINES)
def test_ir_nothing_in_range_reads_zero(engine: str) -> None:
    face = 0.3
    world = open_world(walls=(front_wall(face),))
    for gap in (0.0501, 0.1, 1.0):
        _, obs = start(world, pose=Pose(face - FRONT_X - gap, 0.0, 0.0), engine=engine)
        assert not obs.ir.any()
    _, obs = start(open_world(), engine=engine)
    assert not obs.ir.any()


@pytest.mark.parametrize("engine", ENGINES)
def test_ir_half_reflectance_halves_the_reading(engine: str) -> None:
    face, gap = 0.3, 0.015
    pose = Pose(face - FRONT_X - gap, 0.0, 0.0)
    _, full = start(open_world(walls=(front_wall(face),)), pose=pose, engine=engine)
    _, half = start(open_world(walls=(front_wall(face, 0.5),)), pose=pose, engine=engine)
    assert half.ir[2] == pytest.approx(0.5 * MAX * (1.0 - gap / RANGE), rel=1e-9)
    np.testing.assert_allclose(half.ir, 0.5 * full.ir, rtol=1e-12)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("heading", [0.0, math.pi / 2, -2.0])
def test_ir_disc_straight_ahead(engine: str, heading: float) -> None:
    rho, ahead = 0.03, 0.085
    robot_xy = np.array([0.2, -0.1])
    centre = robot_xy + ahead * np.array([math.cos(heading), math.sin(heading)])
    disc = Obstacle("disc", "circle", centre, radius_m=rho, ir_reflectance=0.8)
    world = open_world(obstacles=(disc,))
    _, obs = start(world, pose=Pose(*robot_xy, heading), engine=engine)
    # sensors 2 and 3 run parallel to the line of centres, 7.5 mm to either side
    distance = ahead - math.sqrt(rho**2 - 0.0075**2) - FRONT_X
    assert obs.ir[2] == pytest.approx(expected_reading(distance, 0.8), rel=1e-9)
    assert obs.ir[3] == pytest.approx(obs.ir[2], rel=1e-9)
    assert not obs.ir[[0, 5, 6, 7]].any()


@pytest.mark.parametrize("engine", ENGINES)
def test_ir_moving_disc_straight_ahead(engine: str) -> None:
    rho, ahead = 0.025, 0.07
    # at t = 0 the rover sits at phase 0 of its path: (0.5 + ahead, 0)
    path = CircularPath(center_m=(0.5, 0.0), radius_m=ahead, angular_speed_rad_s=0.5)
    rover = MovingObstacle("rover", rho, path)
    world = open_world(moving_obstacles=(rover,))
    _, obs = start(world, pose=Pose(0.5, 0.0, 0.0), engine=engine)
    distance = ahead - math.sqrt(rho**2 - 0.0075**2) - FRONT_X
    np.testing.assert_allclose(obs.ir[[2, 3]], expected_reading(distance), rtol=1e-9)


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("gap", [0.003, 0.02, 0.04])
def test_ir_rear_sensors_see_a_wall_behind(engine: str, gap: float) -> None:
    back = -0.3
    wall = Wall(box_polygon(np.array([back - 0.05, 0.0]), np.array([0.1, 0.6])))
    world = open_world(walls=(wall,))
    _, obs = start(world, pose=Pose(back - REAR_X + gap, 0.0, 0.0), engine=engine)
    np.testing.assert_allclose(obs.ir[[6, 7]], MAX * (1.0 - gap / RANGE), rtol=1e-9)
    assert not obs.ir[:6].any()


@pytest.mark.parametrize("engine", ENGINES)
def test_ir_relative_noise_stays_within_one_percent(engine: str) -> None:
    face, gap = 0.3, 0.01
    robot = RobotSpec(ir_noise_rel=0.01)
    world = open_world(walls=(front_wall(face),))
    sim, obs = start(world, robot=robot, pose=Pose(face - FRONT_X - gap, 0.0, 0.0), engine=engine)
    readings = [obs.ir.copy()]
    for _ in range(300):
        readings.append(sim.advance(sim.substep_ms, STOP).ir.copy())
    ratio = np.array(readings)[:, [2, 3]] / (MAX * (1.0 - gap / RANGE))
    assert np.all(np.abs(ratio - 1.0) <= 0.01 + 1e-12)
    assert np.abs(ratio - 1.0).max() > 0.009  # uniform noise: it does use its range
    assert len(np.unique(ratio)) > 500


@pytest.mark.parametrize("engine", ENGINES)
def test_closing_a_doorway_makes_it_solid_for_rays(engine: str) -> None:
    face, gap = 0.295, 0.02
    door = Doorway(
        name="gate",
        polygon_m=box_polygon(np.array([0.3, 0.0]), np.array([0.01, 0.2])),
        center_m=np.array([0.3, 0.0]),
        width_m=0.2,
    )
    walls = (
        Wall(box_polygon(np.array([0.3, 0.3]), np.array([0.01, 0.4]))),
        Wall(box_polygon(np.array([0.3, -0.3]), np.array([0.01, 0.4]))),
    )
    change = WorldChange(64, "close", "gate")
    world = open_world(walls=walls, doorways=(door,), changes=(change,))
    sim, obs = start(world, pose=Pose(face - FRONT_X - gap, 0.0, 0.0), engine=engine)
    assert not obs.ir.any()
    obs = sim.advance(change.t_ms, STOP)
    assert not obs.ir.any()
    sim.apply(change)
    obs = sim.advance(sim.substep_ms, STOP)
    np.testing.assert_allclose(obs.ir[[2, 3]], MAX * (1.0 - gap / RANGE), rtol=1e-9)
    assert not sim.world.doorway("gate").is_open
    # a closed doorway stops the robot too
    obs = sim.advance(2048, WheelSpeeds(0.1, 0.1))
    assert obs.contact
    assert obs.pose.x_m <= face - R + 1e-9
    sim.apply(WorldChange(obs.t_ms, "open", "gate"))
    assert not sim.advance(2048, WheelSpeeds(0.1, 0.1)).contact
    assert sim.advance(0, STOP).pose.x_m > 0.4


# -- the scalar model functions ----------------------------------------------------------------


def test_motor_step_lag_is_the_exact_exponential() -> None:
    end, mean = motor_step(0.0, 0.1, TAU, LAG, TAU, 0.8)
    assert end == pytest.approx(0.1 * (1 - 1 / math.e), rel=1e-15)
    assert mean == pytest.approx(0.1 / math.e, rel=1e-14)  # 0.1 - 0.1 (1 - 1/e) tau / tau
    end, mean = motor_step(0.08, -0.02, 0.05, LAG, TAU, 0.8)
    decay = math.exp(-0.25)
    assert end == pytest.approx(-0.02 + 0.1 * decay, rel=1e-14)
    assert mean * 0.05 == pytest.approx(-0.02 * 0.05 + 0.1 * TAU * (1 - decay), rel=1e-14)
    # two half steps equal one whole step, in speed and in distance
    half, mean_1 = motor_step(0.0, 0.1, 0.004, LAG, TAU, 0.8)
    end_2, mean_2 = motor_step(half, 0.1, 0.004, LAG, TAU, 0.8)
    whole, mean_w = motor_step(0.0, 0.1, 0.008, LAG, TAU, 0.8)
    assert end_2 == pytest.approx(whole, rel=1e-14)
    assert 0.5 * (mean_1 + mean_2) == pytest.approx(mean_w, rel=1e-12)
    assert motor_step(0.1, 0.1, 0.008, LAG, TAU, 0.8) == (0.1, 0.1)


def test_motor_step_accel_ramps_and_settles() -> None:
    a, dt = 0.8, 0.008
    # the gap exceeds a dt: ramp all step long
    end, mean = motor_step(0.0, 0.1, dt, ACCEL, TAU, a)
    assert end == pytest.approx(a * dt, rel=1e-15)
    assert mean == pytest.approx(0.5 * a * dt, rel=1e-15)
    end, mean = motor_step(0.05, -0.1, dt, ACCEL, TAU, a)
    assert end == pytest.approx(0.05 - a * dt, rel=1e-15)
    assert mean == pytest.approx(0.05 - 0.5 * a * dt, rel=1e-15)
    # the target is reached 5 ms into the step, then held: mean = (0.5 * 4 mm/s * 5 ms + 4 mm/s
    # * 3 ms) / 8 ms = 2.75 mm/s
    end, mean = motor_step(0.0, 0.004, dt, ACCEL, TAU, a)
    assert end == 0.004
    assert mean == pytest.approx(0.00275, rel=1e-12)
    end, mean = motor_step(0.0, -0.004, dt, ACCEL, TAU, a)
    assert (end, mean) == pytest.approx((-0.004, -0.00275), rel=1e-12)
    assert motor_step(0.03, 0.03, dt, ACCEL, TAU, a) == (0.03, 0.03)


def test_drive_step_straight_spin_and_arc() -> None:
    x, y, h = drive_step(0.1, 0.2, 0.3, 0.1, 0.1, 1.0, L)
    assert (x, y, h) == pytest.approx((0.1 + 0.1 * math.cos(0.3), 0.2 + 0.1 * math.sin(0.3), 0.3))
    x, y, h = drive_step(0.1, 0.2, 0.3, -0.1, 0.1, 0.5, L)
    assert (x, y) == (0.1, 0.2)
    assert h == pytest.approx(0.3 + 0.2 * 0.5 / L, rel=1e-15)
    # on the circle of radius (L/2)(v_r + v_l)/(v_r - v_l) about (0, radius)
    radius = (L / 2) * 0.15 / 0.05
    x, y, h = drive_step(0.0, 0.0, 0.0, 0.05, 0.1, 0.7, L)
    theta = 0.05 / L * 0.7
    assert h == pytest.approx(theta, rel=1e-15)
    assert (x, y) == pytest.approx((radius * math.sin(theta), radius * (1 - math.cos(theta))))
    # the heading comes back unwrapped
    assert drive_step(0.0, 0.0, 3.0, -0.1, 0.1, 1.0, L)[2] == pytest.approx(3.0 + 0.2 / L)
    # a turn too small for the arc formula still matches it
    near = drive_step(0.0, 0.0, 1.0, 0.1, 0.1 + 1e-12, 1.0, L)
    turn = 1e-12 / L
    assert near[2] == 1.0 + turn
    assert near[:2] == pytest.approx((0.1 * math.cos(1.0), 0.1 * math.sin(1.0)), abs=1e-12)


def test_shape_command_saturates_and_rounds() -> None:
    assert shape_command(0.5, C_STAR, 0.0) == C_STAR
    assert shape_command(-0.5, C_STAR, 0.0) == -C_STAR
    assert shape_command(0.0123, C_STAR, 0.0) == 0.0123
    assert shape_command(0.0123, C_STAR, 0.008) == pytest.approx(0.016)
    assert shape_command(-0.0501, C_STAR, 0.008) == pytest.approx(-0.048)
    assert shape_command(0.0039, C_STAR, 0.008) == 0.0
    assert shape_command(0.2, C_STAR, 0.008) == pytest.approx(0.16)
    # rounding never carries a saturated command past c*
    assert shape_command(0.2, 0.15, 0.008) == pytest.approx(0.144)
    assert shape_command(-0.2, 0.15, 0.008) == pytest.approx(-0.144)
    assert shape_command(0.2, 0.17, 0.1) == pytest.approx(0.1)


def test_ir_reading_is_linear_in_distance() -> None:
    assert ir_reading(0.0, 1.0, RANGE, MAX, 0.0) == MAX
    assert ir_reading(-0.001, 1.0, RANGE, MAX, 0.0) == MAX
    assert ir_reading(0.02, 1.0, RANGE, MAX, 0.0) == pytest.approx(MAX * 0.6)
    assert ir_reading(0.02, 0.5, RANGE, MAX, 0.0) == pytest.approx(MAX * 0.3)
    assert ir_reading(0.02, 1.0, RANGE, MAX, 0.01) == pytest.approx(MAX * 0.6 * 1.01)
    assert ir_reading(0.02, 1.0, RANGE, MAX, -0.01) == pytest.approx(MAX * 0.6 * 0.99)
    assert ir_reading(0.0, 1.0, RANGE, MAX, 0.01) == MAX  # clipped at the maximum
    assert ir_reading(RANGE, 1.0, RANGE, MAX, 0.0) == 0.0
    assert ir_reading(0.2, 1.0, RANGE, MAX, 0.0) == 0.0
    assert ir_reading(math.inf, 0.0, RANGE, MAX, 0.0) == 0.0
