"""The §3.1 test with learning off, its indices (Eqs. 11, 12) and the oracle reachers."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from hybridnav.control.ekm import EkmModel
from hybridnav.signals import FloatArray
from hybridnav.trials.protocol import (
    Arena,
    ProtocolSettings,
    TrialStreams,
    disc_targets,
    parallel_map,
)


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

    @classmethod
    def empty(cls, n: int, n_epsilons: int) -> TargetOutcomes:
        """Arrays for ``n`` targets and ``n_epsilons`` epsilons, to be filled in."""
        return cls(
            final_m=np.empty(n),
            closest_m=np.empty(n),
            first_steps=np.empty((n, n_epsilons)),
            ticks=np.empty(n),
            capped=np.empty(n),
            legs_m=np.empty(n),
        )


def trial_test_inputs(
    protocol: ProtocolSettings, streams: TrialStreams
) -> tuple[FloatArray, np.random.Generator, FloatArray]:
    """A test's targets, its simulator's generator and its sensing draws (one per tick).

    Made afresh from the trial's test stream, so every test of a trial is the same test.
    """
    targets_rng, motor_rng, sense_rng = streams.generator("test").spawn(3)
    n = protocol.test_targets
    targets = disc_targets(targets_rng, n, protocol.test_disc_radius_m)
    sense = sense_rng.standard_normal((n * (protocol.test_step_cap + 1), 2))
    return targets, motor_rng, sense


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


def evaluate_trial(
    args: tuple[EkmModel, Arena, ProtocolSettings, int, int],
    ekm: TargetOutcomes | None = None,
) -> tuple[TargetOutcomes, TargetOutcomes, TargetOutcomes]:
    """The trial's test of the map and of both oracles on the same targets and noise.

    ``ekm``: the map's test when the caller has just run it (the last test of training).
    """
    model, arena, protocol, seed, trial = args
    streams = TrialStreams.of(seed, trial)
    return (
        ekm if ekm is not None else run_test(model, arena, protocol, streams, "ekm"),
        run_test(model, arena, protocol, streams, "oracle"),
        run_test(model, arena, protocol, streams, "oracle_forward"),
    )


def evaluate(
    models: Sequence[EkmModel], arena: Arena, protocol: ProtocolSettings, seed: int
) -> Evaluation:
    """Test each trial's map on its trial's test targets, and the oracles on the same ones."""
    args = [(m, arena, protocol, seed, r) for r, m in enumerate(models)]
    return evaluation_of(
        parallel_map(evaluate_trial, args, protocol.n_workers(), tested(len(args))), models
    )


def tested(n_trials: int) -> Callable[[int], None]:
    """Progress of a test of ``n_trials`` trials (each with both oracles)."""
    from hybridnav.progress import counter

    return counter("tested trials", n_trials)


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
