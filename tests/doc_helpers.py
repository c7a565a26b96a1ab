"""Result documents for tests that read them: built by the documents' own types, so they are
what the verbs write."""

from __future__ import annotations

from hybridnav.io.metrics import ReachingFigures, TrainingMetrics, TrialFigures

PROVENANCE = {"config_yaml": "", "seed": 0, "hybridnav_version": "0", "git_commit": "x",
              "created_utc": ""}  # fmt: skip


def figures(
    e_m: float, p: dict[str, float] | None = None, t: dict[str, float | None] | None = None
) -> ReachingFigures:
    """E, and P and T by epsilon key (``"0.005"``), of a made-up test."""
    return ReachingFigures(
        mean_positioning_error_m=e_m,
        median_positioning_error_m=e_m,
        reach_probability=p or {"0.005": 1.0, "0.025": 1.0},
        time_to_target_steps_per_m=t or {"0.005": 20.0, "0.025": 10.0},
        capped_fraction=0.0,
    )


def training_metrics(
    pooled: ReachingFigures, sim: str = "kinematic", max_d_m: float = 0.14
) -> TrainingMetrics:
    """A one-trial ``metrics.json`` of ``hnav train`` with ``pooled`` as every figure."""
    return TrainingMetrics(
        provenance=PROVENANCE, model="ekm.h5", sim=sim, mapping="indirect", n_trials=1,
        n_targets=10, test_targets={}, stop_rule="coast", stop_radius_m=0.002, test_step_cap=50,
        pooled=pooled, time_to_target_ratio_to_oracle={}, max_sensory_distance_m=max_d_m,
        mean_max_sensory_distance_m=max_d_m, oracle=pooled, oracle_forward_only=pooled,
        per_trial=[TrialFigures(0, pooled, max_d_m, pooled)],
    )  # fmt: skip
