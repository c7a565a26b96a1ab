"""Building a pybullet scene and a Khepera-like multibody from a world file and a robot spec.

Pure functions of the ``pybullet`` module, a client id and frozen values; the backend
(:mod:`hybridnav.sim.bullet`) owns the client.  Everything solid in the world becomes a
static body that the IR rays hit; the robot's body is the only part of it that walls touch:
its wheels touch only the ground, so the wheels (which stand a little outside a Khepera's
disc) never snag on a wall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import FloatArray, Pose
from hybridnav.world.model import World

GROUP_RAY = 1
GROUP_SCENE = 2
GROUP_BODY = 4
GROUP_WHEEL = 8
GROUP_GROUND = 16
"""Collision filter groups: the scene meets only the body and the IR rays; the ground meets
the wheels, the caster and the body; the body meets the scene and the ground.  A ray's own
group is bullet's default, 1, which nothing else uses: pybullet lets a pair collide when
either side's mask takes the other's group, so a shared bit would join the scene to the
ground."""
SCENE_MASK = GROUP_BODY | GROUP_RAY
_BOUND_THICKNESS_M = 0.05
ROVER_MASS_KG = 1.0
"""A moving obstacle outweighs the robot (70 g) many times: a push barely slows it."""
_RECT_TOL = 1e-9
HULL_MARGIN_M = 0.001
"""pybullet 3.2.7's collision margin around a convex hull (rays and contacts meet the
hull this far out; a test pins the faces)."""


@dataclass(frozen=True, slots=True)
class RobotBuild:
    """The physical parameters of the Khepera-like multibody (the robot spec gives the rest).

    Attributes:
        body_height_m, ground_clearance_m: the body cylinder and the gap under it.
        body_mass_kg, wheel_mass_kg: masses; the caster weighs a gram.
        caster_radius_m: the passive support sphere under the front of the body.
        com_offset_m: how far ahead of the axle the body's centre of mass sits, so the robot
            rests on its wheels and the caster (three points: no rocking, no indeterminate
            load sharing between two casters that would drag on the turns).
        wheel_friction, caster_friction, body_friction, ground_friction, wall_friction:
            Coulomb coefficients; pybullet multiplies the two of a contact.
    """

    body_height_m: float = 0.03
    ground_clearance_m: float = 0.002
    body_mass_kg: float = 0.07
    wheel_mass_kg: float = 0.005
    caster_radius_m: float = 0.003
    com_offset_m: float = 0.005
    wheel_friction: float = 1.0
    caster_friction: float = 0.0
    body_friction: float = 0.2
    ground_friction: float = 1.0
    wall_friction: float = 1.0


@dataclass(frozen=True, slots=True)
class RobotBody:
    """Ids of the built robot: its body id and the left and right wheel joint indices."""

    body_id: int
    left_joint: int
    right_joint: int
    base_z_m: float


def yaw_quaternion(pb: Any, yaw_rad: float) -> tuple[float, ...]:
    """The quaternion of a rotation by ``yaw_rad`` about the vertical."""
    return tuple(pb.getQuaternionFromEuler([0.0, 0.0, yaw_rad]))


def build_ground(pb: Any, client: int, build: RobotBuild) -> int:
    """An infinite plane at z = 0."""
    shape = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=client)
    ground = pb.createMultiBody(0.0, shape, physicsClientId=client)
    pb.changeDynamics(ground, -1, lateralFriction=build.ground_friction, physicsClientId=client)
    pb.setCollisionFilterGroupMask(
        ground, -1, GROUP_GROUND, GROUP_WHEEL | GROUP_BODY, physicsClientId=client
    )
    return int(ground)


def build_robot(
    pb: Any, client: int, robot: RobotSpec, build: RobotBuild, start: Pose
) -> RobotBody:
    """The Khepera-like multibody at ``start``: a body disc on two wheels and a caster.

    The base is the body cylinder of the spec's radius; the wheels are revolute links on the
    axle (the y axis of the body) at +- half the spec's wheel base, of the spec's wheel
    radius; a frictionless sphere under the front, with the centre of mass ahead of the
    axle, keeps it from tipping.  A wheel's collision shape is a sphere of its radius: a
    narrow tyre touches the floor at one point, and a sphere gives bullet exactly that
    contact, where a cylinder's manifold keeps four points a wheel for the solver (35 %
    slower per step; with either, the parity sequences stay within 1.1 mm of the kinematic
    robot).
    """
    half_h = 0.5 * build.body_height_m
    base_z = build.ground_clearance_m + half_h
    body_shape = pb.createCollisionShape(
        pb.GEOM_CYLINDER, radius=robot.radius_m, height=build.body_height_m, physicsClientId=client
    )
    wheel_shape = pb.createCollisionShape(
        pb.GEOM_SPHERE, radius=robot.wheel_radius_m, physicsClientId=client
    )
    caster_shape = pb.createCollisionShape(
        pb.GEOM_SPHERE, radius=build.caster_radius_m, physicsClientId=client
    )
    half_axle = 0.5 * robot.wheel_base_m
    wheel_z = robot.wheel_radius_m - base_z
    caster_z = build.caster_radius_m - base_z
    caster_x = robot.radius_m - 2.0 * build.caster_radius_m
    upright = (0.0, 0.0, 0.0, 1.0)
    caster_mass = 0.001
    body_id = pb.createMultiBody(
        baseMass=build.body_mass_kg,
        baseCollisionShapeIndex=body_shape,
        basePosition=[start.x_m, start.y_m, base_z],
        baseOrientation=yaw_quaternion(pb, start.heading_rad),
        baseInertialFramePosition=[build.com_offset_m, 0.0, 0.0],
        linkMasses=[build.wheel_mass_kg, build.wheel_mass_kg, caster_mass],
        linkCollisionShapeIndices=[wheel_shape, wheel_shape, caster_shape],
        linkVisualShapeIndices=[-1, -1, -1],
        linkPositions=[
            [0.0, half_axle, wheel_z],
            [0.0, -half_axle, wheel_z],
            [caster_x, 0.0, caster_z],
        ],
        linkOrientations=[upright] * 3,
        linkInertialFramePositions=[[0.0, 0.0, 0.0]] * 3,
        linkInertialFrameOrientations=[upright] * 3,
        linkParentIndices=[0, 0, 0],
        linkJointTypes=[pb.JOINT_REVOLUTE, pb.JOINT_REVOLUTE, pb.JOINT_FIXED],
        linkJointAxis=[[0.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        physicsClientId=client,
    )
    every = GROUP_GROUND | GROUP_SCENE
    pb.setCollisionFilterGroupMask(body_id, -1, GROUP_BODY, every, physicsClientId=client)
    pb.changeDynamics(
        body_id,
        -1,
        lateralFriction=build.body_friction,
        linearDamping=0.0,
        angularDamping=0.0,
        # a robot at rest must still answer the next command
        activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
        physicsClientId=client,
    )
    for link, friction in (
        (0, build.wheel_friction),
        (1, build.wheel_friction),
        (2, build.caster_friction),
    ):
        pb.setCollisionFilterGroupMask(
            body_id, link, GROUP_WHEEL, GROUP_GROUND, physicsClientId=client
        )
        pb.changeDynamics(
            body_id,
            link,
            lateralFriction=friction,
            spinningFriction=0.0,
            rollingFriction=0.0,
            linearDamping=0.0,
            angularDamping=0.0,
            jointDamping=0.0,
            physicsClientId=client,
        )
    # joint motors start disabled: the backend drives the wheels itself
    pb.setJointMotorControlArray(
        body_id,
        [0, 1],
        pb.VELOCITY_CONTROL,
        targetVelocities=[0.0, 0.0],
        forces=[0.0, 0.0],
        physicsClientId=client,
    )
    return RobotBody(int(body_id), 0, 1, base_z)


def _rectangle(polygon_m: FloatArray) -> tuple[FloatArray, float, float, float] | None:
    """``(centre, length, width, angle)`` if ``polygon_m`` is a rectangle, else None."""
    if len(polygon_m) != 4:
        return None
    edges = np.roll(polygon_m, -1, axis=0) - polygon_m
    for k in range(4):
        if abs(float(np.dot(edges[k], edges[(k + 1) % 4]))) > _RECT_TOL:
            return None
    length = float(np.hypot(*edges[0]))
    width = float(np.hypot(*edges[1]))
    angle = math.atan2(float(edges[0][1]), float(edges[0][0]))
    return polygon_m.mean(axis=0), length, width, angle


def _convex_pieces(polygon_m: FloatArray) -> list[FloatArray]:
    """The polygon itself if convex, else convex pieces: the triangles of a constrained
    triangulation, merged greedily while two neighbours stay convex together."""
    edges = np.roll(polygon_m, -1, axis=0) - polygon_m
    turns = edges[:, 0] * np.roll(edges[:, 1], -1) - edges[:, 1] * np.roll(edges[:, 0], -1)
    if np.all(turns >= -_RECT_TOL) or np.all(turns <= _RECT_TOL):
        return [polygon_m]
    import shapely  # type: ignore[import-untyped, unused-ignore]

    outline = shapely.Polygon(polygon_m)
    pieces = list(shapely.get_parts(shapely.constrained_delaunay_triangles(outline)))
    merged = True
    while merged:
        merged = False
        for i in range(len(pieces)):
            for j in range(i + 1, len(pieces)):
                if pieces[i].intersection(pieces[j]).length <= 0.0:
                    continue  # not sharing an edge
                union = shapely.union(pieces[i], pieces[j])
                if union.geom_type == "Polygon" and union.convex_hull.area - union.area <= 1e-12:
                    pieces[i] = union.convex_hull
                    del pieces[j]
                    merged = True
                    break
            if merged:
                break
    return [np.asarray(p.exterior.coords)[:-1] for p in pieces]


def _inset(piece_m: FloatArray, margin_m: float) -> FloatArray:
    """A convex piece moved in by ``margin_m`` on every side (mitred corners)."""
    import shapely  # type: ignore[import-untyped, unused-ignore]

    inner = shapely.Polygon(piece_m).buffer(-margin_m, join_style="mitre")
    if inner.is_empty or inner.geom_type != "Polygon":
        return piece_m  # thinner than twice the margin: keep it whole
    return np.asarray(inner.exterior.coords)[:-1]


def polygon_bodies(
    pb: Any, client: int, polygon_m: FloatArray, height_m: float, friction: float
) -> list[int]:
    """Static bodies filling an extruded polygon: a box for each rectangular convex piece
    (exact), a convex prism for any other."""
    placed = []
    for piece in _convex_pieces(np.asarray(polygon_m, dtype=np.float64)):
        rect = _rectangle(piece)
        if rect is not None:
            centre, length, width, angle = rect
            shape = pb.createCollisionShape(
                pb.GEOM_BOX,
                halfExtents=[0.5 * length, 0.5 * width, 0.5 * height_m],
                physicsClientId=client,
            )
            placed.append((shape, [float(centre[0]), float(centre[1]), 0.5 * height_m], angle))
            continue
        # pybullet pads a hull by its collision margin: build it that much smaller
        inner = _inset(piece, HULL_MARGIN_M)
        centre = inner.mean(axis=0)
        vertices = [[float(x), float(y), z] for z in (0.0, height_m) for x, y in inner - centre]
        shape = pb.createCollisionShape(pb.GEOM_MESH, vertices=vertices, physicsClientId=client)
        placed.append((shape, [float(centre[0]), float(centre[1]), 0.0], 0.0))
    return [_static_body(pb, client, shape, xyz, yaw, friction) for shape, xyz, yaw in placed]


def cylinder_body(
    pb: Any, client: int, center_m: FloatArray, radius_m: float, height_m: float, friction: float
) -> int:
    """A static upright cylinder."""
    shape = pb.createCollisionShape(
        pb.GEOM_CYLINDER, radius=radius_m, height=height_m, physicsClientId=client
    )
    xyz = [float(center_m[0]), float(center_m[1]), 0.5 * height_m]
    return _static_body(pb, client, shape, xyz, 0.0, friction)


def rover_body(
    pb: Any, client: int, center_m: FloatArray, radius_m: float, height_m: float, friction: float
) -> int:
    """A moving obstacle: a heavy upright cylinder that the backend places on its path and
    sets moving along it before every step (it touches neither the ground nor the scene)."""
    shape = pb.createCollisionShape(
        pb.GEOM_CYLINDER, radius=radius_m, height=height_m, physicsClientId=client
    )
    xyz = [float(center_m[0]), float(center_m[1]), 0.5 * height_m]
    body = pb.createMultiBody(ROVER_MASS_KG, shape, basePosition=xyz, physicsClientId=client)
    pb.setCollisionFilterGroupMask(body, -1, GROUP_SCENE, SCENE_MASK, physicsClientId=client)
    pb.changeDynamics(
        body,
        -1,
        lateralFriction=friction,
        linearDamping=0.0,
        angularDamping=0.0,
        activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING,
        physicsClientId=client,
    )
    return int(body)


def _static_body(
    pb: Any, client: int, shape: int, xyz: list[float], yaw: float, friction: float
) -> int:
    body = pb.createMultiBody(
        0.0,
        shape,
        basePosition=xyz,
        baseOrientation=yaw_quaternion(pb, yaw),
        physicsClientId=client,
    )
    pb.setCollisionFilterGroupMask(body, -1, GROUP_SCENE, SCENE_MASK, physicsClientId=client)
    pb.changeDynamics(body, -1, lateralFriction=friction, physicsClientId=client)
    return int(body)


def bound_polygons(world: World) -> list[FloatArray]:
    """Four slabs just outside the bounds: their inner faces are the world's edges."""
    b, t = world.bounds, _BOUND_THICKNESS_M
    x0, y0, x1, y1 = b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m
    boxes = [
        (x0 - t, y0 - t, x1 + t, y0),
        (x0 - t, y1, x1 + t, y1 + t),
        (x0 - t, y0, x0, y1),
        (x1, y0, x1 + t, y1),
    ]
    return [np.array([[a, c], [bx, c], [bx, d], [a, d]], dtype=np.float64) for a, c, bx, d in boxes]
