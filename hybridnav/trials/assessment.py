"""What a §3.1 test measures: per-target outcomes, and the indices E, P, T (Eqs. 11, 12)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from hybridnav.control.ekm import EkmModel
from hybridnav.signals import FloatArray, wrap_angle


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


@dataclass(slots=True)
class ApproachTracker:
    """One target's closest approach and first time within each epsilon, from the distances
    a test measures every avoidance period (``first_steps`` in reach ticks, Eq. 12).

    Attributes:
        best_m: the closest approach so far (at first, the distance at the start).
        epsilons_m: the epsilons tracked.
        chunks_per_step: avoidance periods per reach tick.
        chunks: avoidance periods tracked.
        first_steps: the first time within each epsilon [ticks]; inf while never.
    """

    best_m: float
    epsilons_m: FloatArray
    chunks_per_step: int
    chunks: int = 0
    first_steps: FloatArray = field(default_factory=lambda: np.empty(0))

    def __post_init__(self) -> None:
        self.first_steps = np.where(self.best_m < self.epsilons_m, 0.0, np.inf)

    def track(self, distance_m: float) -> None:
        """One more avoidance period, ending ``distance_m`` from the target."""
        self.chunks += 1
        if distance_m < self.best_m:
            self.best_m = distance_m
            newly = (distance_m < self.epsilons_m) & np.isinf(self.first_steps)
            self.first_steps[newly] = self.chunks / self.chunks_per_step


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
        return cls(
            mean_positioning_error_m=float(final.mean()),
            median_positioning_error_m=float(np.median(final)),
            # closer than epsilon at some substep <=> a first time within it exists
            reach_probability=tuple(float(np.mean(np.isfinite(first[:, e]))) for e in range(k)),
            time_to_target_steps_per_m=time_to_target(first, legs),
            capped_fraction=float(capped.mean()),
        )


LEG_BANDS_M = ((0.1, 0.2), (0.4, 0.5))
"""The leg lengths T is also reported for: short legs are where turning costs most."""


def time_to_target(first_steps: FloatArray, legs_m: FloatArray) -> tuple[float, ...]:
    """T(epsilon), Eq. 12, for each column of ``first_steps``: the mean over the targets reached
    within epsilon of first time / leg length; NaN where none was reached."""
    times = []
    for e in range(first_steps.shape[1]):
        reached = np.isfinite(first_steps[:, e]) & (legs_m > 0)
        times.append(
            float(np.mean(first_steps[reached, e] / legs_m[reached])) if reached.any() else math.nan
        )
    return tuple(times)


def time_to_target_on_legs(
    results: Sequence[TargetOutcomes], low_m: float, high_m: float
) -> tuple[float, ...]:
    """T(epsilon) over the targets whose leg is in [low_m, high_m)."""
    first = np.concatenate([r.first_steps for r in results])
    legs = np.concatenate([r.legs_m for r in results])
    on = (legs >= low_m) & (legs < high_m)
    return time_to_target(first[on], legs[on])


ALPHA_SECTORS = 8
"""Fig. 6's α axis cut into 45° sectors for the map-shape counts."""
BEHIND_ALPHA_RAD = 2.9
"""|α| from which a neuron encodes a target behind the robot (the paper's α = ±3 clusters)."""
BEHIND_MIN_DISTANCE_M = 0.05


@dataclass(frozen=True, slots=True)
class MapShape:
    """Where a trained map's neurons sit in Fig. 6's (α, d) plane, averaged over trials.

    Attributes:
        sector_edges_rad: the edges of the α sectors, from -π to π.
        neurons_per_sector: the mean count of neurons w_i in each sector.
        behind: the mean count of neurons with |α_i| >= 2.9 rad and d_i >= 0.05 m.
        behind_with_mirror_images: the same, counting also the mirror images (π - α_i, d_i)
            that ``reversal=mirror`` drives by (0 for the other settings).
        max_distance_m: the largest d_i over the trials.
    """

    sector_edges_rad: tuple[float, ...]
    neurons_per_sector: tuple[float, ...]
    behind: float
    behind_with_mirror_images: float
    max_distance_m: float


def mirror_images(model: EkmModel) -> FloatArray:
    """``(n, 2)`` the points (π - α_i, d_i), wrapped to [-π, π), that ``reversal=mirror``
    drives by: those of the neurons a target behind the robot is mirrored onto."""
    if model.settings.reversal != "mirror":
        return np.empty((0, 2))
    w = model.sensory_weights
    alpha = wrap_angle(math.pi - w[:, 0])
    used = (np.abs(alpha) > math.pi / 2) & (w[:, 1] >= model.settings.mirror_min_distance_m)
    return np.column_stack([alpha[used], w[used, 1]])


def _behind(points: FloatArray) -> float:
    """How many of the (α, d) points encode a target behind the robot."""
    at_back = (np.abs(points[:, 0]) >= BEHIND_ALPHA_RAD) & (points[:, 1] >= BEHIND_MIN_DISTANCE_M)
    return float(at_back.sum())


def map_shape(models: Sequence[EkmModel]) -> MapShape:
    """The neuron counts of :class:`MapShape` over ``models``."""
    edges = np.linspace(-math.pi, math.pi, ALPHA_SECTORS + 1)
    counts = np.zeros(ALPHA_SECTORS)
    behind = behind_mirrored = 0.0
    for m in models:
        w = m.sensory_weights
        counts += np.histogram(w[:, 0], bins=edges)[0]
        own = _behind(w)
        behind += own
        behind_mirrored += own + _behind(mirror_images(m))
    n = max(len(models), 1)
    return MapShape(
        sector_edges_rad=tuple(float(e) for e in edges),
        neurons_per_sector=tuple(float(c) / n for c in counts),
        behind=behind / n,
        behind_with_mirror_images=behind_mirrored / n,
        max_distance_m=max(float(m.sensory_weights[:, 1].max()) for m in models),
    )


ReachingLegs = tuple[float, ...]
"""T(epsilon) [steps/m] over the targets of one band of leg lengths, by epsilon."""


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
    by_leg: dict[tuple[float, float], tuple[ReachingLegs, ReachingLegs]]
    """T(epsilon) of the map and of the oracle on each of :data:`LEG_BANDS_M`."""
    shape: MapShape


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
        by_leg={
            band: (time_to_target_on_legs(ekm, *band), time_to_target_on_legs(oracle, *band))
            for band in LEG_BANDS_M
        },
        shape=map_shape(models),
    )
