"""BulletBackend (``sim=pybullet``): the same robot and world under rigid-body dynamics.

The world file becomes a pybullet scene (walls, closed doorways and polygon obstacles as
extruded boxes or convex prisms, discs as cylinders, moving obstacles as heavy cylinders
set moving along their paths every step, timed changes adding or removing bodies); the
robot is a Khepera-like multibody (:func:`hybridnav.sim.bullet_scene.build_robot`) whose
two wheels are velocity motors with a torque limit.  What is the same as on the kinematic backend, by construction:
the command shaping, the motor model (the spec's lag or acceleration limit sets each
wheel's target speed every substep), the motor and IR noise, and the IR response to the
distance a ray travels.  What physics adds: wheel slip, the body's inertia, the motors'
torque limit and contact forces (the robot is pushed, not projected, off a surface).

One physics client per backend instance, DIRECT (no window) unless ``gui``; it is made at
the first ``reset`` and released by ``close`` (the runtime's callers close in ``finally``).
``reset`` rebuilds the scene in a cleared simulation, so equal seeds give equal arrays
however the backend was used before.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
from collections.abc import Iterator
from types import ModuleType
from typing import Any

import numpy as np

from hybridnav.errors import HybridNavError, check_number
from hybridnav.plugins import sims
from hybridnav.robot.ir import ir_reading
from hybridnav.robot.motors import LAG, MOTOR_MODELS, motor_step, shape_command
from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import FloatArray, Observation, Pose, WheelSpeeds, wrap_angle
from hybridnav.sim import bullet_scene as scene
from hybridnav.sim.checks import check_duration, check_start
from hybridnav.sim.noise import NoiseRows
from hybridnav.world.model import World, WorldChange

INSTALL_HINT = 'sim=pybullet needs pybullet: pip install "hybridnav[bullet]"'
_CONTACT_TOL_M = 1e-4
"""A manifold point closer than this counts as touching (bullet keeps points a little apart)."""


def import_pybullet() -> ModuleType:
    """The pybullet module, or a one-line HybridNavError with the install hint."""
    loaded: ModuleType | None = sys.modules.get("pybullet")
    if loaded is not None:
        return loaded
    try:
        with _silent_stderr():
            # its import prints the build time, a line in every verb's output
            import pybullet
    except ImportError as err:
        raise HybridNavError(INSTALL_HINT) from err
    module: ModuleType = pybullet
    return module


def _flush_c_stdio() -> None:
    # anything C buffered must reach /dev/null while fd 2 still points there
    import ctypes

    with contextlib.suppress(Exception):
        ctypes.CDLL(None).fflush(None)


@contextlib.contextmanager
def _silent_stderr() -> Iterator[None]:
    sys.stderr.flush()
    try:
        saved = os.dup(2)
    except OSError:  # no file descriptor 2 (an embedded interpreter): nothing to silence
        yield
        return
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
            yield
            _flush_c_stdio()
    finally:
        os.dup2(saved, 2)
        os.close(saved)


@sims.register("pybullet")
class BulletBackend:
    """The pybullet simulator of the robot spec's Khepera in a world file's scene.

    Args:
        substep_ms: physics step; must divide every module period (128 ms by default), so
            pybullet's own 1/240 s cannot be used.
        solver_iterations: constraint solver iterations per step (pybullet's default: 50).
        cone_friction: pybullet's friction cone (its default); false uses the cheaper
            pyramid approximation.
        gui: open pybullet's window instead of running headless (DIRECT).
        wall_height_m, obstacle_height_m: extrusion heights of walls and doorways, and of
            static and moving obstacles.
        sensor_height_m: height of the IR rays above the ground.
        max_wheel_torque_nm: the wheel motors' torque limit.
        body_height_m, ground_clearance_m, body_mass_kg, wheel_mass_kg,
            caster_radius_m, com_offset_m: the multibody (see :class:`~hybridnav.sim.bullet_scene.RobotBuild`).
        wheel_friction, caster_friction, body_friction, ground_friction, wall_friction:
            friction coefficients (a contact's is the product of its two bodies').
    """

    def __init__(
        self,
        substep_ms: int = 4,
        solver_iterations: int = 50,
        cone_friction: bool = True,
        gui: bool = False,
        wall_height_m: float = 0.05,
        obstacle_height_m: float = 0.05,
        sensor_height_m: float = 0.015,
        max_wheel_torque_nm: float = 0.01,
        body_height_m: float = 0.03,
        ground_clearance_m: float = 0.002,
        body_mass_kg: float = 0.07,
        wheel_mass_kg: float = 0.005,
        caster_radius_m: float = 0.003,
        com_offset_m: float = 0.005,
        wheel_friction: float = 1.0,
        caster_friction: float = 0.0,
        body_friction: float = 0.2,
        ground_friction: float = 1.0,
        wall_friction: float = 1.0,
    ) -> None:
        if not isinstance(substep_ms, int) or isinstance(substep_ms, bool) or substep_ms <= 0:
            raise HybridNavError(f"sim.substep_ms: must be a positive integer, got {substep_ms!r}")
        check_number("sim.solver_iterations", solver_iterations, gt=0, integer=True)
        for key, value in {
            "wall_height_m": wall_height_m,
            "obstacle_height_m": obstacle_height_m,
            "max_wheel_torque_nm": max_wheel_torque_nm,
            "body_height_m": body_height_m,
            "body_mass_kg": body_mass_kg,
            "wheel_mass_kg": wheel_mass_kg,
            "caster_radius_m": caster_radius_m,
        }.items():
            check_number(f"sim.{key}", value, gt=0.0)
        for key, value in {
            "sensor_height_m": sensor_height_m,
            "ground_clearance_m": ground_clearance_m,
            "com_offset_m": com_offset_m,
            "wheel_friction": wheel_friction,
            "caster_friction": caster_friction,
            "body_friction": body_friction,
            "ground_friction": ground_friction,
            "wall_friction": wall_friction,
        }.items():
            check_number(f"sim.{key}", value, ge=0.0)
        for key, height in (
            ("wall_height_m", wall_height_m),
            ("obstacle_height_m", obstacle_height_m),
        ):
            if sensor_height_m >= height:
                raise HybridNavError(
                    f"sim.sensor_height_m: {sensor_height_m} must be below sim.{key}={height}, "
                    "or the IR rays pass over them"
                )
        if gui and sys.platform.startswith("linux") and not os.environ.get("DISPLAY"):
            # pybullet's GUI calls exit() when it finds no X server: say why, first
            raise HybridNavError(
                "sim.gui: true needs a display, and DISPLAY is not set; "
                "run headless with sim.gui=false"
            )
        self._pb = import_pybullet()
        self.substep_ms = substep_ms
        self.solver_iterations = solver_iterations
        self.cone_friction = bool(cone_friction)
        self.gui = bool(gui)
        self.wall_height_m = float(wall_height_m)
        self.obstacle_height_m = float(obstacle_height_m)
        self.sensor_height_m = float(sensor_height_m)
        self.max_wheel_torque_nm = float(max_wheel_torque_nm)
        self.build = scene.RobotBuild(
            body_height_m=float(body_height_m),
            ground_clearance_m=float(ground_clearance_m),
            body_mass_kg=float(body_mass_kg),
            wheel_mass_kg=float(wheel_mass_kg),
            caster_radius_m=float(caster_radius_m),
            com_offset_m=float(com_offset_m),
            wheel_friction=float(wheel_friction),
            caster_friction=float(caster_friction),
            body_friction=float(body_friction),
            ground_friction=float(ground_friction),
            wall_friction=float(wall_friction),
        )
        self._client: int | None = None
        self._world: World | None = None

    # -- SimBackend -------------------------------------------------------------------------

    def reset(
        self, world: World, robot: RobotSpec, start: Pose, rng: np.random.Generator
    ) -> Observation:
        """Build the scene afresh with the robot at ``start`` at t = 0, and observe."""
        if robot.radius_m - self.build.caster_radius_m * 2.0 <= 0.0:
            raise HybridNavError(
                f"sim.caster_radius_m: a {self.build.caster_radius_m} m caster does not fit under "
                f"a robot of radius {robot.radius_m} m"
            )
        check_start(world, robot, start)
        pb, client = self._pb, self._connect()
        pb.resetSimulation(physicsClientId=client)
        pb.setGravity(0.0, 0.0, -9.81, physicsClientId=client)
        pb.setPhysicsEngineParameter(
            fixedTimeStep=self.substep_ms / 1000.0,
            numSolverIterations=self.solver_iterations,
            numSubSteps=0,
            enableConeFriction=int(self.cone_friction),
            deterministicOverlappingPairs=1,
            physicsClientId=client,
        )
        self._robot = robot
        self._noise = NoiseRows(rng, 2, robot.n_ir)
        self._noise_scale = robot.noise_scale()
        self._motor_model = MOTOR_MODELS[robot.motor_model]
        self._motor = [0.0, 0.0]
        self._t_ms = 0
        self._world = world
        self._reflectance: dict[int, float] = {}
        self._solids: dict[str, list[int]] = {}
        scene.build_ground(pb, client, self.build)
        for k, polygon in enumerate(scene.bound_polygons(world)):
            self._add_polygon(f"bound {k}", polygon, self.wall_height_m, 1.0)
        for k, wall in enumerate(world.walls):
            self._add_polygon(f"wall {k}", wall.polygon_m, self.wall_height_m, wall.ir_reflectance)
        self._sync_solids()
        self._moving: list[tuple[int, Any]] = []
        for m in world.moving_obstacles:
            body = scene.rover_body(
                pb,
                client,
                m.path.position_m(0.0),
                m.radius_m,
                self.obstacle_height_m,
                self.build.wall_friction,
            )
            self._reflectance[body] = m.ir_reflectance
            self._moving.append((body, m.path))
        self._body = scene.build_robot(pb, client, robot, self.build, start)
        self._ray_from = np.empty((robot.n_ir, 3))
        self._ray_to = np.empty((robot.n_ir, 3))
        self._ray_from[:, 2] = self._ray_to[:, 2] = self.sensor_height_m
        self._obs = self._observe(self._noise.take()[1], contact=False, start=start)
        return self._obs

    def advance(self, duration_ms: int, command: WheelSpeeds) -> Observation:
        """Hold ``command`` for ``duration_ms``, stepping the physics every substep."""
        if self._world is None or self._client is None:
            raise RuntimeError("advance() before reset()")
        if duration_ms == 0:
            return self._obs
        check_duration(duration_ms, self.substep_ms)
        pb, client, robot = self._pb, self._client, self._robot
        motor_draws, ir_draws = self._noise.take()
        slip = 1.0 + self._noise_scale * robot.motor_noise_rel * motor_draws
        target = [
            shape_command(c, robot.max_wheel_speed_mps, robot.command_resolution_mps) * float(s)
            for c, s in zip((command.left_mps, command.right_mps), slip, strict=True)
        ]
        n_sub = duration_ms // self.substep_ms
        means = self._wheel_profile(target, n_sub, 1.0 / robot.wheel_radius_m)
        step, drive, velocity = pb.stepSimulation, pb.setJointMotorControlArray, pb.VELOCITY_CONTROL
        body, joints = self._body.body_id, [self._body.left_joint, self._body.right_joint]
        torque = [self.max_wheel_torque_nm, self.max_wheel_torque_nm]
        contact = False
        for k in range(n_sub):
            # the motor model gives the speed each wheel is driven at over this step; the
            # physics decides whether the wheel turns at it and whether the ground follows
            drive(body, joints, velocity, targetVelocities=means[k], forces=torque,
                  physicsClientId=client)  # fmt: skip
            if self._moving:
                self._place_moving(self._t_ms + (k + 1) * self.substep_ms)
            step(client)
            if not contact:
                contact = self._touching()
        self._t_ms += duration_ms
        self._obs = self._observe(ir_draws, contact)
        return self._obs

    def apply(self, change: WorldChange) -> None:
        """Apply a timed change now: add or remove the bodies it concerns."""
        if self._world is None:
            raise RuntimeError("apply() before reset()")
        self._world = self._world.apply(change)
        self._sync_solids()

    def close(self) -> None:
        """Disconnect the physics client; idempotent."""
        client, self._client = self._client, None
        if client is not None:
            # the server may already be gone (a GUI window closed by hand)
            with contextlib.suppress(Exception):
                self._pb.disconnect(physicsClientId=client)

    def __del__(self) -> None:
        # a backend dropped without close() must not leak its physics server
        if getattr(self, "_client", None) is not None:
            self.close()

    def __enter__(self) -> BulletBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def world(self) -> World:
        """The simulated world as it is now (after the changes applied so far)."""
        if self._world is None:
            raise RuntimeError("world before reset()")
        return self._world

    @property
    def client(self) -> int | None:
        """The pybullet physics client id (None before the first reset or after close)."""
        return self._client

    # -- internals ------------------------------------------------------------------------------

    def _wheel_profile(self, target: list[float], n_sub: int, to_wheel: float) -> list[list[float]]:
        """Each substep's mean wheel angular speeds [rad/s] under the motor model; advances it."""
        robot = self._robot
        dt_s = self.substep_ms / 1000.0
        (vl, vr), (tl, tr) = self._motor, target
        means = []
        if self._motor_model == LAG:
            # the lag's exact step (motor_step), unrolled: this runs every physics substep
            decay = math.exp(-dt_s / robot.motor_time_constant_s)
            gain = robot.motor_time_constant_s * (1.0 - decay) / dt_s
            for _ in range(n_sub):
                means.append(
                    [(tl + (vl - tl) * gain) * to_wheel, (tr + (vr - tr) * gain) * to_wheel]
                )
                vl, vr = tl + (vl - tl) * decay, tr + (vr - tr) * decay
        else:
            tau, accel = robot.motor_time_constant_s, robot.max_accel_mps2
            for _ in range(n_sub):
                vl, ml = motor_step(vl, tl, dt_s, self._motor_model, tau, accel)
                vr, mr = motor_step(vr, tr, dt_s, self._motor_model, tau, accel)
                means.append([ml * to_wheel, mr * to_wheel])
        self._motor = [vl, vr]
        return means

    def _connect(self) -> int:
        if self._client is None:
            pb = self._pb
            client = int(pb.connect(pb.GUI if self.gui else pb.DIRECT))
            if client < 0:
                raise HybridNavError("sim: pybullet could not start a physics client")
            self._client = client
        return self._client

    def _add_polygon(self, key: str, polygon_m: FloatArray, height_m: float, refl: float) -> None:
        assert self._client is not None
        bodies = scene.polygon_bodies(
            self._pb, self._client, polygon_m, height_m, self.build.wall_friction
        )
        self._solids[key] = bodies
        self._reflectance.update({b: refl for b in bodies})

    def _remove(self, key: str) -> None:
        for body in self._solids.pop(key, []):
            self._pb.removeBody(body, physicsClientId=self._client)
            self._reflectance.pop(body, None)

    def _sync_solids(self) -> None:
        """Bodies for exactly the closed doorways and the present obstacles of the world."""
        assert self._world is not None
        assert self._client is not None
        for door in self._world.doorways:
            key = f"doorway {door.name}"
            if not door.is_open and key not in self._solids:
                self._add_polygon(key, door.polygon_m, self.wall_height_m, door.ir_reflectance)
            elif door.is_open and key in self._solids:
                self._remove(key)
        for obstacle in self._world.obstacles:
            key = f"obstacle {obstacle.name}"
            if obstacle.present and key not in self._solids:
                if obstacle.shape == "circle":
                    body = scene.cylinder_body(
                        self._pb,
                        self._client,
                        obstacle.center_m,
                        obstacle.radius_m,
                        self.obstacle_height_m,
                        self.build.wall_friction,
                    )
                    self._solids[key] = [body]
                    self._reflectance[body] = obstacle.ir_reflectance
                else:
                    self._add_polygon(
                        key, obstacle.polygon_m, self.obstacle_height_m, obstacle.ir_reflectance
                    )
            elif not obstacle.present and key in self._solids:
                self._remove(key)

    def _place_moving(self, t_ms: int) -> None:
        """Put each moving obstacle on its path, moving at the chord speed to where its path
        has it at ``t_ms``, the end of the coming step."""
        half, dt_s = 0.5 * self.obstacle_height_m, self.substep_ms / 1000.0
        for body, path in self._moving:
            x0, y0 = path.position_m(float(t_ms - self.substep_ms))
            x, y = path.position_m(float(t_ms))
            self._pb.resetBasePositionAndOrientation(
                body, [float(x0), float(y0), half], (0.0, 0.0, 0.0, 1.0),
                physicsClientId=self._client,
            )  # fmt: skip
            # a body with mass and velocity: the contact solver pushes the robot ahead of
            # it, where a teleported static body would first overlap it
            self._pb.resetBaseVelocity(
                body, [float(x - x0) / dt_s, float(y - y0) / dt_s, 0.0], [0.0, 0.0, 0.0],
                physicsClientId=self._client,
            )  # fmt: skip

    def _touching(self) -> bool:
        points = self._pb.getContactPoints(
            bodyA=self._body.body_id, linkIndexA=-1, physicsClientId=self._client
        )
        return any(p[8] < _CONTACT_TOL_M for p in points)

    def _observe(
        self, ir_draws: FloatArray, contact: bool, start: Pose | None = None
    ) -> Observation:
        pb, client, robot = self._pb, self._client, self._robot
        if start is None:
            xyz, quaternion = pb.getBasePositionAndOrientation(
                self._body.body_id, physicsClientId=client
            )
            heading = float(wrap_angle(pb.getEulerFromQuaternion(quaternion)[2]))
            # pybullet reports the base's centre of mass, which sits ahead of the axle
            ahead = self.build.com_offset_m
            pose = Pose(
                float(xyz[0]) - ahead * math.cos(heading),
                float(xyz[1]) - ahead * math.sin(heading),
                heading,
            )
            states = pb.getJointStates(
                self._body.body_id,
                [self._body.left_joint, self._body.right_joint],
                physicsClientId=client,
            )
            wheels = WheelSpeeds(
                states[0][1] * robot.wheel_radius_m, states[1][1] * robot.wheel_radius_m
            )
        else:
            pose, wheels = start, WheelSpeeds(0.0, 0.0)
        origins, directions = robot.ir_rays(pose.x_m, pose.y_m, pose.heading_rad)
        self._ray_from[:, :2] = origins
        self._ray_to[:, :2] = origins + robot.ir_range_m * directions
        hits = pb.rayTestBatch(
            self._ray_from.tolist(),
            self._ray_to.tolist(),
            collisionFilterMask=scene.GROUP_SCENE,
            physicsClientId=client,
        )
        noise = self._noise_scale * robot.ir_noise_rel * ir_draws
        ir = np.empty(robot.n_ir)
        for k, hit in enumerate(hits):
            body = hit[0]
            distance = hit[2] * robot.ir_range_m if body >= 0 else math.inf
            ir[k] = ir_reading(
                distance,
                self._reflectance.get(body, 1.0),
                robot.ir_range_m,
                robot.ir_max_reading,
                float(noise[k]),
            )
        ir.flags.writeable = False
        return Observation(self._t_ms, pose, wheels, ir, bool(contact))
