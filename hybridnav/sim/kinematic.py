"""KinematicBackend: the fast default simulator.

A differential-drive robot with lagged or acceleration-limited motors, integrated exactly
over fixed substeps; a disc that never enters a wall or obstacle (with ``contact: slide`` it
keeps the part of a move along the surface, with ``contact: stop`` it halts there; either way
the contact is reported); IR by ray casting against walls and static and moving obstacles.
The hot loop runs compiled (``engine: numba``) or as the vectorised numpy reference
(``engine: numpy``, about 100x slower); a test checks that the two agree.
"""

from __future__ import annotations

from types import ModuleType
from typing import Literal

import numpy as np

from hybridnav.errors import HybridNavError
from hybridnav.plugins import sims
from hybridnav.robot.ir import ir_reading
from hybridnav.robot.kinematics import drive_step
from hybridnav.robot.motors import MOTOR_MODELS, motor_step, shape_command
from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import FloatArray, Observation, Pose, WheelSpeeds, wrap_angle
from hybridnav.sim.checks import check_duration, check_start
from hybridnav.sim.noise import NoiseRows
from hybridnav.sim.params import (
    P_IR_MAX,
    P_IR_NOISE,
    P_IR_RANGE,
    P_MOTOR_MODEL,
    P_MOTOR_NOISE,
)
from hybridnav.world.geometry import SolidGeometry, ray_cast, solid_geometry
from hybridnav.world.model import World, WorldChange

_TOL_M = 1e-9
_KERNELS: ModuleType | None = None


def _kernels() -> ModuleType:
    # numba loads (and compiles, on a cold cache) only when a compiled backend first runs
    global _KERNELS
    if _KERNELS is None:
        from hybridnav.sim import kernel

        _KERNELS = kernel
    return _KERNELS


def moving_array(world: World) -> FloatArray:
    """Moving obstacles as ``(M, 7)`` rows: path centre x, y [m], path radius [m], signed
    angular speed [rad/s], phase [rad], disc radius [m], IR reflectance."""
    rows = [
        (
            *m.path.center_m,
            m.path.radius_m,
            m.path.angular_speed_rad_s * (1.0 if m.path.anticlockwise else -1.0),
            m.path.phase_rad,
            m.radius_m,
            m.ir_reflectance,
        )
        for m in world.moving_obstacles
    ]
    return np.array(rows, dtype=np.float64).reshape(-1, 7)


def moving_circles(moving: FloatArray, t_s: float) -> FloatArray:
    """Where the moving discs are at ``t_s``: ``(M, 3)`` rows ``(x, y, radius)`` [m]."""
    angle = moving[:, 4] + moving[:, 3] * t_s
    x = moving[:, 0] + moving[:, 2] * np.cos(angle)
    y = moving[:, 1] + moving[:, 2] * np.sin(angle)
    return np.stack([x, y, moving[:, 5]], axis=1)


def packed_robot(robot: RobotSpec, contact: str) -> FloatArray:
    """The robot as the compiled kernel reads it: its scalar parameters, in the order of the
    ``P_*`` indices of :mod:`hybridnav.sim.params` (compiled loops built on the kinematic model
    share it: :mod:`hybridnav.trials._kernel`)."""
    noise = robot.noise_scale()
    return np.array(
        [
            MOTOR_MODELS[robot.motor_model],
            robot.motor_time_constant_s,
            robot.max_accel_mps2,
            robot.wheel_base_m,
            robot.radius_m,
            1.0 if contact == "slide" else 0.0,
            robot.max_wheel_speed_mps,
            robot.command_resolution_mps,
            robot.ir_range_m,
            robot.ir_max_reading,
            noise * robot.motor_noise_rel,
            noise * robot.ir_noise_rel,
        ],
        dtype=np.float64,
    )


@sims.register("kinematic")
class KinematicBackend:
    """The default 2-D kinematic simulator.

    Args:
        substep_ms: integration step; must divide every module period (128 ms by default).
        contact: ``slide`` keeps the tangential part of a move that hits a surface; ``stop``
            drops the whole move.
        engine: ``numba`` (compiled loop) or ``numpy`` (vectorised reference, slower).
    """

    def __init__(
        self,
        substep_ms: int = 8,
        contact: Literal["slide", "stop"] = "slide",
        engine: Literal["numba", "numpy"] = "numba",
    ) -> None:
        if not isinstance(substep_ms, int) or isinstance(substep_ms, bool) or substep_ms <= 0:
            raise HybridNavError(f"sim.substep_ms: must be a positive integer, got {substep_ms!r}")
        if contact not in ("slide", "stop"):
            raise HybridNavError(f"sim.contact: must be 'slide' or 'stop', got {contact!r}")
        if engine not in ("numba", "numpy"):
            raise HybridNavError(f"sim.engine: must be 'numba' or 'numpy', got {engine!r}")
        self.substep_ms = substep_ms
        self.contact = contact
        self.engine = engine
        self._world: World | None = None
        self._start_checked: tuple[object, ...] | None = None
        self._geometry_of: (
            tuple[World, tuple[SolidGeometry, FloatArray, FloatArray, FloatArray]] | None
        ) = None

    # -- SimBackend -------------------------------------------------------------------------

    def reset(
        self, world: World, robot: RobotSpec, start: Pose, rng: np.random.Generator
    ) -> Observation:
        """Place the robot at ``start`` at t = 0; the start must leave the body clear."""
        self._robot = robot
        self._noise = NoiseRows(rng, 2, robot.n_ir)
        self._params = packed_robot(robot, self.contact)
        self._rays = np.hstack([robot.ir_origins_body_m, robot.ir_directions_body])
        self._state = np.array([start.x_m, start.y_m, start.heading_rad, 0.0, 0.0])
        self._t_ms = 0
        self._set_world(world)
        checked = (world, start.x_m, start.y_m, robot.radius_m)
        if checked != self._start_checked:
            check_start(world, robot, start, self._geometry)
            # many seeds start from the same pose in the same world: check it once
            self._start_checked = checked
        self._ir = np.zeros(robot.n_ir)
        self._read_ir(self._noise.take()[1], 0.0)
        self._obs = self._observation(contact=False)
        return self._obs

    def advance(self, duration_ms: int, command: WheelSpeeds) -> Observation:
        """Hold ``command`` for ``duration_ms`` and observe at the end."""
        if self._world is None:
            raise RuntimeError("advance() before reset()")
        if duration_ms == 0:
            return self._obs
        check_duration(duration_ms, self.substep_ms)
        n_sub = duration_ms // self.substep_ms
        dt_s, t0_s = self.substep_ms / 1000.0, self._t_ms / 1000.0
        motor_draws, ir_draws = self._noise.take()
        if self.engine == "numba":
            self._ir = np.empty(self._robot.n_ir)
            contact = _kernels().step_kernel(
                self._state,
                command.left_mps,
                command.right_mps,
                n_sub,
                dt_s,
                t0_s,
                self._params,
                self._segments,
                self._circles,
                self._moving,
                self._rays,
                motor_draws,
                ir_draws,
                self._ir,
            )
        else:
            contact = self._advance_numpy(command, motor_draws, n_sub, dt_s, t0_s)
            self._read_ir(ir_draws, t0_s + n_sub * dt_s)
        self._t_ms += duration_ms
        self._obs = self._observation(bool(contact))
        return self._obs

    def apply(self, change: WorldChange) -> None:
        """Apply a timed change to the simulated world now."""
        if self._world is None:
            raise RuntimeError("apply() before reset()")
        self._set_world(self._world.apply(change))

    def close(self) -> None:
        """Nothing to release; idempotent."""

    @property
    def world(self) -> World:
        """The simulated world as it is now (after the changes applied so far)."""
        if self._world is None:
            raise RuntimeError("world before reset()")
        return self._world

    # -- state --------------------------------------------------------------------------------

    def _set_world(self, world: World) -> None:
        self._world = world
        if self._geometry_of is not None and self._geometry_of[0] is world:
            # every reset of a seed sweep passes the same world: flatten it once
            self._geometry, self._segments, self._circles, self._moving = self._geometry_of[1]
            return
        g: SolidGeometry = solid_geometry(world)
        self._geometry = g
        self._segments = np.ascontiguousarray(
            np.hstack([g.segments, g.segment_reflectance[:, None]])
        )
        self._circles = np.ascontiguousarray(np.hstack([g.circles, g.circle_reflectance[:, None]]))
        self._moving = moving_array(world)
        self._geometry_of = (world, (g, self._segments, self._circles, self._moving))

    def _observation(self, contact: bool) -> Observation:
        ir = self._ir
        ir.flags.writeable = False
        x, y, heading, left, right = self._state.tolist()
        return Observation(self._t_ms, Pose(x, y, heading), WheelSpeeds(left, right), ir, contact)

    def _read_ir(self, ir_draws: FloatArray, t_s: float) -> None:
        self._ir = np.empty(self._robot.n_ir)
        if self.engine == "numba":
            p = self._params
            _kernels().ir_kernel(
                self._state,
                self._rays[:, :2],
                self._rays[:, 2:],
                t_s,
                self._segments[:, :4],
                self._segments[:, 4],
                self._circles[:, :3],
                self._circles[:, 3],
                self._moving,
                p[P_IR_RANGE],
                p[P_IR_MAX],
                p[P_IR_NOISE] * ir_draws,
                self._ir,
            )
        else:
            self._ir_numpy(ir_draws, t_s)

    # -- numpy reference engine ---------------------------------------------------------------

    def _nearest(
        self, x: float, y: float, t_s: float, with_moving: bool = True
    ) -> tuple[float, float, float]:
        """Smallest surface distance from (x, y) and the unit normal away from that surface.

        ``with_moving=False`` looks at the static solids only.
        """
        seg = self._geometry.segments
        a, e = seg[:, 0:2], seg[:, 2:4] - seg[:, 0:2]
        p = np.array([x, y])
        t = np.clip(np.sum((p - a) * e, axis=1) / np.maximum(np.sum(e * e, axis=1), 1e-24), 0, 1)
        discs = self._geometry.circles
        if with_moving:
            discs = np.vstack([discs, moving_circles(self._moving, t_s)])
        offset = np.vstack([p - (a + t[:, None] * e), p - discs[:, :2]])
        norm = np.linalg.norm(offset, axis=1)
        dist = norm - np.concatenate([np.zeros(len(seg)), discs[:, 2]])
        i = int(np.argmin(dist))
        normal = offset[i] / max(norm[i], 1e-12)
        return float(dist[i]), float(normal[0]), float(normal[1])

    def _push_out(self, t_s: float) -> bool:
        """A moving obstacle that runs into the robot pushes it, unless a wall is in the way."""
        state, r = self._state, self._robot.radius_m
        pushed = False
        for cx, cy, radius in moving_circles(self._moving, t_s):
            offset = state[:2] - (cx, cy)
            centre = float(np.linalg.norm(offset))
            depth = r + radius - centre
            if depth > 0.0:
                pushed = True
                moved = state[:2] + depth * offset / max(centre, 1e-12)
                x, y = float(moved[0]), float(moved[1])
                if self._nearest(x, y, t_s, with_moving=False)[0] >= r - _TOL_M:
                    state[:2] = moved
        return pushed

    def _advance_numpy(
        self, command: WheelSpeeds, motor_draws: FloatArray, n_sub: int, dt_s: float, t0_s: float
    ) -> bool:
        robot, state, p = self._robot, self._state, self._params
        slip = 1.0 + p[P_MOTOR_NOISE] * motor_draws
        target = [
            shape_command(c, robot.max_wheel_speed_mps, robot.command_resolution_mps) * s
            for c, s in zip((command.left_mps, command.right_mps), slip, strict=True)
        ]
        model, tau, accel, r = (
            int(p[P_MOTOR_MODEL]),
            robot.motor_time_constant_s,
            robot.max_accel_mps2,
            robot.radius_m,
        )
        contact = False
        for k in range(n_sub):
            t_s = t0_s + (k + 1) * dt_s
            left, mean_left = motor_step(state[3], target[0], dt_s, model, tau, accel)
            right, mean_right = motor_step(state[4], target[1], dt_s, model, tau, accel)
            if len(self._moving) and self._push_out(t_s):
                contact = True
            x, y, heading = drive_step(
                state[0], state[1], state[2], mean_left, mean_right, dt_s, robot.wheel_base_m
            )
            dist = self._nearest(x, y, t_s)[0]
            if dist >= r - _TOL_M:
                state[0], state[1] = x, y
            else:
                contact = True
                # the normal where the robot is now: a move along the tangent of a flat face
                # or of a corner's circle never gets closer to it
                here, nx, ny = self._nearest(state[0], state[1], t_s)
                into = (x - state[0]) * nx + (y - state[1]) * ny
                if dist > here:
                    # already overlapping (a doorway closed on it): let it back out
                    state[0], state[1] = x, y
                elif self.contact == "slide" and into < 0.0:
                    sx, sy = x - into * nx, y - into * ny
                    if self._nearest(sx, sy, t_s)[0] >= r - _TOL_M:
                        state[0], state[1] = sx, sy
            state[2] = heading
            state[3], state[4] = left, right
        state[2] = wrap_angle(float(state[2]))
        return contact

    def _ir_numpy(self, ir_draws: FloatArray, t_s: float) -> None:
        robot = self._robot
        x, y, heading = self._state[:3]
        origins, directions = robot.ir_rays(x, y, heading)
        discs = moving_circles(self._moving, t_s)
        dist, refl = ray_cast(origins, directions, self._geometry, discs, self._moving[:, 6])
        noise = self._params[P_IR_NOISE] * ir_draws
        for k in range(robot.n_ir):
            self._ir[k] = ir_reading(
                float(dist[k]),
                float(refl[k]),
                robot.ir_range_m,
                robot.ir_max_reading,
                float(noise[k]),
            )
