"""What a §3.1 test measures: per-target outcomes, and the indices E, P, T (Eqs. 11, 12)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hybridnav.control.ekm import EkmModel
from hybridnav.signals import FloatArray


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
