"""The :class:`~hybridnav.protocols.SimBackend` contract as executable checks.

:func:`check_backend` builds fresh backends from a factory and exercises everything the
runtime relies on: what ``reset`` returns, integer-millisecond time, ``advance(0)`` being a
no-op, rejection of durations that are not a multiple of the substep, determinism under a
seed, an idempotent ``close`` and timed world changes.  A new backend (a physics engine, a
real robot's replay) passes this before it is registered.

Example:
    >>> from hybridnav.sim.contract import check_backend
    >>> from hybridnav.sim.kinematic import KinematicBackend
    >>> check_backend(lambda: KinematicBackend(engine="numpy"))
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from hybridnav.errors import HybridNavError
from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import STOP, Observation, Pose, WheelSpeeds, wrap_angle
from hybridnav.world.geometry import box_polygon, thick_segment_polygon
from hybridnav.world.model import Bounds, Doorway, Wall, World, WorldChange

if TYPE_CHECKING:
    from hybridnav.protocols import SimBackend

RUNTIME_PERIOD_MS = 128
"""The avoidance period every backend's substep must divide."""
_POSE_TOL = 1e-9
_SEEDS = (11, 12)
_N_COMMANDS = 24
_DOOR_NAME = "door"
_DOOR_GAP_M = 0.02
"""How far the default world's ``near_door`` start puts the front sensors from the doorway."""


def contract_world() -> World:
    """The default contract world: a 1 m x 1 m box split by a wall at x = 0.5 with a doorway.

    The wall is 0.01 m thick; its doorway ``door`` spans y in [0.4, 0.6].  The robot starts
    in the west half at (0.25, 0.5) facing east, nothing within IR range.
    """
    thickness = 0.01
    return World(
        name="contract",
        bounds=Bounds(0.0, 0.0, 1.0, 1.0),
        start=Pose(0.25, 0.5, 0.0),
        goal_m=np.array([0.75, 0.5]),
        walls=(
            Wall(thick_segment_polygon(np.array([0.5, 0.0]), np.array([0.5, 0.4]), thickness)),
            Wall(thick_segment_polygon(np.array([0.5, 0.6]), np.array([0.5, 1.0]), thickness)),
        ),
        doorways=(
            Doorway(
                name=_DOOR_NAME,
                polygon_m=box_polygon(np.array([0.5, 0.5]), np.array([thickness, 0.2])),
                center_m=np.array([0.5, 0.5]),
                width_m=0.2,
            ),
        ),
        source="<contract world>",
    )


def check_backend(factory: Callable[[], SimBackend], world: World | None = None) -> None:
    """Check that the backends ``factory()`` builds honour the SimBackend contract.

    Args:
        factory: builds a fresh, unreset backend on every call.
        world: the world to run in (its start must leave the robot clear); defaults to
            :func:`contract_world`, on which the doorway check also verifies that a closed
            doorway is solid for the IR rays.

    Raises:
        AssertionError: naming the first clause of the contract the backend breaks.
    """
    default = world is None
    world = contract_world() if world is None else world
    robot = RobotSpec()
    commands = _commands(robot)

    _check_substep(factory())
    _check_reset(factory, world, robot)
    _check_time(factory, world, robot, commands)
    _check_determinism(factory, world, robot, commands)
    _check_advance_zero(factory, world, robot, commands)
    _check_bad_duration(factory, world, robot)
    _check_reset_again(factory, world, robot, commands)
    _check_close(factory, world, robot)
    _check_doorway(factory, world, robot, near_door=default)


# -- the clauses -------------------------------------------------------------------------------


def _check_substep(sim: SimBackend) -> None:
    substep = getattr(sim, "substep_ms", None)
    _require(
        isinstance(substep, int) and not isinstance(substep, bool) and substep > 0,
        f"substep_ms must be a positive int, got {substep!r}",
    )
    assert isinstance(substep, int)
    _require(
        RUNTIME_PERIOD_MS % substep == 0,
        f"substep_ms={substep} must divide {RUNTIME_PERIOD_MS} ms",
    )
    sim.close()


def _check_reset(factory: Callable[[], SimBackend], world: World, robot: RobotSpec) -> None:
    sim = factory()
    obs = sim.reset(world, robot, world.start, np.random.default_rng(_SEEDS[0]))
    _check_observation(obs, robot, "reset")
    _require(
        obs.t_ms == 0 and isinstance(obs.t_ms, int),
        f"reset: t_ms must be the int 0, got {obs.t_ms!r}",
    )
    _require(
        _pose_distance(obs.pose, world.start) <= _POSE_TOL,
        f"reset: pose {obs.pose} is not the start {world.start}",
    )
    _require(obs.wheels == STOP, f"reset: wheels must be STOP, got {obs.wheels}")
    ir = obs.ir
    try:
        ir[0] = ir[0] + 1.0
    except ValueError:
        pass
    else:
        _require(False, "reset: writing to Observation.ir must raise ValueError (read-only)")
    sim.close()


def _check_advance_zero(
    factory: Callable[[], SimBackend],
    world: World,
    robot: RobotSpec,
    commands: Sequence[tuple[int, WheelSpeeds]],
) -> None:
    plain = factory()
    probed = factory()
    plain.reset(world, robot, world.start, np.random.default_rng(_SEEDS[0]))
    before = probed.reset(world, robot, world.start, np.random.default_rng(_SEEDS[0]))
    after = probed.advance(0, STOP)
    _require(
        _same_observation(before, after),
        f"advance(0, STOP) after reset must return an equal observation: {before} vs {after}",
    )
    half = len(commands) // 2
    expected = _drive(plain, commands)
    got = _drive(probed, commands[:half])
    before = got[-1]
    after = probed.advance(0, STOP)
    _require(
        _same_observation(before, after),
        f"advance(0, STOP) mid-run must return an equal observation: {before} vs {after}",
    )
    got += _drive(probed, commands[half:])
    _require(
        _same_trajectory(expected, got),
        "advance(0, STOP) must change nothing: the trajectory after it differs from that of "
        "a backend that never called it (did it consume noise or move the motors?)",
    )
    plain.close()
    probed.close()


def _check_bad_duration(factory: Callable[[], SimBackend], world: World, robot: RobotSpec) -> None:
    sim = factory()
    sim.reset(world, robot, world.start, np.random.default_rng(_SEEDS[0]))
    substep = sim.substep_ms
    bad = [-substep]
    if substep > 1:
        bad += [1, substep + 1, 2 * substep - 1]
    for duration in bad:
        try:
            sim.advance(duration, STOP)
        except HybridNavError:
            continue
        _require(False, f"advance({duration}) with substep_ms={substep} must raise HybridNavError")
    obs = sim.advance(substep, STOP)
    _require(
        obs.t_ms == substep,
        f"a rejected advance must not move time: t_ms={obs.t_ms} after advance({substep})",
    )
    sim.close()


def _check_time(
    factory: Callable[[], SimBackend],
    world: World,
    robot: RobotSpec,
    commands: Sequence[tuple[int, WheelSpeeds]],
) -> None:
    sim = factory()
    sim.reset(world, robot, world.start, np.random.default_rng(_SEEDS[0]))
    t_ms = 0
    for duration, command in commands:
        obs = sim.advance(duration, command)
        t_ms += duration
        _check_observation(obs, robot, f"advance({duration})")
        _require(
            obs.t_ms == t_ms and isinstance(obs.t_ms, int),
            f"advance({duration}): t_ms must advance by exactly the duration to {t_ms}, "
            f"got {obs.t_ms!r}",
        )
    sim.close()


def _check_determinism(
    factory: Callable[[], SimBackend],
    world: World,
    robot: RobotSpec,
    commands: Sequence[tuple[int, WheelSpeeds]],
) -> None:
    runs = []
    for seed in (_SEEDS[0], _SEEDS[0], _SEEDS[1]):
        sim = factory()
        first = sim.reset(world, robot, world.start, np.random.default_rng(seed))
        runs.append([first, *_drive(sim, commands)])
        sim.close()
    _require(
        _same_trajectory(runs[0], runs[1]),
        "equal seeds and equal commands must give identical poses, IR readings and wheels",
    )
    poses = [np.array([o.pose.as_array() for o in run]) for run in runs]
    irs = [np.array([o.ir for o in run]) for run in runs]
    _require(
        not (np.array_equal(poses[0], poses[2]) and np.array_equal(irs[0], irs[2])),
        "different seeds with noise on must give different poses or IR readings",
    )


def _check_reset_again(
    factory: Callable[[], SimBackend],
    world: World,
    robot: RobotSpec,
    commands: Sequence[tuple[int, WheelSpeeds]],
) -> None:
    fresh = factory()
    first = fresh.reset(world, robot, world.start, np.random.default_rng(_SEEDS[1]))
    expected = [first, *_drive(fresh, commands)]
    used = factory()
    used.reset(world, robot, world.start, np.random.default_rng(_SEEDS[0]))
    _drive(used, commands)
    first = used.reset(world, robot, world.start, np.random.default_rng(_SEEDS[1]))
    got = [first, *_drive(used, commands)]
    _require(
        _same_trajectory(expected, got),
        "reset on a used backend must start over: its run differs from a fresh backend's",
    )
    fresh.close()
    used.close()


def _check_close(factory: Callable[[], SimBackend], world: World, robot: RobotSpec) -> None:
    sim = factory()
    sim.close()
    sim = factory()
    sim.reset(world, robot, world.start, np.random.default_rng(_SEEDS[0]))
    sim.advance(sim.substep_ms, STOP)
    sim.close()
    sim.close()


def _check_doorway(
    factory: Callable[[], SimBackend], world: World, robot: RobotSpec, near_door: bool
) -> None:
    open_doors = [d for d in world.doorways if d.is_open]
    if not open_doors:
        return
    door = open_doors[0]
    start = world.start
    if near_door:
        # the front sensors' rays leave the body disc at x = sqrt(r^2 - y_s^2) < r
        face_x = float(door.polygon_m[:, 0].min())
        start = Pose(face_x - robot.radius_m - _DOOR_GAP_M, float(door.center_m[1]), 0.0)
    sim = factory()
    obs = sim.reset(world, robot, start, np.random.default_rng(_SEEDS[0]))
    substep = sim.substep_ms
    obs = sim.advance(substep, STOP)
    if near_door:
        _require(
            not np.any(obs.ir > 0.0),
            f"an open doorway must not be seen by the IR sensors, got {obs.ir}",
        )
    sim.apply(WorldChange(obs.t_ms, "close", door.name))
    after = sim.advance(substep, STOP)
    _check_observation(after, robot, f"advance after closing doorway {door.name!r}")
    _require(
        after.t_ms == obs.t_ms + substep,
        f"advance after apply(close {door.name!r}): t_ms {after.t_ms} != {obs.t_ms + substep}",
    )
    if near_door:
        front = np.abs(robot.ir_directions_body[:, 1]) < 1e-9
        front &= robot.ir_directions_body[:, 0] > 0.0
        _require(
            bool(np.all(after.ir[front] > 0.0)),
            f"a closed doorway must be solid for the front IR rays, got {after.ir}",
        )
    sim.apply(WorldChange(after.t_ms, "open", door.name))
    sim.advance(substep, STOP)
    sim.close()


# -- helpers -----------------------------------------------------------------------------------


def _require(condition: bool, message: str) -> None:
    if not condition:
        raise AssertionError(f"SimBackend contract: {message}")


def _commands(robot: RobotSpec) -> list[tuple[int, WheelSpeeds]]:
    """A fixed mix of straight runs, turns and spins, each held one avoidance period."""
    rng = np.random.default_rng(2002)
    c_star = robot.max_wheel_speed_mps
    speeds = rng.uniform(-0.5 * c_star, c_star, (_N_COMMANDS, 2))
    speeds[: _N_COMMANDS // 3, 1] = speeds[: _N_COMMANDS // 3, 0]
    return [(RUNTIME_PERIOD_MS, WheelSpeeds.from_array(c)) for c in speeds]


def _drive(sim: SimBackend, commands: Sequence[tuple[int, WheelSpeeds]]) -> list[Observation]:
    return [sim.advance(duration, command) for duration, command in commands]


def _check_observation(obs: Observation, robot: RobotSpec, where: str) -> None:
    _require(isinstance(obs, Observation), f"{where}: must return an Observation, got {obs!r}")
    _require(isinstance(obs.pose, Pose), f"{where}: pose must be a Pose, got {obs.pose!r}")
    _require(
        isinstance(obs.wheels, WheelSpeeds),
        f"{where}: wheels must be WheelSpeeds, got {obs.wheels!r}",
    )
    _require(
        all(math.isfinite(v) for v in (*obs.pose.as_array(), *obs.wheels.as_array())),
        f"{where}: pose and wheels must be finite, got {obs.pose}, {obs.wheels}",
    )
    ir = obs.ir
    _require(isinstance(ir, np.ndarray), f"{where}: ir must be a numpy array, got {type(ir)}")
    _require(
        ir.shape == (robot.n_ir,) and ir.dtype == np.float64,
        f"{where}: ir must be float64 of shape ({robot.n_ir},), got {ir.dtype} {ir.shape}",
    )
    _require(not ir.flags.writeable, f"{where}: ir must be read-only")
    _require(
        bool(np.all((ir >= 0.0) & (ir <= robot.ir_max_reading))),
        f"{where}: ir readings must lie in [0, {robot.ir_max_reading}], got {ir}",
    )
    _require(
        isinstance(obs.contact, bool | np.bool_),
        f"{where}: contact must be a bool, got {obs.contact!r}",
    )


def _pose_distance(a: Pose, b: Pose) -> float:
    return float(
        max(abs(a.x_m - b.x_m), abs(a.y_m - b.y_m), abs(wrap_angle(a.heading_rad - b.heading_rad)))
    )


def _same_observation(a: Observation, b: Observation) -> bool:
    return (
        a.t_ms == b.t_ms
        and a.pose == b.pose
        and a.wheels == b.wheels
        and np.array_equal(a.ir, b.ir)
        and bool(a.contact) == bool(b.contact)
    )


def _same_trajectory(a: Sequence[Observation], b: Sequence[Observation]) -> bool:
    return len(a) == len(b) and all(_same_observation(x, y) for x, y in zip(a, b, strict=True))
