"""§3.1 training trials: start, train in compiled chunks, test, checkpoint, resume."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from hybridnav.control.ekm import EkmModel, EkmSettings
from hybridnav.protocols import SimBackend
from hybridnav.robot.spec import RobotSpec
from hybridnav.runtime.scheduler import RunResult
from hybridnav.signals import FloatArray, Pose
from hybridnav.sim.noise import NoiseRows
from hybridnav.trials.assessment import (
    ReachingMetrics,
    TargetOutcomes,
    evaluate_trial,
    run_test,
)
from hybridnav.trials.protocol import (
    Arena,
    ProtocolSettings,
    TargetSequence,
    TrialStreams,
    disc_targets,
    parallel_map,
)
from hybridnav.world.model import World


@dataclass(slots=True, eq=False)
class TrialState:
    """Everything a training trial needs to continue: what a checkpoint stores.

    Attributes:
        model: the map so far.
        kernel_state: the compiled loop's state vector (pose, wheels, tick bookkeeping).
        steps_done: training steps so far.
        motor_rows: the simulator noise stream, as :meth:`NoiseRows.state` gives it.
        sense_rng, sense_pending: the sensing noise generator and the draws taken ahead
            of use; explore_rng, explore_pending: the same for exploration noise.
        curve: one :class:`ReachingMetrics` per test so far, with the step it ran at.
    """

    model: EkmModel
    kernel_state: FloatArray
    steps_done: int
    motor_rows: NoiseRows
    sense_rng: np.random.Generator
    sense_pending: FloatArray
    explore_rng: np.random.Generator
    explore_pending: FloatArray
    curve_steps: list[int] = field(default_factory=list)
    curve: list[ReachingMetrics] = field(default_factory=list)


def start_trial(
    settings: EkmSettings,
    arena: Arena,
    streams: TrialStreams,
    init_model: EkmModel | None = None,
) -> TrialState:
    """A trial at step 0: the initial map (or a copy of ``init_model``), robot at the origin."""
    from hybridnav.trials import _kernel as kernel

    if init_model is not None:
        model = init_model.copy()
    else:
        model = EkmModel.initial(settings, streams.generator("init"))
    sim_rng, sense_rng = streams.generator("run").spawn(2)
    rows = NoiseRows(sim_rng, 2, arena.n_ir)
    rows.take()  # the backend's reset reads the IR sensors once
    state = np.zeros(kernel.N_STATE)
    state[kernel.S_UPDATES] = float(model.updates)
    return TrialState(
        model=model,
        kernel_state=state,
        steps_done=0,
        motor_rows=rows,
        sense_rng=sense_rng,
        sense_pending=np.empty((0, 2)),
        explore_rng=streams.generator("explore"),
        explore_pending=np.empty((0, 2)),
    )


def training_targets(streams: TrialStreams, protocol: ProtocolSettings) -> FloatArray:
    """The trial's whole sequence of random training targets (one more than steps)."""
    rng = streams.generator("targets")
    return disc_targets(rng, protocol.train_steps + 1, protocol.train_disc_radius_m)


def train_until(
    trial: TrialState,
    until_step: int,
    targets: FloatArray,
    arena: Arena,
    protocol: ProtocolSettings,
    trace: FloatArray | None = None,
    on_chunk: Callable[[int], None] | None = None,
) -> None:
    """Train in place up to ``until_step`` (chunks of ``protocol.chunk_steps``).

    ``trace``, if given, gets one row per step (pose at the tick and c_p), indexed by step;
    ``on_chunk(steps_done)`` is called after each chunk.
    """
    from hybridnav.trials import _kernel as kernel

    model = trial.model
    used = np.zeros(3, dtype=np.int64)
    while trial.steps_done < until_step:
        n = min(protocol.chunk_steps, until_step - trial.steps_done)
        motor, _ = trial.motor_rows.take_many(n * arena.chunks_per_step)
        rows = np.empty((n, 5)) if trace is None else trace[trial.steps_done : trial.steps_done + n]
        done = 0
        while done < n:
            # sensing draws are taken ahead (one per tick, plus one per target passed); what
            # is left over waits in sense_pending, so the values never depend on the chunking
            need = 2 * (n - done) + kernel.SENSE_RESERVE
            trial.sense_pending = _topped_up(trial.sense_pending, trial.sense_rng, need)
            trial.explore_pending = _topped_up(trial.explore_pending, trial.explore_rng, n - done)
            used[:] = 0
            ran = kernel.train_kernel(
                n - done,
                trial.kernel_state,
                model.sensory_weights,
                model.control_matrices,
                model.direct_outputs,
                model.lattice,
                model.packed,
                arena.robot,
                arena.sensing_noise,
                targets,
                protocol.train_tolerance_m,
                protocol.train_step_cap,
                arena.segments,
                arena.circles,
                motor[done * arena.chunks_per_step :],
                trial.sense_pending,
                trial.explore_pending,
                used,
                arena.chunks_per_step,
                arena.chunk_ms,
                arena.substep_ms,
                rows[done:],
            )
            if ran == 0:
                raise RuntimeError("train_kernel made no progress")  # a bug, not user input
            trial.sense_pending = trial.sense_pending[used[1] :]
            trial.explore_pending = trial.explore_pending[used[2] :]
            done += ran
        trial.steps_done += n
        model.updates = int(trial.kernel_state[kernel.S_UPDATES])
        if on_chunk is not None:
            on_chunk(trial.steps_done)


def _topped_up(pending: FloatArray, rng: np.random.Generator, need: int) -> FloatArray:
    """``pending`` extended with draws from ``rng`` to at least ``need`` rows of 2."""
    if len(pending) >= need:
        return pending
    return np.concatenate([pending, rng.standard_normal((need - len(pending), 2))])


@dataclass(frozen=True, slots=True, eq=False)
class TrialJob:
    """One training trial, as handed to a worker process (everything picklable).

    Attributes:
        settings: the EKM's hyperparameters.
        arena: the packed robot and training world.
        protocol: the §3.1 rules.
        seed, trial: which random streams (:meth:`TrialStreams.of`).
        init_model: continue from this map (``init_model=PATH``) instead of a fresh one.
        checkpoint: where to keep this trial's checkpoint after every test; None: nowhere.
        fingerprint: identifies the configuration; a checkpoint from another is refused.
        resume: continue from ``checkpoint`` if it exists.
        stop_after_step: end early once this step is trained and checkpointed (tests).
        final_evaluation: after training, also test the oracles on the final test's
            targets (what :func:`evaluate` does), in the same worker.
    """

    settings: EkmSettings
    arena: Arena
    protocol: ProtocolSettings
    seed: int
    trial: int
    init_model: EkmModel | None = None
    checkpoint: str | None = None
    fingerprint: str = ""
    resume: bool = False
    stop_after_step: int | None = None
    final_evaluation: bool = False


@dataclass(frozen=True, slots=True, eq=False)
class TrialOutcome:
    """A finished (or deliberately stopped) trial: its map and its training curve."""

    trial: int
    model: EkmModel
    steps_done: int
    curve_steps: list[int]
    curve: list[ReachingMetrics]
    train_s: float
    test_s: float
    final: tuple[TargetOutcomes, TargetOutcomes, TargetOutcomes] | None = None


def run_trial(job: TrialJob, progress: bool = False) -> TrialOutcome:
    """Train one trial, testing at every test step and checkpointing after each test.

    ``progress``: report the steps done and each test's E (:func:`hybridnav.progress.report`).
    """
    import time

    from hybridnav.io.ekm_file import read_checkpoint, write_checkpoint
    from hybridnav.progress import counter, report

    streams = TrialStreams.of(job.seed, job.trial)
    protocol = job.protocol
    state = None
    if job.resume and job.checkpoint and os.path.exists(job.checkpoint):
        state = read_checkpoint(job.checkpoint, job.fingerprint, job.settings, job.arena, streams)
    if state is None:
        state = start_trial(job.settings, job.arena, streams, job.init_model)
    targets = training_targets(streams, protocol)
    train_s = test_s = 0.0
    last_test = None
    key, total = f"{job.settings.mapping} trial {job.trial}", protocol.train_steps
    chunk = counter(key, total) if progress else None
    for step in protocol.test_steps():
        if step < state.steps_done or (step in state.curve_steps):
            continue
        t0 = time.perf_counter()
        train_until(state, step, targets, job.arena, protocol, on_chunk=chunk)
        t1 = time.perf_counter()
        last_test = run_test(state.model, job.arena, protocol, streams)
        metrics = ReachingMetrics.of([last_test])
        test_s += time.perf_counter() - t1
        train_s += t1 - t0
        state.curve_steps.append(step)
        state.curve.append(metrics)
        if progress:
            report(
                key,
                step,
                total,
                f"{key}: step {step:>7d}/{total}  E = "
                f"{1000 * metrics.mean_positioning_error_m:.2f} mm",
            )
        if job.checkpoint:
            write_checkpoint(job.checkpoint, state, job.fingerprint)
        if job.stop_after_step is not None and step >= job.stop_after_step:
            break
    final = None
    if job.final_evaluation:
        # the last test of training is the final test of the map: only the oracles remain
        final = evaluate_trial(
            (state.model, job.arena, protocol, job.seed, job.trial), ekm=last_test
        )
    return TrialOutcome(
        trial=job.trial,
        model=state.model,
        steps_done=state.steps_done,
        curve_steps=list(state.curve_steps),
        curve=list(state.curve),
        train_s=train_s,
        test_s=test_s,
        final=final,
    )


def _run_trial_reporting(job: TrialJob) -> TrialOutcome:
    return run_trial(job, progress=True)


def _run_trial_quietly(job: TrialJob) -> TrialOutcome:
    return run_trial(job)


def run_trials(jobs: Sequence[TrialJob], workers: int, progress: bool = True) -> list[TrialOutcome]:
    """Run trials, in parallel processes when ``workers`` > 1, in the order given.

    ``progress`` reports steps and a line per test from wherever the trial runs.
    """
    return parallel_map(_run_trial_reporting if progress else _run_trial_quietly, jobs, workers)


def train_in_runtime(
    model: EkmModel,
    robot: RobotSpec,
    world: World,
    protocol: ProtocolSettings,
    streams: TrialStreams,
    steps: int,
    sim: SimBackend | None = None,
) -> RunResult:
    """``steps`` training steps of ``model`` (in place) by the runtime itself.

    The reference :func:`train_until` must match: the trial's targets as checkpoints, each
    given up after ``train_step_cap`` ticks, no avoider, beta = 1, learning on, the trial's
    run and exploration streams.  ``sim`` defaults to the kinematic backend.
    """
    from hybridnav.control.avoid import NoAvoider
    from hybridnav.control.ekm import EKMReacher
    from hybridnav.control.fusion import WeightedFusion
    from hybridnav.runtime.rules import RuntimeSettings
    from hybridnav.runtime.scheduler import Runtime
    from hybridnav.sim.kinematic import KinematicBackend

    runtime = Runtime(
        sim or KinematicBackend(),
        TargetSequence(training_targets(streams, protocol)),
        EKMReacher.from_model(model, streams.generator("explore")),
        NoAvoider(),
        WeightedFusion(1.0),
        robot,
        RuntimeSettings(
            checkpoint_tolerance_m=protocol.train_tolerance_m,
            goal_tolerance_m=protocol.train_tolerance_m,
            checkpoint_step_cap=protocol.train_step_cap,
            learn=True,
        ),
    )
    return runtime.run(world, streams.generator("run"), steps * 1024, start=Pose(0.0, 0.0, 0.0))
