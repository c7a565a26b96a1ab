"""The §3.1 protocol in compiled loops: the runtime on the kinematic backend, unrolled.

:class:`CompiledKinematic` is the default :class:`~hybridnav.trials.engine.Testbed`: its
engine trains in chunks of the compiled training loop and tests in the compiled test loop
(:mod:`hybridnav.trials._kernel`), with the noise drawn ahead from the same streams in the
same order as the runtime would, so the arrays are the runtime's bit for bit (a test trains
300 steps both ways).  Its state is a :class:`~hybridnav.trials.state.TrialState`, which a checkpoint keeps.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hybridnav.control.ekm import EkmModel, EkmSettings
from hybridnav.signals import FloatArray
from hybridnav.trials.arena import Arena
from hybridnav.trials.assessment import ReachingMetrics, TargetOutcomes
from hybridnav.trials.checkpoint import read_checkpoint, write_checkpoint
from hybridnav.trials.protocol import (
    ProtocolSettings,
    TrialStreams,
    training_targets,
    trial_test_inputs,
)
from hybridnav.trials.state import TrialState, start_trial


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


def run_test(
    model: EkmModel,
    arena: Arena,
    protocol: ProtocolSettings,
    streams: TrialStreams,
    reacher: str = "ekm",
) -> TargetOutcomes:
    """One §3.1 test of ``model`` (or of an oracle) with learning off."""
    from hybridnav.trials import _kernel as kernel

    targets, motor_rng, sense = trial_test_inputs(protocol, streams)
    n = len(targets)
    # enough draws for every target to hit the cap and then coast for the longest allowed
    per_target = protocol.test_step_cap * arena.chunks_per_step + 257
    motor = motor_rng.standard_normal((n * per_target, 2))
    eps = np.array(protocol.epsilons_m)
    out = TargetOutcomes.empty(n, len(eps))
    state = np.zeros(kernel.N_STATE)
    kernel.test_kernel(
        state,
        kernel.REACHERS[reacher],
        model.sensory_weights,
        model.control_matrices,
        model.direct_outputs,
        model.packed,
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


class CompiledEngine:
    """One trial in the compiled loops (an :class:`~hybridnav.trials.engine.Engine`)."""

    def __init__(
        self, state: TrialState, arena: Arena, protocol: ProtocolSettings, streams: TrialStreams
    ) -> None:
        self.state = state
        self.arena = arena
        self.protocol = protocol
        self.streams = streams
        self.targets = training_targets(streams, protocol)

    @property
    def model(self) -> EkmModel:
        """The map, trained in place."""
        return self.state.model

    @property
    def steps_done(self) -> int:
        """Training steps so far."""
        return self.state.steps_done

    @property
    def curve_steps(self) -> list[int]:
        """The steps the tests so far ran at."""
        return self.state.curve_steps

    @property
    def curve(self) -> list[ReachingMetrics]:
        """The tests so far."""
        return self.state.curve

    def train_until(self, step: int, on_steps: Callable[[int], None] | None = None) -> list[str]:
        """Train up to ``step``, a compiled chunk at a time; no warnings (no walls here)."""
        train_until(self.state, step, self.targets, self.arena, self.protocol, on_chunk=on_steps)
        return []

    def test(self, reacher: str = "ekm") -> TargetOutcomes:
        """The §3.1 test in the compiled test loop."""
        return run_test(self.model, self.arena, self.protocol, self.streams, reacher)

    def save(self, path: str, fingerprint: str) -> None:
        """Keep the trial's state in a checkpoint file."""
        write_checkpoint(path, self.state, fingerprint)

    def close(self) -> None:
        """Nothing to release."""


@dataclass(frozen=True, slots=True, eq=False)
class CompiledKinematic:
    """The compiled kinematic loops as a :class:`~hybridnav.trials.engine.Testbed`."""

    arena: Arena
    label: str = ""
    sim: str = "kinematic"

    @staticmethod
    def compiles_first() -> bool:
        """Whether the first trial will compile the kernels (no cached machine code yet)."""
        from hybridnav._numba_cache import needs_compiling
        from hybridnav.trials._kernel import test_kernel, train_kernel

        return needs_compiling(train_kernel, test_kernel)

    def engine(
        self, model: EkmModel, protocol: ProtocolSettings, streams: TrialStreams
    ) -> CompiledEngine:
        """An engine training ``model`` in place from step 0."""
        return CompiledEngine(
            start_trial(model, self.arena, streams), self.arena, protocol, streams
        )

    def resume(
        self,
        path: str,
        fingerprint: str,
        settings: EkmSettings,
        protocol: ProtocolSettings,
        streams: TrialStreams,
    ) -> CompiledEngine:
        """The engine a checkpoint kept; one from another configuration is refused."""
        state = read_checkpoint(path, fingerprint, settings, self.arena, streams)
        return CompiledEngine(state, self.arena, protocol, streams)
