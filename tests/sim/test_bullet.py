"""BulletBackend by physical sense: the scene is the world, the IR agrees with the kinematic
backend, changes and moving obstacles act on the robot, contacts hold, the robot stays level.

Tolerances are what pybullet 3.2.7 achieves (measured; see each test): IR rays meet boxes
(walls, bounds, closed doorways, rectangles) exactly, discs within about 1.6 mm of range
(bullet's ray cast on a cylinder is approximate), and convex prisms (built inset by their
1 mm collision margin) within 0.2 mm.
"""

from __future__ import annotations

import importlib.abc
import math
import sys
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest
import shapely
import yaml

from hybridnav.errors import HybridNavError
from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import STOP, Observation, Pose, WheelSpeeds
from hybridnav.sim.bullet import BulletBackend
from hybridnav.sim.bullet_scene import GROUP_SCENE
from hybridnav.sim.kinematic import KinematicBackend
from hybridnav.world.files import load_world, resolve_world, world_from_dict
from hybridnav.world.model import World, WorldChange

pb = pytest.importorskip("pybullet")
pytestmark = pytest.mark.bullet

QUIET = RobotSpec(noise=False)
R = QUIET.radius_m
C_STAR = QUIET.max_wheel_speed_mps
RANGE = QUIET.ir_range_m
MAX = QUIET.ir_max_reading
FRONT_X = math.sqrt(R**2 - 0.0075**2)
"""Where sensors 2 and 3 (at y = +-7.5 mm, pointing ahead) leave the body disc [m]."""
MM_PER_UNIT = RANGE * 1000.0 / MAX
"""A reading unit is this many millimetres of range (about 0.049)."""
FAST = {"substep_ms": 8, "cone_friction": False}
"""conf/sim/pybullet_fast.yaml's changes to the defaults."""
Factory = Callable[..., BulletBackend]


@pytest.fixture
def bullet() -> Iterator[Factory]:
    """A factory of BulletBackends, all closed after the test."""
    made: list[BulletBackend] = []

    def make(**params: Any) -> BulletBackend:
        made.append(BulletBackend(**params))
        return made[-1]

    yield make
    for sim in made:
        sim.close()


def arena(**parts: Any) -> World:
    """A 1 m x 1 m world around the origin, parsed like a world file, with ``parts`` in it."""
    data: dict[str, Any] = {
        "schema": "hybridnav.world",
        "schema_version": 1,
        "name": "arena",
        "bounds_m": {"x_min": -0.5, "y_min": -0.5, "x_max": 0.5, "y_max": 0.5},
        "start": {"xy_m": [0.0, 0.0]},
        "goal_m": [0.4, 0.4],
        **parts,
    }
    return world_from_dict(data, "arena.yaml")


def shipped(name: str) -> World:
    return load_world(resolve_world(name))


def reset(sim: BulletBackend | KinematicBackend, world: World, pose: Pose) -> Observation:
    return sim.reset(world, QUIET, pose, np.random.default_rng(0))


def kinematic_ir(world: World, pose: Pose) -> np.ndarray:
    return reset(KinematicBackend(), world, pose).ir


def expected_reading(distance_m: float, reflectance: float = 1.0) -> float:
    return MAX * (1.0 - distance_m / RANGE) * reflectance if distance_m < RANGE else 0.0


def tilt_deg(sim: BulletBackend) -> float:
    """How far the body leans from level: the larger of roll and pitch [deg]."""
    _, quaternion = pb.getBasePositionAndOrientation(sim._body.body_id, physicsClientId=sim.client)
    roll, pitch, _ = pb.getEulerFromQuaternion(quaternion)
    return math.degrees(max(abs(roll), abs(pitch)))


def finite(pose: Pose) -> bool:
    return all(math.isfinite(v) for v in (pose.x_m, pose.y_m, pose.heading_rad))


# -- the scene --------------------------------------------------------------------------------


def facing_poses(world: World, gap_m: float) -> list[Pose]:
    """The robot ``gap_m`` west of every internal wall (facing east), level with its middle,
    and ``gap_m`` from each of the four bounds, facing it."""
    poses = []
    for wall in world.walls:
        x0 = float(wall.polygon_m[:, 0].min())
        y_lo, y_hi = float(wall.polygon_m[:, 1].min()), float(wall.polygon_m[:, 1].max())
        y = min(max(0.5 * (y_lo + y_hi), world.bounds.y_min_m + 0.03), world.bounds.y_max_m - 0.03)
        poses.append(Pose(x0 - R - gap_m, y, 0.0))
    b, d = world.bounds, R + gap_m
    poses += [
        Pose(b.x_min_m + d, 0.2, math.pi),
        Pose(b.x_max_m - d, 0.25, 0.0),
        Pose(0.25, b.y_min_m + d, -math.pi / 2),
        Pose(0.25, b.y_max_m - d, math.pi / 2),
    ]
    return poses


@pytest.mark.parametrize("name", ["three_rooms", "three_rooms_u_trap"])
def test_every_wall_and_bound_is_where_the_world_says(bullet: Factory, name: str) -> None:
    world, sim, gap = shipped(name), bullet(), 0.01
    for pose in facing_poses(world, gap):
        ir = reset(sim, world, pose).ir
        # boxes are met exactly: the front pair reads its distance to the face by hand
        assert ir[2] == pytest.approx(expected_reading(gap + R - FRONT_X), abs=1e-6), pose
        assert ir[3] == pytest.approx(ir[2], abs=1e-6), pose


@pytest.mark.parametrize("name", ["three_rooms", "three_rooms_u_trap"])
def test_open_doorways_let_every_front_ray_through(bullet: Factory, name: str) -> None:
    world, sim = shipped(name), bullet()
    for door in world.doorways:
        x0 = float(door.polygon_m[:, 0].min())
        obs = reset(sim, world, Pose(x0 - R - 0.01, float(door.center_m[1]), 0.0))
        assert np.all(obs.ir == 0.0), door.name


def test_shipped_three_rooms_has_exactly_its_solids_as_bodies(bullet: Factory) -> None:
    world, sim = shipped("three_rooms"), bullet()
    reset(sim, world, world.start)
    # the ground, 4 bound slabs, 5 walls, the robot; open doorways are no bodies
    assert pb.getNumBodies(physicsClientId=sim.client) == 1 + 4 + len(world.walls) + 1


def test_concave_trap_is_solid_exactly_over_its_footprint(bullet: Factory) -> None:
    world, sim = shipped("three_rooms_u_trap"), bullet()
    reset(sim, world, world.start)
    trap = shapely.Polygon(world.obstacles[0].polygon_m)
    x0, y0, x1, y1 = trap.bounds
    xs, ys = np.meshgrid(
        np.arange(x0 - 0.005, x1 + 0.005, 0.0025), np.arange(y0 - 0.005, y1 + 0.005, 0.0025)
    )
    points = np.column_stack([xs.ravel(), ys.ravel()])
    # vertical rays from above; the pieces' rounded hull corners blur a thin band at the edges
    far = np.array([trap.boundary.distance(shapely.Point(p)) > 0.0003 for p in points])
    points = points[far]
    inside = np.array([trap.contains(shapely.Point(p)) for p in points])
    hits = pb.rayTestBatch(
        [[x, y, 0.2] for x, y in points],
        [[x, y, 0.001] for x, y in points],
        collisionFilterMask=GROUP_SCENE,
        physicsClientId=sim.client,
    )
    solid = np.array([h[0] >= 0 for h in hits])
    assert inside.sum() > 50  # the arms' material is sampled
    assert (~inside).sum() > 500  # and so is the pocket (and around the U)
    assert np.array_equal(solid, inside)


def test_robot_fits_in_the_trap_pocket_whose_back_is_solid(bullet: Factory) -> None:
    world, sim = shipped("three_rooms_u_trap"), bullet()
    # the pocket spans x in [0.70, 0.79], y in [0.16, 0.32]; its back face is x = 0.79
    facing_out = reset(sim, world, Pose(0.745, 0.24, math.pi))
    assert np.all(facing_out.ir[:6] == 0.0)  # out of the mouth and the arms out of range
    assert np.all(facing_out.ir[6:] > 0.0)  # the back, behind
    facing_back = reset(sim, world, Pose(0.745, 0.24, 0.0))
    assert np.all(facing_back.ir[1:5] > 0.0)
    for _ in range(8):
        obs = sim.advance(128, WheelSpeeds(0.08, 0.08))
    assert obs.contact
    # stopped at the back face
    assert 0.79 - R - 0.0002 < obs.pose.x_m < 0.79 - R + 0.0005


# -- IR parity with the kinematic backend -------------------------------------------------------

PARITY_WORLD = {
    "walls": [{"center_m": [0.3, 0.0], "size_m": [0.1, 0.3]}],
    "obstacles": [
        {"name": "disc", "shape": "circle", "center_m": [-0.25, 0.25], "radius_m": 0.03},
        {
            "name": "wedge",
            "shape": "polygon",
            "points_m": [[-0.35, -0.35], [-0.1, -0.35], [-0.35, -0.1]],
        },
    ],
}
WEDGE_NORMAL = math.atan2(1.0, 1.0)
"""The wedge's long face (x + y = -0.45) looks north-east."""


def near_wall() -> list[Pose]:
    """Poses west of the wall's face x = 0.25: front, side and rear sensors toward it."""
    poses = [
        Pose(0.25 - R - gap, y, heading)
        for gap in (0.002, 0.01, 0.03)
        for y in (0.0, 0.08)
        for heading in (0.0, 0.35, -0.6)
    ]
    poses += [Pose(0.25 - R - 0.01, 0.0, math.pi), Pose(0.25 - R - 0.004, 0.0, math.pi / 2)]
    return poses


def near_disc(turn: float) -> list[Pose]:
    """Poses around the disc, facing its centre turned by ``turn``."""
    poses = []
    for bearing in (0.0, 2.0, -2.5):
        for gap in (0.003, 0.015, 0.035):
            d = 0.03 + R + gap
            x, y = -0.25 + d * math.cos(bearing), 0.25 + d * math.sin(bearing)
            poses.append(Pose(x, y, bearing + math.pi + turn))
    return poses


def near_wedge() -> list[Pose]:
    """Poses off the wedge's long face, facing it."""
    c, s = math.cos(WEDGE_NORMAL), math.sin(WEDGE_NORMAL)
    poses = []
    for along in (-0.03, 0.04):
        for gap in (0.003, 0.015, 0.035):
            d = R + gap
            x, y = -0.225 + d * c - along * s, -0.225 + d * s + along * c
            poses.append(Pose(x, y, WEDGE_NORMAL + math.pi))
    return poses


@pytest.mark.parametrize(
    ("poses", "tolerance_mm"),
    [
        # boxes: exact (measured 5e-13 mm) while every ray starts >= 1 mm from the face
        (near_wall(), 1e-6),
        # discs: pybullet's ray cast on a cylinder is approximate: measured 0.34 mm facing
        # the centre, 1.58 mm for a 45-degree ray of a robot turned 0.3 rad from it
        (near_disc(0.0), 0.5),
        (near_disc(0.3), 2.0),
        # convex prisms are built inset by their 1 mm collision margin: faces are exact
        (near_wedge(), 0.05),
    ],
    ids=["wall", "disc-facing", "disc-turned", "polygon"],
)
def test_ir_readings_match_the_kinematic_backend(
    bullet: Factory, poses: list[Pose], tolerance_mm: float
) -> None:
    world, sim = arena(**PARITY_WORLD), bullet()
    seen = 0
    for pose in poses:
        ir, expected = reset(sim, world, pose).ir, kinematic_ir(world, pose)
        seen += int(np.count_nonzero(expected))
        assert np.abs(ir - expected).max() * MM_PER_UNIT <= tolerance_mm, pose
        assert np.array_equal(ir > 0.0, expected > 0.0), pose
    assert seen >= 2 * len(poses)  # the poses really are in range


def test_shipped_walls_read_as_on_the_kinematic_backend(bullet: Factory) -> None:
    world, sim = shipped("three_rooms"), bullet()
    poses = [
        Pose(0.46, 0.15, 0.3),
        Pose(0.45, 0.2, -0.5),
        Pose(0.54, 0.1, 2.8),
        Pose(0.2, 0.04, -1.2),
        Pose(1.45, 0.46, 0.8),
        Pose(0.96, 0.26, 0.0),
    ]
    for pose in poses:
        ir, expected = reset(sim, world, pose).ir, kinematic_ir(world, pose)
        assert np.any(expected > 0.0), pose
        np.testing.assert_allclose(ir, expected, atol=1e-6, err_msg=str(pose))


@pytest.mark.parametrize("solid", ["wall", "disc", "polygon"])
def test_reflectance_scales_the_reading(bullet: Factory, solid: str) -> None:
    def world(reflectance: float) -> World:
        part: dict[str, Any] = {
            "wall": {"center_m": [0.08, 0.0], "size_m": [0.05, 0.2]},
            "disc": {"name": "o", "shape": "circle", "center_m": [0.1, 0.0], "radius_m": 0.04},
            "polygon": {
                "name": "o",
                "shape": "polygon",
                "points_m": [[0.055, -0.1], [0.2, 0.0], [0.055, 0.1]],
            },
        }[solid]
        part["ir_reflectance"] = reflectance
        return arena(**{"walls" if solid == "wall" else "obstacles": [part]})

    sim = bullet()
    full = reset(sim, world(1.0), Pose(0.0, 0.0, 0.0)).ir
    half = reset(sim, world(0.5), Pose(0.0, 0.0, 0.0)).ir
    assert full[2] > 100.0
    np.testing.assert_allclose(half, 0.5 * full, rtol=1e-12)


def test_world_reflectance_applies_to_walls_and_doorways(bullet: Factory) -> None:
    text = (
        resolve_world("three_rooms")
        .read_text()
        .replace("ir_reflectance: 1.0", "ir_reflectance: 0.5")
    )
    assert "ir_reflectance: 0.5" in text
    dim = world_from_dict(yaml.safe_load(text), "dim.yaml").apply(WorldChange(0, "close", "west"))
    bright = shipped("three_rooms").apply(WorldChange(0, "close", "west"))
    sim = bullet()
    for pose in (Pose(0.46, 0.15, 0.0), Pose(0.46, 0.35, 0.0)):  # a wall, the closed doorway
        full, half = reset(sim, bright, pose).ir, reset(sim, dim, pose).ir
        assert full[2] > 100.0
        np.testing.assert_allclose(half, 0.5 * full, rtol=1e-12)


# -- timed changes ----------------------------------------------------------------------------


def drive(sim: BulletBackend, v: float, steps: int, ms: int = 128) -> list[Observation]:
    return [sim.advance(ms, WheelSpeeds(v, v)) for _ in range(steps)]


def test_closed_doorway_stops_the_robot_and_opening_frees_it(bullet: Factory) -> None:
    world, sim = shipped("three_rooms"), bullet()
    towards_lower = Pose(0.93, 0.13, 0.0)  # the lower doorway fills x in [0.995, 1.005]
    reset(sim, world, towards_lower)
    assert drive(sim, 0.1, 12)[-1].pose.x_m > 1.05  # open: straight through

    reset(sim, world, towards_lower)
    bodies = pb.getNumBodies(physicsClientId=sim.client)
    sim.apply(WorldChange(0, "close", "lower"))
    assert sim.world.doorway("lower").is_open is False
    blocked = drive(sim, 0.1, 12)
    assert blocked[-1].contact
    assert blocked[-1].pose.x_m == pytest.approx(0.995 - R, abs=5e-4)
    assert not blocked[0].contact  # it touched only on arrival
    assert blocked[-1].ir[2] > 900.0

    sim.apply(WorldChange(blocked[-1].t_ms, "open", "lower"))
    assert pb.getNumBodies(physicsClientId=sim.client) == bodies  # the doorway's body is gone
    freed = drive(sim, 0.1, 12)
    assert freed[-1].pose.x_m > 1.05
    assert not freed[-1].contact


@pytest.mark.parametrize(
    "obstacle",
    [
        {"shape": "circle", "center_m": [0.1, 0.0], "radius_m": 0.04},
        {"shape": "box", "center_m": [0.08, 0.0], "size_m": [0.05, 0.2], "angle_rad": 0.2},
        {"shape": "polygon", "points_m": [[0.055, -0.1], [0.2, 0.0], [0.055, 0.1]]},
    ],
    ids=["circle", "box", "polygon"],
)
def test_add_and_remove_toggle_an_absent_obstacle(
    bullet: Factory, obstacle: dict[str, Any]
) -> None:
    world = arena(
        obstacles=[{"name": "late", "present": False, **obstacle}],
        changes=[
            {"t_ms": 128, "action": "add", "obstacle": "late"},
            {"t_ms": 256, "action": "remove", "obstacle": "late"},
        ],
    )
    sim, kin = bullet(), KinematicBackend()
    assert np.all(reset(sim, world, world.start).ir == 0.0)
    reset(kin, world, world.start)
    readings = []
    for change in world.changes:
        sim.apply(change)
        kin.apply(change)
        obs, expected = sim.advance(128, STOP), kin.advance(128, STOP).ir
        # measured 0.18 mm on the triangle (a hull's ray cast), 0 on the box
        assert np.abs(obs.ir - expected).max() * MM_PER_UNIT <= 0.25
        readings.append(obs.ir)
    added, removed = readings
    assert added[2] > 100.0
    assert added[3] > 100.0
    assert np.all(removed == 0.0)


def test_remove_takes_a_shipped_obstacle_away(bullet: Factory) -> None:
    world, sim = shipped("three_rooms_static_obstacle"), bullet()
    facing_crate = Pose(0.75 - 0.03 - R - 0.01, 0.24, 0.0)
    assert reset(sim, world, facing_crate).ir[2] > 500.0
    sim.apply(WorldChange(0, "remove", "crate"))
    assert np.all(sim.advance(sim.substep_ms, STOP).ir == 0.0)


# -- moving obstacles -------------------------------------------------------------------------


def rover(center: list[float], radius: float, speed: float, phase: float) -> dict[str, Any]:
    path = {"shape": "circle", "center_m": center, "radius_m": radius}
    path |= {"angular_speed_rad_s": speed, "phase_rad": phase}
    return {"name": "rover", "radius_m": R, "path": path}


def test_ir_sees_a_moving_obstacle_pass_by(bullet: Factory) -> None:
    # it swings past the robot's nose, 40 mm ahead at its closest (t = 785 ms)
    world = arena(moving_obstacles=[rover([0.15, 0.0], 0.06, 2.0, math.pi / 2)])
    sim, kin = bullet(), KinematicBackend()
    assert np.all(reset(sim, world, world.start).ir == 0.0)
    reset(kin, world, world.start)
    trace = []
    for _ in range(50):
        obs, expected = sim.advance(32, STOP), kin.advance(32, STOP).ir
        # measured: within 0.84 mm of range
        assert np.abs(obs.ir - expected).max() * MM_PER_UNIT <= 1.0, (obs.t_ms, obs.ir, expected)
        assert not obs.contact
        trace.append(obs.ir[2:4].max())
    peak = int(np.argmax(trace))
    assert trace[peak] > 150.0
    assert 600 <= 32 * (peak + 1) <= 900
    assert trace[-1] == 0.0
    assert math.hypot(obs.pose.x_m, obs.pose.y_m) < 1e-4  # the robot stood still


def test_moving_obstacle_pushes_a_standing_robot_aside(bullet: Factory) -> None:
    # the rover's circle (5 cm/s, as in Fig. 8) runs through the robot's centre
    center = np.array([0.1, 0.0])
    world = arena(moving_obstacles=[rover(center.tolist(), 0.1, 0.5, math.pi / 2)])
    path = world.moving_obstacles[0].path
    sim = bullet()
    reset(sim, world, world.start)
    overlap, contacts, tilt = 0.0, 0, 0.0
    for _ in range(4800 // sim.substep_ms):
        obs = sim.advance(sim.substep_ms, STOP)
        xy = np.array([obs.pose.x_m, obs.pose.y_m])
        overlap = max(overlap, 2.0 * R - float(np.linalg.norm(xy - path.position_m(obs.t_ms))))
        contacts += obs.contact
        tilt = max(tilt, tilt_deg(sim))
    assert contacts > 100
    assert not obs.contact  # the rover has gone by
    # pushed out of the band the rover sweeps, not run through
    assert float(np.linalg.norm(xy - center)) > 0.1 + 2.0 * R - 0.003
    assert np.linalg.norm(xy) > 0.03
    # the rover moves with mass and velocity, so the contact solver pushes the robot
    # ahead of it: measured 0.36 mm of overlap at 5 cm/s (a teleported static rover: 2.3 mm)
    assert overlap < 0.001
    assert tilt < 2.0


# -- contact and stability --------------------------------------------------------------------


@pytest.mark.parametrize("params", [{}, FAST], ids=["pybullet", "pybullet_fast"])
def test_driving_into_a_wall_reports_contact_without_penetrating(
    bullet: Factory, params: dict[str, Any]
) -> None:
    world = arena(walls=[{"center_m": [0.15, 0.0], "size_m": [0.1, 0.3]}])  # face x = 0.1
    sim = bullet(**params)
    reset(sim, world, world.start)
    step = sim.substep_ms
    trace = [sim.advance(step, WheelSpeeds(C_STAR, C_STAR)) for _ in range(1600 // step)]
    penetration = max(o.pose.x_m + R - 0.1 for o in trace)
    first = next(o.t_ms for o in trace if o.contact)
    # measured: 0.41 mm (pybullet), 0.32 mm (pybullet_fast) at full speed
    assert penetration < 0.001
    assert trace[-1].contact
    assert trace[-1].pose.x_m == pytest.approx(0.1 - R, abs=1e-4)
    assert abs(trace[-1].pose.y_m) < 1e-4
    assert abs(trace[-1].pose.heading_rad) < 1e-3
    # the kinematic robot reaches the face at about the same time (668 ms)
    kin = KinematicBackend(substep_ms=4)
    reset(kin, world, world.start)
    kin_first = next(
        o.t_ms
        for o in (kin.advance(4, WheelSpeeds(C_STAR, C_STAR)) for _ in range(400))
        if o.contact
    )
    assert abs(first - kin_first) <= 2 * step
    assert tilt_deg(sim) < 2.0


@pytest.mark.parametrize("motor_model", ["lag", "accel"])
def test_free_driving_braking_and_spinning_stay_level_without_contact(
    bullet: Factory, motor_model: str
) -> None:
    robot = RobotSpec(noise=False, motor_model=motor_model)  # type: ignore[arg-type]
    world, sim = arena(), bullet()
    sim.reset(world, robot, Pose(-0.3, 0.0, 0.0), np.random.default_rng(0))
    commands = [(0.16, 0.16)] * 8 + [(0.0, 0.0)] * 4 + [(0.16, 0.16)] * 4 + [(-0.16, -0.16)] * 6
    commands += [(0.16, -0.16)] * 4 + [(-0.16, 0.16)] * 4
    worst = 0.0
    for left, right in commands:
        for _ in range(4):
            obs = sim.advance(32, WheelSpeeds(left, right))
            assert not obs.contact
            assert finite(obs.pose)
            worst = max(worst, tilt_deg(sim))
    assert worst < 1.0  # measured: 0.002 degrees


@pytest.mark.parametrize("params", [{}, FAST], ids=["pybullet", "pybullet_fast"])
def test_full_speed_straight_covers_the_kinematic_distance(
    bullet: Factory, params: dict[str, Any]
) -> None:
    world, start = arena(), Pose(-0.2, 0.1, 0.4)
    sim, kin = bullet(**params), KinematicBackend()
    reset(sim, world, start)
    reset(kin, world, start)
    obs, expected = (
        sim.advance(1024, WheelSpeeds(C_STAR, C_STAR)),
        kin.advance(1024, WheelSpeeds(C_STAR, C_STAR)),
    )
    # measured: 56 um (pybullet), 169 um (pybullet_fast) short
    assert math.hypot(obs.pose.x_m - expected.pose.x_m, obs.pose.y_m - expected.pose.y_m) < 0.001
    assert obs.pose.heading_rad == pytest.approx(0.4, abs=1e-3)
    assert obs.wheels.left_mps == pytest.approx(expected.wheels.left_mps, rel=0.01)


@pytest.mark.parametrize("params", [{}, FAST], ids=["pybullet", "pybullet_fast"])
def test_spin_in_place_keeps_the_centre(bullet: Factory, params: dict[str, Any]) -> None:
    world, start = arena(), Pose(0.1, 0.2, 1.0)
    sim, kin = bullet(**params), KinematicBackend()
    reset(sim, world, start)
    reset(kin, world, start)
    for _ in range(16):
        obs, expected = (
            sim.advance(64, WheelSpeeds(-C_STAR, C_STAR)),
            kin.advance(64, WheelSpeeds(-C_STAR, C_STAR)),
        )
        # measured: 0.12 mm (pybullet), 0.25 mm (pybullet_fast)
        assert math.hypot(obs.pose.x_m - 0.1, obs.pose.y_m - 0.2) < 0.001
    turned = math.remainder(obs.pose.heading_rad - expected.pose.heading_rad, math.tau)
    assert abs(turned) < 0.01  # of about 5 rad


# -- errors and lifecycle ---------------------------------------------------------------------


@pytest.mark.parametrize("pose", [Pose(0.5, 0.1, 0.0), Pose(0.48, 0.1, 0.0), Pose(0.01, 0.2, 0.0)])
def test_start_overlapping_a_wall_names_the_world_and_start(bullet: Factory, pose: Pose) -> None:
    world = shipped("three_rooms")
    with pytest.raises(HybridNavError, match="start") as err:
        reset(bullet(), world, pose)
    assert world.source in str(err.value)


def test_start_overlapping_the_concave_trap_is_refused(bullet: Factory) -> None:
    world = shipped("three_rooms_u_trap")
    with pytest.raises(HybridNavError, match="start"):
        reset(bullet(), world, Pose(0.745, 0.175, 0.0))  # 15 mm from the lower arm


@pytest.mark.parametrize(
    ("params", "field"),
    [
        ({"substep_ms": 0}, "sim.substep_ms"),
        ({"substep_ms": 2.5}, "sim.substep_ms"),
        ({"solver_iterations": 0}, "sim.solver_iterations"),
        ({"sensor_height_m": 0.05}, "sim.sensor_height_m"),
        ({"sensor_height_m": 0.04, "wall_height_m": 0.03}, "sim.sensor_height_m"),
        ({"obstacle_height_m": 0.01}, "sim.obstacle_height_m=0.01"),
        ({"wheel_friction": -0.1}, "sim.wheel_friction"),
        ({"wall_friction": -1.0}, "sim.wall_friction"),
        ({"ground_friction": -0.5}, "sim.ground_friction"),
        ({"body_mass_kg": 0.0}, "sim.body_mass_kg"),
        ({"max_wheel_torque_nm": float("nan")}, "sim.max_wheel_torque_nm"),
    ],
)
def test_bad_parameters_name_their_field(params: dict[str, Any], field: str) -> None:
    with pytest.raises(HybridNavError, match=field.replace(".", r"\.")):
        BulletBackend(**params)


def test_casters_too_big_for_the_robot_are_refused(bullet: Factory) -> None:
    with pytest.raises(HybridNavError, match=r"sim\.caster_radius_m"):
        reset(bullet(caster_radius_m=0.0125), arena(), Pose(0.0, 0.0, 0.0))


class _NoPybullet(importlib.abc.MetaPathFinder):
    def find_spec(self, name: str, *args: object) -> None:
        if name == "pybullet":
            raise ModuleNotFoundError("No module named 'pybullet'", name=name)


def test_missing_pybullet_gives_the_install_hint(monkeypatch: pytest.MonkeyPatch) -> None:
    # pybullet not installed: not imported yet, and no finder finds it
    monkeypatch.delitem(sys.modules, "pybullet")
    monkeypatch.setattr(sys, "meta_path", [_NoPybullet(), *sys.meta_path])
    with pytest.raises(HybridNavError, match=r'pip install "hybridnav\[bullet\]"'):
        BulletBackend()


def test_blocked_pybullet_gives_the_install_hint(monkeypatch: pytest.MonkeyPatch) -> None:
    # None in sys.modules is Python's marker for an import that must fail
    monkeypatch.setitem(sys.modules, "pybullet", None)
    with pytest.raises(HybridNavError, match=r'pip install "hybridnav\[bullet\]"'):
        BulletBackend()


def test_close_disconnects_and_is_idempotent() -> None:
    sim = BulletBackend()
    reset(sim, arena(), Pose(0.0, 0.0, 0.0))
    client = sim.client
    assert client is not None
    assert pb.isConnected(client)
    sim.close()
    assert not pb.isConnected(client)
    assert sim.client is None
    sim.close()
    # and it can be used again: a new client
    assert reset(sim, arena(), Pose(0.0, 0.0, 0.0)).t_ms == 0
    assert sim.client is not None
    assert pb.isConnected(sim.client)
    sim.close()


def test_context_manager_closes() -> None:
    with BulletBackend() as sim:
        reset(sim, arena(), Pose(0.0, 0.0, 0.0))
        client = sim.client
        assert client is not None
        assert pb.isConnected(client)
    assert not pb.isConnected(client)
    assert sim.client is None


def test_two_backends_do_not_share_a_scene(bullet: Factory) -> None:
    walled = arena(walls=[{"center_m": [0.08, 0.0], "size_m": [0.05, 0.2]}])
    a, b = bullet(), bullet()
    seen = reset(a, walled, Pose(0.0, 0.0, 0.0)).ir
    empty = reset(b, arena(), Pose(0.0, 0.0, 0.0)).ir
    assert a.client != b.client
    assert seen[2] > 100.0
    assert np.all(empty == 0.0)
    np.testing.assert_allclose(a.advance(128, STOP).ir, seen, atol=0.01)
