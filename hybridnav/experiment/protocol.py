"""The paper's §3.1 protocol: online training trials with periodic tests, and the test itself.

A trial trains one EKM from the origin of an obstacle-free world on a sequence of random
targets (``train_steps`` ticks of 1.024 s) and tests it with learning off every
``test_interval_steps``: from the origin, ``test_targets`` random targets in sequence, each
until the robot stops.  Both run in the compiled loops of
:mod:`hybridnav.experiment._trial_kernel`; a test checks that training there and in the
runtime give identical arrays.  Trials run in parallel processes.

Random streams: each trial's :class:`numpy.random.SeedSequence` (from the seed and the trial
number) spawns the initial map's, the training targets', the run's (simulator and sensing
noise, split as :meth:`Runtime.run` splits it) and the test's generators.  Tests are
independent of training: the test stream is made afresh for each test, so every test of a
trial sees the same targets and the same noise ("a fixed testing process").
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field, fields
from multiprocessing import get_context
from typing import Any

import numpy as np

from hybridnav.control.ekm import EkmModel, EkmSettings
from hybridnav.errors import HybridNavError, check_number, closest
from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import FloatArray
from hybridnav.sim.noise import NoiseRows
from hybridnav.world.geometry import solid_geometry
from hybridnav.world.model import World

STOP_RULES = ("radius", "coast")
REACHERS = ("ekm", "oracle", "oracle_forward")
DEFAULT_EPSILONS_M = tuple(round(0.001 * k, 3) for k in range(1, 26))


@dataclass(frozen=True, slots=True)
class ProtocolSettings:
    """Training and test rules of §3.1, with the departures as named options.

    Attributes:
        n_trials: training/testing trials (paper: 5), averaged.
        train_steps: training steps per trial (paper: 100,000 of 1.024 s).
        test_interval_steps: a test every this many steps (paper: 10,000); also at step 0.
        train_disc_radius_m: training targets are uniform over a disc of this radius
            around the origin (legs up to twice it).
        train_tolerance_m: a training target counts as reached within this; then the next.
        train_step_cap: a training target is given up after this many ticks.
        test_targets: targets per test (paper: 50), in sequence from the origin.
        test_disc_radius_m: test targets are uniform over a disc of this radius around
            the origin: the paper's "random target locations" read plainly.
        test_step_cap: a test target is given up after this many ticks (reported).
        stop_rule: when the robot stops for a test target: ``radius`` once the sensed
            distance is below ``stop_radius_m``; ``coast`` once the point where it would come
            to rest if stopped now is (it coasts under the motor lag).
        stop_radius_m: the stop rule's radius.
        stop_speed_mps: the robot has stopped once both wheels are slower than this.
        epsilons_m: the epsilons P and T are reported for (Fig. 5).
        workers: parallel trial processes; 0 = one per core; 1 runs in this process.
        oracle_grid: commands per axis of each of the oracle's three searches.
        chunk_steps: training steps per compiled call (bounds the noise drawn ahead).
    """

    n_trials: int = 5
    train_steps: int = 100_000
    test_interval_steps: int = 10_000
    train_disc_radius_m: float = 0.4
    train_tolerance_m: float = 0.002
    train_step_cap: int = 30
    test_targets: int = 50
    test_disc_radius_m: float = 0.5
    test_step_cap: int = 50
    stop_rule: str = "coast"
    stop_radius_m: float = 0.002
    stop_speed_mps: float = 0.001
    epsilons_m: tuple[float, ...] = DEFAULT_EPSILONS_M
    workers: int = 0
    oracle_grid: int = 15
    chunk_steps: int = 4096

    def __post_init__(self) -> None:
        w = "protocol"
        for name in ("n_trials", "test_targets", "test_step_cap", "oracle_grid", "chunk_steps"):
            check_number(f"{w}.{name}", getattr(self, name), ge=1, integer=True)
        for name in ("train_steps", "train_step_cap", "workers"):
            check_number(f"{w}.{name}", getattr(self, name), ge=0, integer=True)
        check_number(f"{w}.test_interval_steps", self.test_interval_steps, ge=1, integer=True)
        for name in (
            "train_disc_radius_m",
            "train_tolerance_m",
            "test_disc_radius_m",
            "stop_radius_m",
            "stop_speed_mps",
        ):
            check_number(f"{w}.{name}", getattr(self, name), gt=0)
        if self.stop_rule not in STOP_RULES:
            raise HybridNavError(
                f"{w}.stop_rule: must be one of {', '.join(STOP_RULES)}, got {self.stop_rule!r}"
                f"{closest(str(self.stop_rule), list(STOP_RULES))}"
            )
        eps = tuple(float(e) for e in self.epsilons_m)
        if not eps or any(not math.isfinite(e) or e <= 0 for e in eps) or list(eps) != sorted(eps):
            raise HybridNavError(f"{w}.epsilons_m: must be positive and increasing, got {eps}")
        object.__setattr__(self, "epsilons_m", eps)
        check_number(f"{w}.oracle_grid", self.oracle_grid, ge=3, integer=True)

    @classmethod
    def from_mapping(cls, params: dict[str, Any]) -> ProtocolSettings:
        """Build from the ``protocol`` config node, naming an unknown key."""
        names = [f.name for f in fields(cls)]
        for key in params:
            if key not in names:
                raise HybridNavError(f"protocol.{key}: unknown key{closest(key, names)}")
        params = dict(params)
        if "epsilons_m" in params:
            params["epsilons_m"] = tuple(params["epsilons_m"])
        return cls(**params)

    def test_steps(self) -> list[int]:
        """The training steps at which a test runs: 0, every interval, and the end."""
        steps = list(range(0, self.train_steps, self.test_interval_steps))
        return [*steps, self.train_steps]

    def n_workers(self) -> int:
        """How many processes trials run in."""
        return self.workers or os.cpu_count() or 1


def disc_targets(rng: np.random.Generator, n: int, radius_m: float) -> FloatArray:
    """``(n, 2)`` points uniform over a disc of ``radius_m`` around the origin [m]."""
    r = radius_m * np.sqrt(rng.uniform(size=n))
    theta = rng.uniform(-math.pi, math.pi, size=n)
    return np.stack([r * np.cos(theta), r * np.sin(theta)], axis=1)


@dataclass(frozen=True, slots=True)
class TrialStreams:
    """The seed sequences of one trial (see the module docstring)."""

    init: np.random.SeedSequence
    targets: np.random.SeedSequence
    run: np.random.SeedSequence
    test: np.random.SeedSequence
    explore: np.random.SeedSequence

    @classmethod
    def of(cls, seed: int, trial: int) -> TrialStreams:
        """Trial ``trial``'s streams under ``seed``."""
        children = np.random.SeedSequence([seed, trial]).spawn(5)
        return cls(*children)

    def generator(self, name: str) -> np.random.Generator:
        """A new generator on stream ``name``, the same every time.

        A SeedSequence counts the children it has spawned, and a Generator built on it
        spawns from that count: building each from a fresh copy keeps every use identical.
        """
        seq: np.random.SeedSequence = getattr(self, name)
        fresh = np.random.SeedSequence(
            seq.entropy, spawn_key=seq.spawn_key, pool_size=seq.pool_size
        )
        return np.random.default_rng(fresh)


@dataclass(frozen=True, slots=True)
class Arena:
    """What the compiled loops need of the robot and the training world."""

    robot: FloatArray
    sensing_noise: FloatArray
    segments: FloatArray
    circles: FloatArray
    n_ir: int
    substep_ms: int
    chunk_ms: int
    chunks_per_step: int

    @classmethod
    def of(
        cls,
        robot: RobotSpec,
        world: World,
        substep_ms: int,
        contact: str,
        reach_period_ms: int,
        avoid_period_ms: int,
    ) -> Arena:
        """Pack ``robot`` and ``world`` for the kinematic model the loops share with the backend."""
        from hybridnav.sim.kinematic import _packed_params

        if world.moving_obstacles:
            raise HybridNavError(
                f"{world.source}: the training world must not have moving obstacles"
            )
        if reach_period_ms % avoid_period_ms or avoid_period_ms % substep_ms:
            raise HybridNavError(
                f"runtime.reach_period_ms={reach_period_ms} must be a multiple of "
                f"runtime.avoid_period_ms={avoid_period_ms}, a multiple of sim.substep_ms={substep_ms}"
            )
        geometry = solid_geometry(world)
        noise = robot.noise_scale()
        return cls(
            robot=_packed_params(robot, contact),
            sensing_noise=np.array(
                [
                    noise * robot.checkpoint_direction_noise_rad,
                    noise * robot.checkpoint_distance_noise_rel,
                ]
            ),
            segments=np.ascontiguousarray(geometry.segments[:, :4]),
            circles=np.ascontiguousarray(geometry.circles[:, :3]),
            n_ir=robot.n_ir,
            substep_ms=substep_ms,
            chunk_ms=avoid_period_ms,
            chunks_per_step=reach_period_ms // avoid_period_ms,
        )


class TargetSequence:
    """A planner that hands the runtime §3.1's random training targets as its checkpoints.

    With ``runtime.checkpoint_step_cap`` and ``runtime.learn`` this is the training trial
    run by the runtime itself, the reference the compiled loop is tested against.
    """

    def __init__(self, targets_m: FloatArray) -> None:
        self.targets_m = np.asarray(targets_m, dtype=np.float64).reshape(-1, 2)

    def plan(self, world: World, start: Any, goal_xy_m: FloatArray) -> FloatArray:
        """The targets, whatever the world, start and goal."""
        del world, start, goal_xy_m
        return self.targets_m


# -- the test ---------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, eq=False)
class TargetOutcomes:
    """Per-target outcomes of one test (arrays of length ``test_targets``).

    Attributes:
        final_m: distance to the target once stopped (epsilon_i of Eq. 11).
        closest_m: closest approach (for P(epsilon)).
        first_steps: ``(n, K)`` first time within each epsilon [steps]; inf if never.
        ticks: ticks commanded toward the target.
        capped: whether the step cap ended the target.
        legs_m: straight-line distance from the previous target (l_i of Eq. 12).
    """

    final_m: FloatArray
    closest_m: FloatArray
    first_steps: FloatArray
    ticks: FloatArray
    capped: FloatArray
    legs_m: FloatArray


def run_test(
    model: EkmModel,
    arena: Arena,
    protocol: ProtocolSettings,
    streams: TrialStreams,
    reacher: str = "ekm",
) -> TargetOutcomes:
    """One §3.1 test of ``model`` (or of an oracle) with learning off."""
    from hybridnav.experiment import _trial_kernel as kernel

    kinds = {
        "ekm": kernel.REACHER_EKM,
        "oracle": kernel.REACHER_ORACLE,
        "oracle_forward": kernel.REACHER_ORACLE_FORWARD,
    }
    targets_rng, motor_rng, sense_rng = streams.generator("test").spawn(3)
    n = protocol.test_targets
    targets = disc_targets(targets_rng, n, protocol.test_disc_radius_m)
    # enough draws for every target to hit the cap and then coast for the longest allowed
    per_target = protocol.test_step_cap * arena.chunks_per_step + 257
    motor = motor_rng.standard_normal((n * per_target, 2))
    sense = sense_rng.standard_normal((n * (protocol.test_step_cap + 1), 2))
    eps = np.array(protocol.epsilons_m)
    out = TargetOutcomes(
        final_m=np.empty(n),
        closest_m=np.empty(n),
        first_steps=np.empty((n, len(eps))),
        ticks=np.empty(n),
        capped=np.empty(n),
        legs_m=np.empty(n),
    )
    state = np.zeros(kernel.N_STATE)
    kernel.test_kernel(
        state,
        kinds[reacher],
        model.sensory_weights,
        model.control_matrices,
        model.direct_outputs,
        model.settings.packed(),
        arena.robot,
        arena.sensing_noise,
        targets,
        kernel.STOP_RULES[protocol.stop_rule],
        protocol.stop_radius_m,
        protocol.stop_speed_mps,
        protocol.test_step_cap,
        eps,
        motor,
        sense,
        arena.chunks_per_step,
        arena.chunk_ms,
        arena.substep_ms,
        protocol.oracle_grid,
        out.final_m,
        out.closest_m,
        out.first_steps,
        out.ticks,
        out.capped,
        out.legs_m,
    )
    return out


@dataclass(frozen=True, slots=True)
class ReachingMetrics:
    """§3.1's indices from one or more tests.

    Attributes:
        mean_positioning_error_m: E, Eq. 11: the mean distance to the target once stopped.
        median_positioning_error_m: the median of the same distances.
        reach_probability: P(epsilon): the fraction of targets approached closer than epsilon.
        time_to_target_steps_per_m: T(epsilon), Eq. 12: the mean over targets reached within
            epsilon of (first time within epsilon [steps]) / (leg length [m]); NaN if none.
        capped_fraction: the fraction of targets the step cap ended.
    """

    mean_positioning_error_m: float
    median_positioning_error_m: float
    reach_probability: tuple[float, ...]
    time_to_target_steps_per_m: tuple[float, ...]
    capped_fraction: float

    @classmethod
    def of(cls, results: Sequence[TargetOutcomes]) -> ReachingMetrics:
        """Pool the targets of ``results`` (R tests of N targets: the 1/RN of Eqs. 11, 12)."""
        final = np.concatenate([r.final_m for r in results])
        first = np.concatenate([r.first_steps for r in results])
        legs = np.concatenate([r.legs_m for r in results])
        capped = np.concatenate([r.capped for r in results])
        k = first.shape[1]
        times = []
        for e in range(k):
            reached = np.isfinite(first[:, e]) & (legs > 0)
            times.append(
                float(np.mean(first[reached, e] / legs[reached])) if reached.any() else math.nan
            )
        return cls(
            mean_positioning_error_m=float(final.mean()),
            median_positioning_error_m=float(np.median(final)),
            # closer than epsilon at some substep <=> a first time within it exists
            reach_probability=tuple(float(np.mean(np.isfinite(first[:, e]))) for e in range(k)),
            time_to_target_steps_per_m=tuple(times),
            capped_fraction=float(capped.mean()),
        )


# -- a training trial -------------------------------------------------------------------------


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
    from hybridnav.experiment import _trial_kernel as kernel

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
) -> None:
    """Train in place up to ``until_step`` (chunks of ``protocol.chunk_steps``).

    ``trace``, if given, gets one row per step (pose at the tick and c_p), indexed by step.
    """
    from hybridnav.experiment import _trial_kernel as kernel

    model = trial.model
    packed = model.settings.packed()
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
                packed,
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


def _topped_up(pending: FloatArray, rng: np.random.Generator, need: int) -> FloatArray:
    """``pending`` extended with draws from ``rng`` to at least ``need`` rows of 2."""
    if len(pending) >= need:
        return pending
    return np.concatenate([pending, rng.standard_normal((need - len(pending), 2))])


ProgressFn = Callable[[str], None]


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


def run_trial(job: TrialJob, progress: ProgressFn | None = None) -> TrialOutcome:
    """Train one trial, testing at every test step and checkpointing after each test."""
    import time

    from hybridnav.io.ekm_file import read_checkpoint, write_checkpoint

    streams = TrialStreams.of(job.seed, job.trial)
    protocol = job.protocol
    state = None
    if job.resume and job.checkpoint and os.path.exists(job.checkpoint):
        state = read_checkpoint(job.checkpoint, job.fingerprint, job.settings, job.arena, streams)
    if state is None:
        state = start_trial(job.settings, job.arena, streams, job.init_model)
    targets = training_targets(streams, protocol)
    train_s = test_s = 0.0
    for step in protocol.test_steps():
        if step < state.steps_done or (step in state.curve_steps):
            continue
        t0 = time.perf_counter()
        train_until(state, step, targets, job.arena, protocol)
        t1 = time.perf_counter()
        metrics = ReachingMetrics.of([run_test(state.model, job.arena, protocol, streams)])
        test_s += time.perf_counter() - t1
        train_s += t1 - t0
        state.curve_steps.append(step)
        state.curve.append(metrics)
        if progress is not None:
            progress(
                f"{job.settings.mapping} trial {job.trial}: step {step:>7d}/{protocol.train_steps}"
                f"  E = {1000 * metrics.mean_positioning_error_m:.2f} mm"
            )
        if job.checkpoint:
            write_checkpoint(job.checkpoint, state, job.fingerprint)
        if job.stop_after_step is not None and step >= job.stop_after_step:
            break
    final = None
    if job.final_evaluation:
        final = _evaluate_trial((state.model, job.arena, protocol, job.seed, job.trial))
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


def _print_progress(line: str) -> None:
    print(line, flush=True)


def _run_trial_printing(job: TrialJob) -> TrialOutcome:
    return run_trial(job, _print_progress)


def _run_trial_quietly(job: TrialJob) -> TrialOutcome:
    return run_trial(job)


def run_trials(jobs: Sequence[TrialJob], workers: int, progress: bool = True) -> list[TrialOutcome]:
    """Run trials, in parallel processes when ``workers`` > 1, in the order given.

    ``progress`` prints a line per test from wherever the trial runs.
    """
    fn = _run_trial_printing if progress else _run_trial_quietly
    if workers <= 1 or len(jobs) <= 1:
        return [fn(job) for job in jobs]
    # spawn, not fork: a forked child of a process holding numba's or Hydra's threads can hang
    with ProcessPoolExecutor(min(workers, len(jobs)), mp_context=get_context("spawn")) as pool:
        return list(pool.map(fn, jobs))


# -- evaluation -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, eq=False)
class Evaluation:
    """Final test metrics of a model file's trials and of the oracles on the same targets."""

    per_trial: list[ReachingMetrics]
    pooled: ReachingMetrics
    oracle_per_trial: list[ReachingMetrics]
    oracle: ReachingMetrics
    oracle_forward: ReachingMetrics
    max_distance_m: list[float]
    mean_leg_m: float


def _evaluate_trial(
    args: tuple[EkmModel, Arena, ProtocolSettings, int, int],
) -> tuple[TargetOutcomes, TargetOutcomes, TargetOutcomes]:
    model, arena, protocol, seed, trial = args
    streams = TrialStreams.of(seed, trial)
    return (
        run_test(model, arena, protocol, streams, "ekm"),
        run_test(model, arena, protocol, streams, "oracle"),
        run_test(model, arena, protocol, streams, "oracle_forward"),
    )


def evaluate(
    models: Sequence[EkmModel], arena: Arena, protocol: ProtocolSettings, seed: int
) -> Evaluation:
    """Test each trial's map on its trial's test targets, and the oracles on the same ones."""
    args = [(m, arena, protocol, seed, r) for r, m in enumerate(models)]
    workers = protocol.n_workers()
    if workers <= 1 or len(args) <= 1:
        results = [_evaluate_trial(a) for a in args]
    else:
        with ProcessPoolExecutor(min(workers, len(args)), mp_context=get_context("spawn")) as pool:
            results = list(pool.map(_evaluate_trial, args))
    return evaluation_of(results, models)


def evaluation_of(
    results: Sequence[tuple[TargetOutcomes, TargetOutcomes, TargetOutcomes]],
    models: Sequence[EkmModel],
) -> Evaluation:
    """Pool per-trial (EKM, oracle, forward-only oracle) test outcomes."""
    ekm = [r[0] for r in results]
    oracle = [r[1] for r in results]
    return Evaluation(
        per_trial=[ReachingMetrics.of([r]) for r in ekm],
        pooled=ReachingMetrics.of(ekm),
        oracle_per_trial=[ReachingMetrics.of([r]) for r in oracle],
        oracle=ReachingMetrics.of(oracle),
        oracle_forward=ReachingMetrics.of([r[2] for r in results]),
        max_distance_m=[float(m.sensory_weights[:, 1].max()) for m in models],
        mean_leg_m=float(np.mean(np.concatenate([r.legs_m for r in ekm]))),
    )
