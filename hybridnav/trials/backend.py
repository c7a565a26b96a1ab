"""The §3.1 protocol on any simulator backend (``sim=pybullet``), through SimBackend calls.

The compiled loops of :mod:`hybridnav.trials._kernel` are the kinematic model unrolled; a
physics backend cannot be unrolled into them, so :class:`OnBackend` runs the protocol through
a backend's ``reset`` and ``advance``:

- training is the runtime itself (:class:`~hybridnav.runtime.scheduler.Runtime`, run in pieces
  between tests) with the trial's random targets as its checkpoints, each given up after
  ``train_step_cap`` ticks or passed within ``train_tolerance_m``, no avoider, beta = 1 and
  learning on (:func:`training_runtime`).  On the kinematic backend it gives the compiled
  loop's arrays (a test checks it);
- testing (:func:`run_test_on_backend`) follows the compiled test's rules (stop rule, step
  cap, coasting to rest) on a fresh backend from the origin.  The first time within each
  epsilon is taken every ``avoid_period_ms`` (the compiled test takes it every substep), so
  T(epsilon) can come out up to 1/8 step later.

The oracles run here too: they choose commands by predicting with the *kinematic* model
from the backend's measured wheel speeds, so on a physics backend they show what a perfect
model of the kinematic robot achieves on the physical one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NoReturn

import numpy as np

from hybridnav.control.avoid import NoAvoider
from hybridnav.control.ekm import EkmModel, EKMReacher, EkmSettings
from hybridnav.control.fusion import WeightedFusion
from hybridnav.errors import HybridNavError
from hybridnav.protocols import SimBackend
from hybridnav.robot.sensing import sense_checkpoint
from hybridnav.robot.spec import RobotSpec
from hybridnav.runtime.recorder import Recorder
from hybridnav.runtime.rules import RuntimeSettings
from hybridnav.runtime.scheduler import RunResult, Runtime, RuntimeRun
from hybridnav.signals import STOP, Observation, Pose, WheelSpeeds
from hybridnav.trials.arena import Arena
from hybridnav.trials.assessment import ApproachTracker, ReachingMetrics, TargetOutcomes
from hybridnav.trials.protocol import (
    ProtocolSettings,
    TargetSequence,
    TrialStreams,
    oracle_command,
    stop_rule_fires,
    training_targets,
    trial_test_inputs,
)
from hybridnav.world.model import World, WorldChange

ORIGIN = Pose(0.0, 0.0, 0.0)
PINNED_FRACTION = 0.5
"""Warn when the robot touched something in more than this share of a test interval."""
REPORT_EVERY_STEPS = 100
"""How often a trial on a backend reports its steps (about a second of pybullet)."""
_COAST_CHUNKS = 256


def training_runtime(
    model: EkmModel,
    sim: SimBackend,
    robot: RobotSpec,
    protocol: ProtocolSettings,
    streams: TrialStreams,
    reach_period_ms: int,
    avoid_period_ms: int,
) -> Runtime:
    """The runtime that trains ``model`` in place by the §3.1 protocol.

    The trial's targets are the checkpoints, each given up after ``train_step_cap`` ticks;
    no avoider, beta = 1, learning on, commands explored with the trial's exploration stream.
    """
    return Runtime(
        sim,
        TargetSequence(training_targets(streams, protocol)),
        EKMReacher.from_model(model, streams.generator("explore")),
        NoAvoider(),
        WeightedFusion(1.0),
        robot,
        RuntimeSettings(
            reach_period_ms=reach_period_ms,
            avoid_period_ms=avoid_period_ms,
            checkpoint_tolerance_m=protocol.train_tolerance_m,
            goal_tolerance_m=protocol.train_tolerance_m,
            checkpoint_step_cap=protocol.train_step_cap,
            no_progress_ms=0,  # the targets are the plan: never ask for another
            learn=True,
        ),
    )


def train_in_runtime(
    model: EkmModel,
    robot: RobotSpec,
    world: World,
    protocol: ProtocolSettings,
    streams: TrialStreams,
    steps: int,
    sim: SimBackend | None = None,
    periods: RuntimeSettings | None = None,
) -> RunResult:
    """``steps`` training steps of ``model`` (in place) by the runtime, every event recorded.

    The reference the compiled training loop is tested against; ``sim`` defaults to the
    kinematic backend, ``periods`` (the module periods) to the runtime's defaults.
    """
    from hybridnav.sim.kinematic import KinematicBackend

    p = periods or RuntimeSettings()
    runtime = training_runtime(
        model,
        sim or KinematicBackend(),
        robot,
        protocol,
        streams,
        p.reach_period_ms,
        p.avoid_period_ms,
    )
    return runtime.run(world, streams.generator("run"), steps * p.reach_period_ms, start=ORIGIN)


class _Discard(Recorder):
    """A recorder that keeps nothing: a training run's events are not wanted."""

    def record(self, row: tuple[float, ...], ir: Any) -> None:
        """Drop the row."""


class _ContactWatch:
    """A backend wrapper that notes whether the body touched anything since it was asked."""

    def __init__(self, inner: SimBackend) -> None:
        self.inner = inner
        self.substep_ms = inner.substep_ms
        self.touched = False

    def reset(
        self, world: World, robot: RobotSpec, start: Pose, rng: np.random.Generator
    ) -> Observation:
        return self.inner.reset(world, robot, start, rng)

    def advance(self, duration_ms: int, command: WheelSpeeds) -> Observation:
        obs = self.inner.advance(duration_ms, command)
        self.touched |= obs.contact
        return obs

    def apply(self, change: WorldChange) -> None:
        self.inner.apply(change)

    def close(self) -> None:
        self.inner.close()


@dataclass(frozen=True, slots=True, eq=False)
class OnBackend:
    """A simulator backend as a :class:`~hybridnav.trials.engine.Testbed`.

    Attributes:
        sim_params: the backend's plugin parameters (with ``name``); every trial and every
            test builds its own backend from them.
        robot, world: the robot spec and the (obstacle-free) training world.
        arena: the kinematic model packed (its rest-point prediction and the oracles use it).
    """

    sim_params: dict[str, Any]
    robot: RobotSpec
    world: World
    arena: Arena

    @property
    def sim(self) -> str:
        """The backend's plugin name."""
        return str(self.sim_params["name"])

    @property
    def label(self) -> str:
        """How progress lines name the backend."""
        return f" on {self.sim}"

    def backend(self) -> SimBackend:
        """A fresh backend of the configured kind."""
        from hybridnav.plugins import sims

        return sims.create(self.sim_params)  # type: ignore[no-any-return]

    def engine(
        self, model: EkmModel, protocol: ProtocolSettings, streams: TrialStreams
    ) -> BackendEngine:
        """An engine training ``model`` in place from step 0 (its backend built when first used)."""
        return BackendEngine(self, model, protocol, streams)

    def resume(
        self,
        path: str,
        fingerprint: str,
        settings: EkmSettings,
        protocol: ProtocolSettings,
        streams: TrialStreams,
    ) -> BackendEngine:
        """Never: a physics state is not checkpointed."""
        refuse_resume(self.sim)


def refuse_resume(sim: str) -> NoReturn:
    """The one-line refusal of ``resume=`` on a backend."""
    raise HybridNavError(
        f"resume: trials on the {sim} backend cannot be resumed (a physics state is not "
        "checkpointed); train again, or fine-tune a saved model with init_model=PATH"
    )


class BackendEngine:
    """One trial through a backend's calls (an :class:`~hybridnav.trials.engine.Engine`)."""

    def __init__(
        self, testbed: OnBackend, model: EkmModel, protocol: ProtocolSettings, streams: TrialStreams
    ) -> None:
        self.testbed = testbed
        self.model = model
        self.protocol = protocol
        self.streams = streams
        self.steps_done = 0
        self.curve_steps: list[int] = []
        self.curve: list[ReachingMetrics] = []
        self.contact_steps = 0
        """Training steps during which the body touched something."""
        self._sim: _ContactWatch | None = None
        self._run: RuntimeRun | None = None

    def _started(self) -> tuple[_ContactWatch, RuntimeRun]:
        if self._sim is None or self._run is None:
            t = self.testbed
            self._sim = _ContactWatch(t.backend())
            runtime = training_runtime(
                self.model,
                self._sim,
                t.robot,
                self.protocol,
                self.streams,
                t.arena.reach_period_ms,
                t.arena.chunk_ms,
            )
            # the runtime's split of the trial's run stream: simulator, then sensing
            self._run = runtime.start(
                t.world, self.streams.generator("run"), _Discard(t.robot.n_ir), ORIGIN
            )
        return self._sim, self._run

    def train_until(self, step: int, on_steps: Callable[[int], None] | None = None) -> list[str]:
        """Train up to ``step``, one tick at a time; a warning if the robot was pinned."""
        sim, run = self._started()
        reach_ms = self.testbed.arena.reach_period_ms
        since, touched = self.steps_done, self.contact_steps
        while self.steps_done < step:
            sim.touched = False
            if run.advance_to((self.steps_done + 1) * reach_ms):
                # the last of the trial's targets reached: nothing is left to learn from
                self.steps_done = step
                break
            self.contact_steps += sim.touched
            self.steps_done += 1
            if on_steps is not None and (
                self.steps_done % REPORT_EVERY_STEPS == 0 or self.steps_done == step
            ):
                on_steps(self.steps_done)
        pinned = self.contact_steps - touched
        if step <= since or pinned <= PINNED_FRACTION * (step - since):
            return []
        return [
            f"warning: trial {self.streams.trial} was against a surface in "
            f"{pinned / (step - since):.0%} of steps {since}-{step}: a robot pushing a wall with "
            "both tyres slipping cannot turn away, and what it learns there is not its free "
            "motion; train in a world it cannot reach the walls of (world=open_field_large)"
        ]

    def test(self, reacher: str = "ekm") -> TargetOutcomes:
        """The §3.1 test on a fresh backend."""
        return run_test_on_backend(self.model, self.testbed, self.protocol, self.streams, reacher)

    def close(self) -> None:
        """Release the training backend."""
        if self._sim is not None:
            self._sim.close()


def _distance_m(target: np.ndarray, pose: Pose) -> float:
    return float(np.hypot(*(target - pose.xy_m)))


def run_test_on_backend(
    model: EkmModel,
    where: OnBackend,
    protocol: ProtocolSettings,
    streams: TrialStreams,
    reacher: str = "ekm",
) -> TargetOutcomes:
    """One §3.1 test of ``model`` (or an oracle) on a fresh backend, learning off."""
    targets, motor_rng, sense = trial_test_inputs(protocol, streams)
    arena, eps = where.arena, np.array(protocol.epsilons_m)
    out = TargetOutcomes.empty(len(targets), len(eps))
    reach_ms = arena.chunks_per_step * arena.chunk_ms
    sim = where.backend()
    try:
        obs = sim.reset(where.world, where.robot, ORIGIN, motor_rng)
        row = 0
        previous = np.zeros(2)
        for i, target in enumerate(targets):
            tracker = ApproachTracker(_distance_m(target, obs.pose), eps, arena.chunks_per_step)
            out.legs_m[i] = float(np.hypot(*(target - previous)))
            previous = target
            n_ticks, capped = 0, False
            while True:
                pose = obs.pose
                u_p = sense_checkpoint(pose, target, where.robot, sense[row])
                alpha, d = u_p.alpha_rad, u_p.d_m
                row += 1
                body_x, body_y = d * math.cos(alpha), d * math.sin(alpha)
                wheels = obs.wheels
                if stop_rule_fires(
                    protocol.stop_rule,
                    alpha,
                    d,
                    wheels.left_mps,
                    wheels.right_mps,
                    arena.robot,
                    protocol.stop_radius_m,
                ):
                    break
                if n_ticks >= protocol.test_step_cap:
                    capped = True
                    break
                if reacher == "ekm":
                    command = model.command(u_p)
                else:
                    left, right = oracle_command(
                        obs.wheels.as_array(),
                        body_x,
                        body_y,
                        arena.robot,
                        reach_ms,
                        4 * arena.substep_ms,
                        protocol.oracle_grid,
                        reacher == "oracle_forward",
                    )
                    command = WheelSpeeds(left, right)
                n_ticks += 1
                for _ in range(arena.chunks_per_step):
                    obs = sim.advance(arena.chunk_ms, command)
                    tracker.track(_distance_m(target, obs.pose))
            for _ in range(_COAST_CHUNKS):
                if (
                    max(abs(obs.wheels.left_mps), abs(obs.wheels.right_mps))
                    < protocol.stop_speed_mps
                ):
                    break
                obs = sim.advance(arena.chunk_ms, STOP)
                tracker.track(_distance_m(target, obs.pose))
            out.final_m[i] = float(np.hypot(*(target - obs.pose.xy_m)))
            out.closest_m[i] = tracker.best_m
            out.first_steps[i] = tracker.first_steps
            out.ticks[i] = n_ticks
            out.capped[i] = float(capped)
    finally:
        sim.close()
    return out
