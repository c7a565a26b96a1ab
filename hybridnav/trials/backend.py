"""The §3.1 protocol on any simulator backend (``sim=pybullet``), through SimBackend calls.

The compiled loops of :mod:`hybridnav.trials._kernel` are the kinematic model
unrolled; a physics backend cannot be unrolled into them, so here the same rules drive a
backend's ``reset``/``advance``:

- training (:class:`BackendTrainer`) is the runtime's training run (what
  :func:`~hybridnav.trials.compiled.train_in_runtime` does) written as a loop that can stop
  at every test step and go on: a tick senses the target, gives it up after
  ``train_step_cap`` ticks or passes it within ``train_tolerance_m``, commands c_p with
  exploration, holds it for ``reach_period_ms`` in ``avoid_period_ms`` pieces and, at the
  next tick, learns from the move.  It draws every random number as the runtime does, so on
  the kinematic backend it gives the compiled loop's arrays (a test checks it);
- testing (:func:`run_test_on_backend`) is :func:`~hybridnav.trials.assessment.run_test`'s
  rules (stop rule, step cap, coasting to rest), on a fresh backend from the origin.  The
  first time within each epsilon is taken every ``avoid_period_ms`` (the compiled test takes
  it every substep), so T(epsilon) can come out up to 1/8 step later.

The oracles run here too: they choose commands by predicting with the *kinematic* model
from the backend's measured wheel speeds, so on a physics backend they show what a perfect
model of the kinematic robot achieves on the physical one.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hybridnav.control.ekm import EkmModel, EKMReacher, EkmSettings
from hybridnav.protocols import SimBackend
from hybridnav.robot.sensing import sense_checkpoint
from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import (
    STOP,
    Observation,
    Pose,
    WheelSpeeds,
    egocentric,
)
from hybridnav.trials.assessment import (
    Evaluation,
    ReachingMetrics,
    TargetOutcomes,
    evaluation_of,
    tested,
    trial_test_inputs,
)
from hybridnav.trials.compiled import TrialOutcome, training_targets
from hybridnav.trials.protocol import (
    Arena,
    ProtocolSettings,
    TrialStreams,
    parallel_map,
)
from hybridnav.world.model import World

ORIGIN = Pose(0.0, 0.0, 0.0)
PINNED_FRACTION = 0.5
"""Warn when the robot touched something in more than this share of a test interval."""
_COAST_CHUNKS = 256


@dataclass(frozen=True, slots=True, eq=False)
class BackendArena:
    """A backend to build (by its config) and what the protocol needs of robot and world.

    Attributes:
        sim_params: the ``sim`` config node; every trial and test builds its own backend.
        robot, world: the robot spec and the (obstacle-free) training world.
        arena: the kinematic model packed (its rest-point prediction and the oracles use it).
    """

    sim_params: dict[str, Any]
    robot: RobotSpec
    world: World
    arena: Arena

    def backend(self) -> SimBackend:
        """A fresh backend of the configured kind."""
        from hybridnav.plugins import sims

        return sims.create(self.sim_params)  # type: ignore[no-any-return]

    @property
    def name(self) -> str:
        """The backend's plugin name."""
        return str(self.sim_params["name"])


class BackendTrainer:
    """One training trial's run on a backend, resumable at any step (while the object lives).

    Args:
        model: trained in place.
        sim: a fresh backend, reset here at the origin; closed by :meth:`close`.
        robot, world: what is simulated.
        protocol: the §3.1 rules.
        streams: the trial's random streams.
        chunk_ms, chunks_per_step: the avoidance period and reach ticks per step.
    """

    def __init__(
        self,
        model: EkmModel,
        sim: SimBackend,
        robot: RobotSpec,
        world: World,
        protocol: ProtocolSettings,
        streams: TrialStreams,
        chunk_ms: int,
        chunks_per_step: int,
    ) -> None:
        self.model = model
        self.sim = sim
        self.robot = robot
        self.protocol = protocol
        self.chunk_ms = chunk_ms
        self.chunks_per_step = chunks_per_step
        # the runtime's split: one generator for the simulator, one for sensing
        sim_rng, self._sense_rng = streams.generator("run").spawn(2)
        self.reacher = EKMReacher.from_model(model, streams.generator("explore"))
        self.targets = training_targets(streams, protocol)
        self.obs: Observation = sim.reset(world, robot, ORIGIN, sim_rng)
        self.steps_done = 0
        self._target = 0
        self._ticks = 0
        self._last_pose: Pose | None = None
        self._c_p = STOP
        self.contact_steps = 0
        """Steps during which the body touched something."""

    def train_until(self, step: int) -> None:
        """Train up to ``step`` ticks in all."""
        protocol, targets, last = self.protocol, self.targets, len(self.targets) - 1
        while self.steps_done < step:
            pose = self.obs.pose
            if self._last_pose is not None:
                self.reacher.self_organise(egocentric(self._last_pose, pose.xy_m), self._c_p)
            self._last_pose = pose
            while True:
                if self._ticks >= protocol.train_step_cap and self._target < last:
                    self._target += 1
                    self._ticks = 0
                    continue
                u_p = sense_checkpoint(
                    pose, targets[self._target], self.robot, self._sense_rng.standard_normal(2)
                )
                if u_p.d_m >= protocol.train_tolerance_m or self._target == last:
                    break
                self._target += 1
                self._ticks = 0
            self._c_p = self.reacher.command(u_p)
            self._ticks += 1
            touched = False
            for _ in range(self.chunks_per_step):
                self.obs = self.sim.advance(self.chunk_ms, self._c_p)
                touched |= self.obs.contact
            self.contact_steps += touched
            self.steps_done += 1

    def close(self) -> None:
        """Release the backend."""
        self.sim.close()


def run_test_on_backend(
    model: EkmModel,
    where: BackendArena,
    protocol: ProtocolSettings,
    streams: TrialStreams,
    reacher: str = "ekm",
) -> TargetOutcomes:
    """One §3.1 test of ``model`` (or an oracle) on a fresh backend, learning off."""
    from hybridnav.trials import _kernel as kernel

    targets, motor_rng, sense = trial_test_inputs(protocol, streams)
    arena, eps = where.arena, np.array(protocol.epsilons_m)
    out = TargetOutcomes.empty(len(targets), len(eps))
    reach_ms = arena.chunks_per_step * arena.chunk_ms
    state = np.zeros(kernel.N_STATE)
    sim = where.backend()
    try:
        obs = sim.reset(where.world, where.robot, ORIGIN, motor_rng)
        row = 0
        previous = np.zeros(2)
        for i, target in enumerate(targets):
            tracker = _Tracker(target, obs.pose, eps, arena.chunks_per_step)
            out.legs_m[i] = float(np.hypot(*(target - previous)))
            previous = target
            n_ticks, capped = 0, False
            while True:
                pose = obs.pose
                u_p = sense_checkpoint(pose, target, where.robot, sense[row])
                alpha, d = u_p.alpha_rad, u_p.d_m
                row += 1
                body_x, body_y = d * math.cos(alpha), d * math.sin(alpha)
                if protocol.stop_rule == "coast":
                    wheels = obs.wheels
                    rest_x, rest_y = kernel._rest_point(
                        wheels.left_mps, wheels.right_mps, arena.robot
                    )
                    stop = math.hypot(body_x - rest_x, body_y - rest_y) < protocol.stop_radius_m
                else:
                    stop = d < protocol.stop_radius_m
                if stop:
                    break
                if n_ticks >= protocol.test_step_cap:
                    capped = True
                    break
                if reacher == "ekm":
                    command = model.command(u_p)
                else:
                    state[[kernel.S_X, kernel.S_Y, kernel.S_HEADING]] = pose.as_array()
                    state[[kernel.S_LEFT, kernel.S_RIGHT]] = obs.wheels.as_array()
                    left, right = kernel.oracle_command(
                        state,
                        body_x,
                        body_y,
                        arena.robot,
                        reach_ms,
                        4 * arena.substep_ms,
                        protocol.oracle_grid,
                        reacher == "oracle_forward",
                    )
                    command = WheelSpeeds(float(left), float(right))
                n_ticks += 1
                for _ in range(arena.chunks_per_step):
                    obs = sim.advance(arena.chunk_ms, command)
                    tracker.track(obs.pose)
            for _ in range(_COAST_CHUNKS):
                if (
                    max(abs(obs.wheels.left_mps), abs(obs.wheels.right_mps))
                    < protocol.stop_speed_mps
                ):
                    break
                obs = sim.advance(arena.chunk_ms, STOP)
                tracker.track(obs.pose)
            out.final_m[i] = float(np.hypot(*(target - obs.pose.xy_m)))
            out.closest_m[i] = tracker.best_m
            out.first_steps[i] = tracker.first_steps
            out.ticks[i] = n_ticks
            out.capped[i] = float(capped)
    finally:
        sim.close()
    return out


@dataclass(slots=True)
class _Tracker:
    """Closest approach and first time within each epsilon, checked every avoidance period."""

    target: np.ndarray
    start: Pose
    epsilons_m: np.ndarray
    chunks_per_step: int
    chunks: int = 0
    best_m: float = math.inf
    first_steps: np.ndarray = field(default_factory=lambda: np.empty(0))

    def __post_init__(self) -> None:
        self.best_m = float(np.hypot(*(self.target - self.start.xy_m)))
        self.first_steps = np.where(self.best_m < self.epsilons_m, 0.0, np.inf)

    def track(self, pose: Pose) -> None:
        self.chunks += 1
        d = float(np.hypot(*(self.target - pose.xy_m)))
        if d < self.best_m:
            self.best_m = d
            newly = (d < self.epsilons_m) & np.isinf(self.first_steps)
            self.first_steps[newly] = self.chunks / self.chunks_per_step


# -- trials ----------------------------------------------------------------------------------

ProgressFn = Callable[[str], None]
REPORT_EVERY_STEPS = 100
"""How often a trial on a backend reports its steps (about a second of pybullet)."""


@dataclass(frozen=True, slots=True, eq=False)
class BackendTrialJob:
    """One training trial on a backend, as handed to a worker process (picklable).

    Attributes:
        settings: the EKM hyperparameters (of a fresh map, when there is no ``init_model``).
        where: the backend and the training world.
        protocol: the §3.1 rules.
        seed, trial: which random streams.
        init_model: fine-tune this map instead of training a fresh one.
        final_evaluation: after training, also test the oracles on the final test's targets.
    """

    settings: EkmSettings
    where: BackendArena
    protocol: ProtocolSettings
    seed: int
    trial: int
    init_model: EkmModel | None = None
    final_evaluation: bool = True


def run_backend_trial(
    job: BackendTrialJob,
    progress: ProgressFn | None = None,
    on_steps: Callable[[int], None] | None = None,
) -> TrialOutcome:
    """Train one trial on the backend, testing (on a fresh backend) at every test step.

    ``progress`` gets a line per test (and warnings); ``on_steps(steps_done)`` is called
    every ``REPORT_EVERY_STEPS`` steps.
    """
    streams = TrialStreams.of(job.seed, job.trial)
    protocol, where = job.protocol, job.where
    if job.init_model is not None:
        model = job.init_model.copy()
    else:
        model = EkmModel.initial(job.settings, streams.generator("init"))
    trainer = BackendTrainer(
        model,
        where.backend(),
        where.robot,
        where.world,
        protocol,
        streams,
        where.arena.chunk_ms,
        where.arena.chunks_per_step,
    )
    train_s = test_s = 0.0
    steps: list[int] = []
    curve: list[ReachingMetrics] = []
    last_test = None
    say: ProgressFn = progress or (lambda line: None)
    try:
        for step in protocol.test_steps():
            t0 = time.perf_counter()
            since, touched = trainer.steps_done, trainer.contact_steps
            while trainer.steps_done < step:
                trainer.train_until(min(step, trainer.steps_done + REPORT_EVERY_STEPS))
                if on_steps is not None:
                    on_steps(trainer.steps_done)
            t1 = time.perf_counter()
            if step > since and trainer.contact_steps - touched > PINNED_FRACTION * (step - since):
                share = (trainer.contact_steps - touched) / (step - since)
                say(
                    f"warning: trial {job.trial} was against a surface in {share:.0%} of steps "
                    f"{since}-{step}: a robot pushing a wall with both tyres slipping cannot "
                    "turn away, and what it learns there is not its free motion; train in a "
                    "world it cannot reach the walls of (world=open_field_large)"
                )
            last_test = run_test_on_backend(model, where, protocol, streams)
            metrics = ReachingMetrics.of([last_test])
            test_s += time.perf_counter() - t1
            train_s += t1 - t0
            steps.append(step)
            curve.append(metrics)
            say(
                f"{model.settings.mapping} trial {job.trial} on {where.name}: step "
                f"{step:>7d}/{protocol.train_steps}  E = "
                f"{1000 * metrics.mean_positioning_error_m:.2f} mm"
            )
    finally:
        trainer.close()
    final = None
    if job.final_evaluation and last_test is not None:
        # the last test of training is the final test of the map: only the oracles remain
        final = _evaluate_backend_trial((model, where, protocol, job.seed, job.trial), last_test)
    return TrialOutcome(
        trial=job.trial,
        model=model,
        steps_done=trainer.steps_done,
        curve_steps=steps,
        curve=curve,
        train_s=train_s,
        test_s=test_s,
        final=final,
    )


def _run_backend_trial_reporting(job: BackendTrialJob) -> TrialOutcome:
    from hybridnav.progress import report

    key, total = f"{job.settings.mapping} trial {job.trial}", job.protocol.train_steps
    done = [0]

    def steps(n: int) -> None:
        done[0] = n
        report(key, n, total)

    return run_backend_trial(job, lambda line: report(key, done[0], total, line), steps)


def run_backend_trials(jobs: list[BackendTrialJob], workers: int) -> list[TrialOutcome]:
    """Run trials on their backends, in parallel processes when ``workers`` > 1."""
    return parallel_map(_run_backend_trial_reporting, jobs, workers)


def _evaluate_backend_trial(
    args: tuple[EkmModel, BackendArena, ProtocolSettings, int, int],
    ekm: TargetOutcomes | None = None,
) -> tuple[TargetOutcomes, TargetOutcomes, TargetOutcomes]:
    """The map's test and both oracles' on the backend (``ekm``: the map's, if just run)."""
    model, where, protocol, seed, trial = args
    streams = TrialStreams.of(seed, trial)
    return (
        ekm if ekm is not None else run_test_on_backend(model, where, protocol, streams, "ekm"),
        run_test_on_backend(model, where, protocol, streams, "oracle"),
        run_test_on_backend(model, where, protocol, streams, "oracle_forward"),
    )


def evaluate_on_backend(
    models: list[EkmModel], where: BackendArena, protocol: ProtocolSettings, seed: int
) -> Evaluation:
    """Each trial's map and the oracles, tested on the backend (what ``evaluate`` does)."""
    args = [(m, where, protocol, seed, r) for r, m in enumerate(models)]
    done = parallel_map(_evaluate_backend_trial, args, protocol.n_workers(), tested(len(args)))
    return evaluation_of(done, models)
