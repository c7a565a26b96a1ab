"""The §3.1 protocol on any engine: train until a step, test, repeat; then the final test.

An :class:`Engine` runs one trial's map: :meth:`Engine.train_until` trains it online up to a
step, :meth:`Engine.test` runs the §3.1 test with learning off (the map, or an oracle on the
same targets and noise).  A :class:`Testbed` says where trials run and makes their engines:
the compiled kinematic loop (:class:`~hybridnav.trials.compiled.CompiledKinematic`, bit for
bit the runtime on the kinematic backend and a hundred times faster) or any simulator
backend (:class:`~hybridnav.trials.backend.OnBackend`).  Everything else (the test schedule,
the training curve, checkpoints, progress, the final evaluation, the processes) is written
once, here.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from hybridnav.control.ekm import EkmModel, EkmSettings
from hybridnav.trials.assessment import Evaluation, ReachingMetrics, TargetOutcomes, evaluation_of
from hybridnav.trials.protocol import ProtocolSettings, TrialStreams
from hybridnav.workers import parallel_map

REACHERS = ("ekm", "oracle", "oracle_forward")
"""What a test can drive: the map, the oracle, the forward-only oracle."""

FinalTests = tuple[TargetOutcomes, TargetOutcomes, TargetOutcomes]
"""The final test of a map and of both oracles, on the same targets and noise."""


class Engine(Protocol):
    """One trial's map, trained and tested somewhere."""

    @property
    def model(self) -> EkmModel:
        """The map, trained in place."""
        ...

    @property
    def steps_done(self) -> int:
        """Training steps so far."""
        ...

    @property
    def curve_steps(self) -> list[int]:
        """The steps the tests so far ran at."""
        ...

    @property
    def curve(self) -> list[ReachingMetrics]:
        """The tests so far."""
        ...

    def train_until(self, step: int, on_steps: Callable[[int], None] | None = None) -> list[str]:
        """Train up to ``step`` steps in all; warnings about the stretch, as lines.

        ``on_steps(steps_done)`` is called as training goes.
        """
        ...

    def test(self, reacher: str = "ekm") -> TargetOutcomes:
        """The §3.1 test with learning off, of the map or of an oracle (:data:`REACHERS`)."""
        ...

    def close(self) -> None:
        """Release what the engine holds (a simulator); calling it twice is harmless."""
        ...


@runtime_checkable
class Checkpointing(Protocol):
    """An engine whose state can be kept in a file and continued bit for bit."""

    def save(self, path: str, fingerprint: str) -> None:
        """Keep everything needed to continue in ``path``, atomically."""
        ...


class Testbed(Protocol):
    """Where trials run: makes each trial's engine (picklable: it travels to workers)."""

    @property
    def label(self) -> str:
        """How progress lines name it (``""`` for the default, ``" on pybullet"``)."""
        ...

    @property
    def sim(self) -> str:
        """The backend tests run on, as result files name it."""
        ...

    def engine(self, model: EkmModel, protocol: ProtocolSettings, streams: TrialStreams) -> Engine:
        """An engine that trains ``model`` in place, its robot at the origin at step 0."""
        ...

    def resume(
        self,
        path: str,
        fingerprint: str,
        settings: EkmSettings,
        protocol: ProtocolSettings,
        streams: TrialStreams,
    ) -> Engine:
        """The engine a checkpoint (:meth:`Checkpointing.save`) kept."""
        ...


@dataclass(frozen=True, slots=True, eq=False)
class TrialJob:
    """One training trial, as handed to a worker process (everything picklable).

    Attributes:
        testbed: where it runs.
        settings: the EKM's hyperparameters (of a fresh map, when there is no ``init_model``).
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

    testbed: Testbed
    settings: EkmSettings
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
    final: FinalTests | None = None


def start_engine(job: TrialJob, streams: TrialStreams) -> Engine:
    """The job's engine: resumed from its checkpoint, or at step 0 with its initial map."""
    if job.resume and job.checkpoint and os.path.exists(job.checkpoint):
        return job.testbed.resume(
            job.checkpoint, job.fingerprint, job.settings, job.protocol, streams
        )
    if job.init_model is not None:
        model = job.init_model.copy()
    else:
        model = EkmModel.initial(job.settings, streams.generator("init"))
    return job.testbed.engine(model, job.protocol, streams)


def final_tests(engine: Engine, ekm: TargetOutcomes | None = None) -> FinalTests:
    """The map's test and both oracles' (``ekm``: the map's, if just run)."""
    return (
        ekm if ekm is not None else engine.test("ekm"),
        engine.test("oracle"),
        engine.test("oracle_forward"),
    )


def run_trial(
    job: TrialJob,
    say: Callable[[str], None] | None = None,
    on_steps: Callable[[int], None] | None = None,
) -> TrialOutcome:
    """Train one trial, testing at every test step and checkpointing after each test.

    ``say`` gets a line per test (and the engine's warnings); ``on_steps(steps_done)`` is
    called as training goes.
    """
    streams = TrialStreams.of(job.seed, job.trial)
    protocol = job.protocol
    engine = start_engine(job, streams)
    train_s = test_s = 0.0
    last_test = None
    name = f"{job.settings.mapping} trial {job.trial}{job.testbed.label}"
    try:
        for step in protocol.test_steps():
            if step < engine.steps_done or step in engine.curve_steps:
                continue
            t0 = time.perf_counter()
            for line in engine.train_until(step, on_steps):
                if say is not None:
                    say(line)
            t1 = time.perf_counter()
            last_test = engine.test()
            metrics = ReachingMetrics.of([last_test])
            test_s += time.perf_counter() - t1
            train_s += t1 - t0
            engine.curve_steps.append(step)
            engine.curve.append(metrics)
            if say is not None:
                say(
                    f"{name}: step {step:>7d}/{protocol.train_steps}  E = "
                    f"{1000 * metrics.mean_positioning_error_m:.2f} mm"
                )
            if job.checkpoint and isinstance(engine, Checkpointing):
                engine.save(job.checkpoint, job.fingerprint)
            if job.stop_after_step is not None and step >= job.stop_after_step:
                break
        # the last test of training is the final test of the map: only the oracles remain
        final = final_tests(engine, last_test) if job.final_evaluation else None
    finally:
        engine.close()
    return TrialOutcome(
        trial=job.trial,
        model=engine.model,
        steps_done=engine.steps_done,
        curve_steps=list(engine.curve_steps),
        curve=list(engine.curve),
        train_s=train_s,
        test_s=test_s,
        final=final,
    )


def _run_trial_reporting(job: TrialJob) -> TrialOutcome:
    from hybridnav.progress import report

    key, total = f"{job.settings.mapping} trial {job.trial}", job.protocol.train_steps
    done = [0]

    def steps(n: int) -> None:
        done[0] = n
        report(key, n, total)

    return run_trial(job, lambda line: report(key, done[0], total, line), steps)


def _run_trial_quietly(job: TrialJob) -> TrialOutcome:
    return run_trial(job)


def run_trials(jobs: Sequence[TrialJob], workers: int, progress: bool = True) -> list[TrialOutcome]:
    """Run trials, in parallel processes when ``workers`` > 1, in the order given.

    ``progress`` reports steps and a line per test from wherever the trial runs.
    """
    return parallel_map(_run_trial_reporting if progress else _run_trial_quietly, jobs, workers)


def _evaluate_trial(args: tuple[Testbed, EkmModel, ProtocolSettings, int, int]) -> FinalTests:
    testbed, model, protocol, seed, trial = args
    engine = testbed.engine(model, protocol, TrialStreams.of(seed, trial))
    try:
        return final_tests(engine)
    finally:
        engine.close()


def evaluate(
    models: Sequence[EkmModel], testbed: Testbed, protocol: ProtocolSettings, seed: int
) -> Evaluation:
    """Test each trial's map on its trial's test targets, and the oracles on the same ones."""
    from hybridnav.progress import counter

    args = [(testbed, m, protocol, seed, r) for r, m in enumerate(models)]
    done = parallel_map(
        _evaluate_trial, args, protocol.n_workers(), counter("tested trials", len(args))
    )
    return evaluation_of(done, models)
