"""``metrics.json`` of ``hnav train`` and ``hnav eval``: the §3.1 test of every trial."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

from hybridnav.errors import HybridNavError
from hybridnav.io.metrics.fields import (
    Document,
    Fields,
    Provenance,
    epsilon_key,
    provenance_of,
)


@dataclass(frozen=True, slots=True)
class ReachingFigures:
    """E, P(epsilon) and T(epsilon) of one pool of test targets (Eqs. 11, 12).

    ``reach_probability`` and ``time_to_target_steps_per_m`` are keyed by
    :func:`epsilon_key`; a T is None where no target was reached within that epsilon.
    """

    mean_positioning_error_m: float
    median_positioning_error_m: float
    reach_probability: dict[str, float | None]
    time_to_target_steps_per_m: dict[str, float | None]
    capped_fraction: float

    def P(self, epsilon_m: float) -> float | None:
        """P(epsilon): the fraction of targets approached closer than ``epsilon_m``."""
        return self.reach_probability.get(epsilon_key(epsilon_m))

    def T(self, epsilon_m: float) -> float | None:
        """T(epsilon) [steps/m] (Eq. 12); None if no target was reached within it."""
        return self.time_to_target_steps_per_m.get(epsilon_key(epsilon_m))

    @property
    def E_mm(self) -> float:
        """E (Eq. 11) [mm]."""
        return 1000.0 * self.mean_positioning_error_m

    def to_dict(self) -> dict[str, Any]:
        """The JSON fields, in the documented order."""
        return {
            "mean_positioning_error_m": self.mean_positioning_error_m,
            "median_positioning_error_m": self.median_positioning_error_m,
            "reach_probability": self.reach_probability,
            "time_to_target_steps_per_m": self.time_to_target_steps_per_m,
            "capped_fraction": self.capped_fraction,
        }

    @classmethod
    def read_fields(cls, f: Fields) -> ReachingFigures:
        """From a document's fields (checked)."""
        return cls(
            mean_positioning_error_m=f.number("mean_positioning_error_m"),
            median_positioning_error_m=f.number("median_positioning_error_m"),
            reach_probability=f.by_epsilon("reach_probability"),
            time_to_target_steps_per_m=f.by_epsilon("time_to_target_steps_per_m"),
            capped_fraction=f.number("capped_fraction"),
        )


@dataclass(frozen=True, slots=True)
class TrialFigures:
    """One trial's final test, its largest d_i, and the oracle's test on the same targets."""

    trial: int
    figures: ReachingFigures
    max_sensory_distance_m: float
    oracle: ReachingFigures

    def to_dict(self) -> dict[str, Any]:
        """The JSON fields, in the documented order."""
        return {
            "trial": self.trial,
            **self.figures.to_dict(),
            "max_sensory_distance_m": self.max_sensory_distance_m,
            "oracle": self.oracle.to_dict(),
        }


@dataclass(frozen=True, slots=True)
class TrainingMetrics(Document):
    """``metrics.json`` of ``hnav train`` and ``hnav eval``: the §3.1 test of every trial.

    Attributes:
        provenance: what made it (the resolved config, seed, version, commit, time).
        model: the model file tested.
        sim: the backend the tests ran on.
        mapping: ``indirect`` or ``direct``.
        n_trials, n_targets: trials tested, targets per test.
        test_targets: ``distribution``, ``radius_m``, ``mean_leg_m``.
        stop_rule, stop_radius_m, test_step_cap: the test's rules.
        pooled: the figures over every trial's targets.
        time_to_target_ratio_to_oracle: T / the oracle's T, by epsilon.
        max_sensory_distance_m, mean_max_sensory_distance_m: the largest d_i (Fig. 6).
        oracle, oracle_forward_only: the oracles' figures on the same targets.
        per_trial: each trial's figures.
        time_to_target_by_leg: T(epsilon) of the map (``ekm``) and the oracle (``oracle``) over
            the targets whose leg is in a band, keyed ``"0.1-0.2"`` [m] (schema 2; empty in 1).
        map_shape: where the neurons sit: ``sector_edges_rad``, ``neurons_per_sector``,
            ``behind`` (|α_i| >= 2.9 rad, d_i >= 0.05 m), ``behind_with_mirror_images``,
            ``max_distance_m``, means over the trials (schema 2; empty in 1).
        timing: ``train_wall_s``, ``trial_train_s``, ``trial_test_s`` (training only).
    """

    SCHEMA: ClassVar[str] = "hybridnav.metrics"
    VERSION: ClassVar[int] = 2

    provenance: Provenance
    model: str
    sim: str
    mapping: str
    n_trials: int
    n_targets: int
    test_targets: dict[str, Any]
    stop_rule: str
    stop_radius_m: float
    test_step_cap: int
    pooled: ReachingFigures
    time_to_target_ratio_to_oracle: dict[str, float | None]
    max_sensory_distance_m: float
    mean_max_sensory_distance_m: float
    oracle: ReachingFigures
    oracle_forward_only: ReachingFigures
    per_trial: list[TrialFigures]
    timing: dict[str, Any] = field(default_factory=dict)
    time_to_target_by_leg: dict[str, dict[str, dict[str, float | None]]] = field(
        default_factory=dict
    )
    map_shape: dict[str, Any] = field(default_factory=dict)

    @property
    def E_mm(self) -> float:
        """E [mm], pooled over the trials."""
        return self.pooled.E_mm

    @property
    def P_5mm(self) -> float | None:
        """P(5 mm)."""
        return self.pooled.P(0.005)

    @property
    def P_25mm(self) -> float | None:
        """P(25 mm)."""
        return self.pooled.P(0.025)

    @property
    def T_5mm(self) -> float | None:
        """T(5 mm) [steps/m]."""
        return self.pooled.T(0.005)

    @property
    def T_25mm(self) -> float | None:
        """T(25 mm) [steps/m]."""
        return self.pooled.T(0.025)

    def to_dict(self) -> dict[str, Any]:
        """The document, in the documented key order."""
        return {
            "schema": self.SCHEMA,
            "schema_version": self.VERSION,
            **self.provenance,
            "model": self.model,
            "sim": self.sim,
            "mapping": self.mapping,
            "n_trials": self.n_trials,
            "n_targets": self.n_targets,
            "test_targets": self.test_targets,
            "stop_rule": self.stop_rule,
            "stop_radius_m": self.stop_radius_m,
            "test_step_cap": self.test_step_cap,
            **self.pooled.to_dict(),
            "time_to_target_ratio_to_oracle": self.time_to_target_ratio_to_oracle,
            "max_sensory_distance_m": self.max_sensory_distance_m,
            "mean_max_sensory_distance_m": self.mean_max_sensory_distance_m,
            "oracle": self.oracle.to_dict(),
            "oracle_forward_only": self.oracle_forward_only.to_dict(),
            "per_trial": [t.to_dict() for t in self.per_trial],
            "time_to_target_by_leg": self.time_to_target_by_leg,
            "map_shape": self.map_shape,
            "timing": self.timing,
        }

    @classmethod
    def read(cls, path: str | Path) -> TrainingMetrics:
        """Read and check a training ``metrics.json``."""
        f = cls.open_fields(path)
        per_trial = []
        for i, row in enumerate(f.rows("per_trial")):
            if not isinstance(row, dict):
                raise HybridNavError(f"{path}: per_trial[{i}]: must be an object")
            t = Fields(row, path, f"per_trial[{i}].")
            per_trial.append(
                TrialFigures(
                    trial=t.integer("trial"),
                    figures=ReachingFigures.read_fields(t),
                    max_sensory_distance_m=t.number("max_sensory_distance_m"),
                    oracle=ReachingFigures.read_fields(t.nested("oracle")),
                )
            )
        return cls(
            provenance=provenance_of(f),
            model=f.text("model"),
            sim=f.text("sim"),
            mapping=f.text("mapping"),
            n_trials=f.integer("n_trials"),
            n_targets=f.integer("n_targets"),
            test_targets=f.mapping("test_targets"),
            stop_rule=f.text("stop_rule"),
            stop_radius_m=f.number("stop_radius_m"),
            test_step_cap=f.integer("test_step_cap"),
            pooled=ReachingFigures.read_fields(f),
            time_to_target_ratio_to_oracle=f.by_epsilon("time_to_target_ratio_to_oracle"),
            max_sensory_distance_m=f.number("max_sensory_distance_m"),
            mean_max_sensory_distance_m=f.number("mean_max_sensory_distance_m"),
            oracle=ReachingFigures.read_fields(f.nested("oracle")),
            oracle_forward_only=ReachingFigures.read_fields(f.nested("oracle_forward_only")),
            per_trial=per_trial,
            timing=f.mapping("timing"),
            time_to_target_by_leg=_by_leg(f) if "time_to_target_by_leg" in f.doc else {},
            map_shape=f.mapping("map_shape") if "map_shape" in f.doc else {},
        )


def _by_leg(f: Fields) -> dict[str, dict[str, dict[str, float | None]]]:
    legs = f.nested("time_to_target_by_leg")
    return {
        band: {who: legs.nested(band).by_epsilon(who) for who in ("ekm", "oracle")}
        for band in legs.doc
    }
