"""Backend parity: the same wheel commands, open loop, on two simulators, and how far apart.

The kinematic backend is the reference; a physics backend (``sim=pybullet``) shares its
command shaping and motor model by construction, so with noise off any difference comes from
what physics adds: wheel slip, the body's inertia, the torque limit and the solver.

* :func:`command_sequences`: named open-loop test sequences (straight, spins, arcs, stop-and-go,
  reverse), each command held 128 ms;
* :class:`RecordingBackend` and :func:`recorded_run`: the commands a navigation run sent to
  its backend, to replay them open loop elsewhere;
* :func:`run_trace` / :func:`compare`: run a sequence on backends from one start and measure
  the differences (:class:`ParityRow`); :func:`parity_table` and :func:`rows_as_dicts` report
  them.

Each command is held for its duration but observed every ``sample_ms`` (by default the least
common multiple of the backends' substeps): splitting an ``advance`` changes nothing on
either backend (the motor state carries over; noise is off), and the fine samples give the
largest difference along the way and the wheel travel to measure slip against.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from hybridnav.errors import HybridNavError
from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import FloatArray, Observation, Pose, WheelSpeeds, wrap_angle

if TYPE_CHECKING:
    from omegaconf import DictConfig

    from hybridnav.protocols import SimBackend
    from hybridnav.runtime.scheduler import RunResult
    from hybridnav.world.model import World, WorldChange

HOLD_MS = 128
"""How long each command of :func:`command_sequences` is held (the avoidance period)."""

Commands = list[tuple[int, WheelSpeeds]]
"""``(duration_ms, command)`` pairs, in the order a backend receives them."""


@dataclass(frozen=True, slots=True)
class Tolerance:
    """How far a backend may drive from the kinematic robot on one comparison."""

    position_mm: float
    heading_deg: float
    wheel_speed_mm_s: float
    slip_pct: float

    def exceeded(self, row: ParityRow) -> list[str]:
        """What ``row`` exceeds, as readable strings (empty: within tolerance)."""
        checks = {
            "max_position_mm": (row.max_position_mm, self.position_mm),
            "max_heading_deg": (row.max_heading_deg, self.heading_deg),
            "max_wheel_speed_mm_s": (row.max_wheel_speed_mm_s, self.wheel_speed_mm_s),
            "slip_pct": (row.slip_pct, self.slip_pct),
        }
        return [
            f"{row.sequence} on {row.backend}: {key} {value:.3f} > {limit}"
            for key, (value, limit) in checks.items()
            if value > limit
        ]


TOLERANCES: dict[str, dict[str, Tolerance]] = {
    # every open-loop sequence of :func:`command_sequences` against the kinematic backend
    "sequences": {
        # measured: 1.07 mm (reverse, 1.6 m), 0.074 deg, 1.88 mm/s, 0.24 % (spins)
        "pybullet": Tolerance(
            position_mm=2.0, heading_deg=0.15, wheel_speed_mm_s=3.0, slip_pct=0.5
        ),
        # measured: 2.79 mm (reverse), 0.91 deg (the 50 mm arc), 3.64 mm/s, 0.49 % (spins)
        "pybullet_fast": Tolerance(
            position_mm=4.0, heading_deg=1.5, wheel_speed_mm_s=6.0, slip_pct=1.0
        ),
    },
    # the classic reacher's noise-free 20 s run through plain_three_rooms, replayed open loop
    "replay": {
        # measured: 0.17 mm, 0.037 deg, 1.31 mm/s, 0.09 %
        "pybullet": Tolerance(
            position_mm=0.4, heading_deg=0.08, wheel_speed_mm_s=2.5, slip_pct=0.2
        ),
        # measured: 1.72 mm, 0.20 deg, 2.55 mm/s, 0.18 %
        "pybullet_fast": Tolerance(
            position_mm=3.5, heading_deg=0.45, wheel_speed_mm_s=5.0, slip_pct=0.4
        ),
    },
}
"""How far a pybullet preset may drive from the kinematic robot, about twice what it does
(``tests/sim/test_parity.py`` holds them; the measurements are beside each)."""


def command_sequences(
    robot: RobotSpec, n_commands: int = 80, hold_ms: int = HOLD_MS
) -> dict[str, Commands]:
    """Named open-loop sequences of ``n_commands`` wheel commands held ``hold_ms`` each.

    Straight ahead at c* and c*/2, in reverse at c*, spins in place both ways at c*, arcs of
    50, 100 and 200 mm radius (left, outer wheel at c*) and 100 mm (right), and stop-and-go:
    blocks of a quarter of the sequence alternately at c* and at rest, which shows the motor
    lag and the braking.
    """
    c = robot.max_wheel_speed_mps
    half_base = 0.5 * robot.wheel_base_m

    def hold(left: float, right: float) -> Commands:
        return [(hold_ms, WheelSpeeds(left, right))] * n_commands

    def arc(radius_m: float, left_turn: bool) -> Commands:
        inner = c * (radius_m - half_base) / (radius_m + half_base)
        return hold(inner, c) if left_turn else hold(c, inner)

    block = max(n_commands // 4, 1)
    stop_go = [
        (hold_ms, WheelSpeeds(c, c) if (k // block) % 2 == 0 else WheelSpeeds(0.0, 0.0))
        for k in range(n_commands)
    ]
    return {
        "straight_full": hold(c, c),
        "straight_half": hold(0.5 * c, 0.5 * c),
        "reverse": hold(-c, -c),
        "spin_left": hold(-c, c),
        "spin_right": hold(c, -c),
        "arc_left_r50mm": arc(0.05, True),
        "arc_left_r100mm": arc(0.10, True),
        "arc_left_r200mm": arc(0.20, True),
        "arc_right_r100mm": arc(0.10, False),
        "stop_go": stop_go,
    }


class RecordingBackend:
    """A :class:`~hybridnav.protocols.SimBackend` that passes everything to ``inner`` and
    keeps the ``(duration_ms, command)`` pairs it was advanced with since the last reset."""

    def __init__(self, inner: SimBackend) -> None:
        self.inner = inner
        self.substep_ms = inner.substep_ms
        self.commands: Commands = []

    def reset(
        self, world: World, robot: RobotSpec, start: Pose, rng: np.random.Generator
    ) -> Observation:
        """Reset ``inner`` and start a new recording."""
        self.commands = []
        return self.inner.reset(world, robot, start, rng)

    def advance(self, duration_ms: int, command: WheelSpeeds) -> Observation:
        """Record the pair, then advance ``inner``."""
        if duration_ms:
            self.commands.append((duration_ms, command))
        return self.inner.advance(duration_ms, command)

    def apply(self, change: WorldChange) -> None:
        """Apply the change to ``inner`` (a replay applies the world's changes itself)."""
        self.inner.apply(change)

    def close(self) -> None:
        """Close ``inner``."""
        self.inner.close()


def compose_config(*overrides: str) -> DictConfig:
    """The ``hnav run`` config composed from the shipped ``conf/`` with ``overrides``."""
    from hybridnav.app.config import compose

    return compose("run", overrides)


def sim_backend(preset: str, **params: Any) -> SimBackend:
    """A backend built from ``conf/sim/<preset>.yaml``, with ``params`` overriding its keys."""
    from hybridnav.app.config import node
    from hybridnav.plugins import sims

    backend: SimBackend = sims.create(
        {**node(compose_config(f"sim={preset}"), "sim"), **params}, where="sim"
    )
    return backend


@dataclass(frozen=True, slots=True, eq=False)
class RecordedRun:
    """What a navigation run sent to its backend, and where it ran.

    Attributes:
        name: the experiment.
        commands: every ``(duration_ms, command)`` pair, in order.
        world, start, robot: the run's world (its timed changes included), start and robot.
        result: the run's own result (outcome, final pose).
    """

    name: str
    commands: Commands
    world: World
    start: Pose
    robot: RobotSpec
    result: RunResult


def recorded_run(
    model: str | Path | None,
    experiment: str = "plain_three_rooms",
    seed: int = 0,
    overrides: Sequence[str] = (),
) -> RecordedRun:
    """Run ``experiment`` on the kinematic backend with noise off and record its commands.

    ``model`` is a trained ``ekm.h5`` (the EKM reacher); None runs the classic reacher.
    """
    from hybridnav.app.build import build_experiment, check_reacher_model
    from hybridnav.app.config import seed_generators
    from hybridnav.runtime.scheduler import Runtime

    reacher = [f"model={Path(model).resolve()}"] if model is not None else ["reacher=classic"]
    cfg = compose_config(
        f"experiment={experiment}",
        "sim=kinematic",
        "robot.noise=false",
        f"seed={seed}",
        *reacher,
        *overrides,
    )
    check_reacher_model(cfg)
    exp = build_experiment(cfg)
    built = exp.runtime
    recording = RecordingBackend(built.sim)
    runtime = Runtime(
        recording,
        built.planner,
        built.reacher,
        built.avoider,
        built.fusion,
        built.robot,
        built.settings,
        built.sensed_map,
        built.recovery,
    )
    (rng,) = seed_generators(seed, 1)
    try:
        result = runtime.run(exp.world, rng, int(cfg.horizon_ms))
    finally:
        recording.close()
    return RecordedRun(
        experiment, list(recording.commands), exp.world, exp.world.start, exp.robot, result
    )


@dataclass(frozen=True, slots=True, eq=False)
class Trace:
    """One backend's open-loop run, sampled every ``sample_ms`` (row 0: after the reset).

    Attributes:
        t_ms: ``(N,)`` sample times [ms].
        pose: ``(N, 3)`` x [m], y [m], heading [rad].
        wheels_mps: ``(N, 2)`` the wheel speeds the backend reports (encoders) [m/s].
        contact: ``(N,)`` whether the robot touched something in the interval before.
    """

    t_ms: npt.NDArray[np.int64]
    pose: FloatArray
    wheels_mps: FloatArray
    contact: npt.NDArray[np.bool_]


def run_trace(
    commands: Iterable[tuple[int, WheelSpeeds]],
    backend: SimBackend,
    world: World,
    start: Pose,
    robot: RobotSpec | None = None,
    sample_ms: int | None = None,
) -> Trace:
    """Reset ``backend`` at ``start`` with noise off and hold each command for its duration.

    Samples every ``sample_ms`` (default: the backend's substep; it must divide every
    duration).  The world's timed changes are applied when their time comes, as the runtime
    applies them.
    """
    robot = replace(robot or RobotSpec(), noise=False)
    step = sample_ms or backend.substep_ms
    changes = sorted(world.changes, key=lambda ch: ch.t_ms)
    obs = backend.reset(world, robot, start, np.random.default_rng(0))
    rows = [obs]
    now_ms = 0
    for duration_ms, command in commands:
        if duration_ms % step:
            raise HybridNavError(
                f"parity: a {duration_ms} ms command is not a multiple of sample_ms={step}"
            )
        for _ in range(duration_ms // step):
            while changes and changes[0].t_ms <= now_ms:
                backend.apply(changes.pop(0))
            rows.append(backend.advance(step, command))
            now_ms += step
    return Trace(
        t_ms=np.array([o.t_ms for o in rows], dtype=np.int64),
        pose=np.array([o.pose.as_array() for o in rows]),
        wheels_mps=np.array([o.wheels.as_array() for o in rows]),
        contact=np.array([o.contact for o in rows], dtype=bool),
    )


def wheel_slip(trace: Trace, wheel_base_m: float, window_ms: int = HOLD_MS) -> tuple[float, float]:
    """``(wheel_travel_m, slip_m)``: how far the wheels' surfaces moved, and by how much
    that differs from how far the ground under each wheel moved, both averaged over the two
    wheels.

    The wheels' surface travel integrates the reported wheel speeds (trapezoids between
    samples); the ground travel of each wheel is what the sampled poses imply along the
    heading for a constant curvature between samples.  Their difference is summed (signed)
    over each ``window_ms`` (a command held) and its size then summed over the windows:
    the physics solver's step-to-step jitter cancels within a window, a slip that lasts
    does not.  Zero slip (the kinematic backend) gives slip_m ~ 0.
    """
    dt_s = np.diff(trace.t_ms) / 1000.0
    surface = 0.5 * (trace.wheels_mps[1:] + trace.wheels_mps[:-1]) * dt_s[:, None]
    turn = wrap_angle(np.diff(trace.pose[:, 2]))
    mid = trace.pose[:-1, 2] + 0.5 * turn
    chord = np.diff(trace.pose[:, :2], axis=0)
    along = chord[:, 0] * np.cos(mid) + chord[:, 1] * np.sin(mid)
    half = 0.5 * turn
    arc = np.ones_like(half)
    bent = np.abs(half) > 1e-9
    arc[bent] = half[bent] / np.sin(half[bent])
    centre = along * arc
    ground = np.stack(
        [centre - 0.5 * wheel_base_m * turn, centre + 0.5 * wheel_base_m * turn], axis=1
    )
    window = (trace.t_ms[1:] - 1) // window_ms
    missed = surface - ground
    slip = sum(float(np.abs(np.bincount(window, weights=missed[:, w])).sum()) for w in range(2))
    return float(np.abs(surface).sum()) / 2.0, slip / 2.0


def path_length_m(trace: Trace) -> float:
    """Distance the robot's centre travelled (sum over the samples) [m]."""
    return float(np.linalg.norm(np.diff(trace.pose[:, :2], axis=0), axis=1).sum())


@dataclass(frozen=True, slots=True)
class ParityRow:
    """How far ``backend`` ended up from ``reference`` on one command sequence.

    Attributes:
        sequence: the sequence's name.
        reference, backend: the two backends' names.
        duration_s: simulated time.
        path_length_m: the reference's path length.
        max_position_mm, final_position_mm: largest and final distance between the robots.
        max_heading_deg, final_heading_deg: largest and final heading difference.
        max_wheel_speed_mm_s: largest difference in either wheel's reported speed.
        wheel_travel_m, slip_mm: the backend's wheel-surface travel and how much of it did
            not move the ground under the wheels (:func:`wheel_slip`).
        slip_pct: ``slip_mm`` as a percentage of ``wheel_travel_m``.
        reference_slip_mm: the same measure on the reference: its floor (0 when exact).
        contact: either robot touched something.
    """

    sequence: str
    reference: str
    backend: str
    duration_s: float
    path_length_m: float
    max_position_mm: float
    final_position_mm: float
    max_heading_deg: float
    final_heading_deg: float
    max_wheel_speed_mm_s: float
    wheel_travel_m: float
    slip_mm: float
    slip_pct: float
    reference_slip_mm: float
    contact: bool

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (floats rounded to what they mean)."""
        return {k: round(v, 4) if isinstance(v, float) else v for k, v in asdict(self).items()}


def compare_traces(
    sequence: str, traces: Mapping[str, Trace], robot: RobotSpec | None = None
) -> ParityRow:
    """The :class:`ParityRow` of two traces sampled at the same times (reference first)."""
    if len(traces) != 2:
        raise HybridNavError(f"parity: compare two backends, got {len(traces)}")
    (ref_name, ref), (name, other) = traces.items()
    if not np.array_equal(ref.t_ms, other.t_ms):
        raise HybridNavError("parity: the two traces were sampled at different times")
    base_m = (robot or RobotSpec()).wheel_base_m
    gap_mm = 1000.0 * np.linalg.norm(ref.pose[:, :2] - other.pose[:, :2], axis=1)
    heading_deg = np.degrees(np.abs(wrap_angle(ref.pose[:, 2] - other.pose[:, 2])))
    travel_m, slip_m = wheel_slip(other, base_m)
    _, ref_slip_m = wheel_slip(ref, base_m)
    return ParityRow(
        sequence=sequence,
        reference=ref_name,
        backend=name,
        duration_s=float(ref.t_ms[-1]) / 1000.0,
        path_length_m=path_length_m(ref),
        max_position_mm=float(gap_mm.max()),
        final_position_mm=float(gap_mm[-1]),
        max_heading_deg=float(heading_deg.max()),
        final_heading_deg=float(heading_deg[-1]),
        max_wheel_speed_mm_s=1000.0 * float(np.abs(ref.wheels_mps - other.wheels_mps).max()),
        wheel_travel_m=travel_m,
        slip_mm=1000.0 * slip_m,
        slip_pct=100.0 * slip_m / travel_m if travel_m > 0.0 else 0.0,
        reference_slip_mm=1000.0 * ref_slip_m,
        contact=bool(ref.contact.any() or other.contact.any()),
    )


def compare(
    commands: Sequence[tuple[int, WheelSpeeds]],
    backends: Mapping[str, SimBackend],
    world: World,
    start: Pose,
    *,
    name: str = "",
    robot: RobotSpec | None = None,
    sample_ms: int | None = None,
) -> ParityRow:
    """Run ``commands`` on two backends (the reference first) with noise off from ``start``.

    ``sample_ms`` defaults to the least common multiple of the backends' substeps.
    """
    step = sample_ms or math.lcm(*(b.substep_ms for b in backends.values()))
    traces = {
        key: run_trace(commands, backend, world, start, robot, step)
        for key, backend in backends.items()
    }
    return compare_traces(name, traces, robot)


def rows_as_dicts(rows: Iterable[ParityRow]) -> list[dict[str, Any]]:
    """The rows as JSON-ready dicts."""
    return [row.as_dict() for row in rows]


def parity_table(rows: Iterable[ParityRow]) -> str:
    """The rows as a Markdown table."""
    lines = [
        "| sequence | backend vs reference | path | max / final position diff "
        "| max / final heading diff | max wheel speed diff | wheel slip |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r.sequence}{' (contact)' if r.contact else ''} | {r.backend} vs {r.reference} "
            f"| {r.path_length_m:.3f} m | {r.max_position_mm:.2f} / {r.final_position_mm:.2f} mm "
            f"| {r.max_heading_deg:.2f} / {r.final_heading_deg:.2f}° "
            f"| {r.max_wheel_speed_mm_s:.2f} mm/s "
            f"| {r.slip_mm:.2f} mm ({r.slip_pct:.2f} %) |"
        )
    return "\n".join(lines)
