"""The §3.1 protocol: the compiled training loop is the runtime, tests are fixed, trials resume."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hybridnav.control.ekm import EkmModel, EkmSettings
from hybridnav.errors import HybridNavError
from hybridnav.robot.spec import RobotSpec
from hybridnav.runtime.events import EventKind
from hybridnav.trials.arena import Arena
from hybridnav.trials.assessment import ReachingMetrics
from hybridnav.trials.backend import train_in_runtime
from hybridnav.trials.compiled import CompiledKinematic, run_test, train_until
from hybridnav.trials.engine import TrialJob, run_trial, run_trials
from hybridnav.trials.protocol import ProtocolSettings, TrialStreams, training_targets
from hybridnav.trials.state import start_trial
from hybridnav.world.files import load_world, resolve_world


@pytest.fixture(scope="module")
def open_field():  # type: ignore[no-untyped-def]
    return load_world(resolve_world("open_field"))


def _arena(world, robot: RobotSpec | None = None) -> Arena:  # type: ignore[no-untyped-def]
    return Arena.of(robot or RobotSpec(), world, 8, "slide", 1024, 128)


def _start(settings: EkmSettings, arena: Arena, streams: TrialStreams):  # type: ignore[no-untyped-def]
    """A trial at step 0 with the untrained map of its init stream."""
    return start_trial(EkmModel.initial(settings, streams.generator("init")), arena, streams)


@pytest.mark.parametrize(
    ("mapping", "exploration_mps"), [("indirect", 0.0), ("indirect", 0.02), ("direct", 0.03)]
)
def test_compiled_training_gives_the_runtimes_arrays(
    open_field, mapping: str, exploration_mps: float
) -> None:
    """300 training steps in the runtime and in the compiled loop: identical, bit for bit."""
    steps = 300
    settings = EkmSettings(
        mapping=mapping,  # type: ignore[arg-type]
        exploration_initial_mps=exploration_mps,
        exploration_final_mps=exploration_mps / 10,
        anneal_steps=200,
    )
    # chunks shorter than the run exercise the carry-over of noise drawn ahead
    protocol = ProtocolSettings(n_trials=1, train_steps=steps, chunk_steps=77)
    arena = _arena(open_field)
    streams = TrialStreams.of(3, 0)
    trial = _start(settings, arena, streams)
    reference = trial.model.copy()
    targets = training_targets(streams, protocol)
    trace = np.zeros((steps, 5))
    train_until(trial, steps, targets, arena, protocol, trace)

    result = train_in_runtime(reference, RobotSpec(), open_field, protocol, streams, steps)
    assert result.events is not None
    reach = result.events.event == EventKind.REACH
    np.testing.assert_array_equal(result.events.pose[reach], trace[:, :3])
    np.testing.assert_array_equal(result.events.c_p[reach], trace[:, 3:5])
    assert reference.updates == trial.model.updates == steps - 1
    np.testing.assert_array_equal(reference.sensory_weights, trial.model.sensory_weights)
    np.testing.assert_array_equal(reference.control_matrices, trial.model.control_matrices)
    np.testing.assert_array_equal(reference.direct_outputs, trial.model.direct_outputs)
    # and it learned something: the map moved away from its initial grid
    assert not np.array_equal(
        trial.model.sensory_weights, _start(settings, arena, streams).model.sensory_weights
    )


def test_the_test_is_fixed_and_leaves_training_alone(open_field) -> None:
    """Two tests of one map agree exactly; testing mid-training does not change training."""
    settings = EkmSettings()
    protocol = ProtocolSettings(n_trials=1, train_steps=400, test_targets=5)
    arena = _arena(open_field)
    streams = TrialStreams.of(1, 0)
    targets = training_targets(streams, protocol)
    a, b = _start(settings, arena, streams), _start(settings, arena, streams)
    train_until(a, 400, targets, arena, protocol)
    train_until(b, 200, targets, arena, protocol)
    first = run_test(b.model, arena, protocol, streams)
    second = run_test(b.model, arena, protocol, streams)
    np.testing.assert_array_equal(first.final_m, second.final_m)
    train_until(b, 400, targets, arena, protocol)
    np.testing.assert_array_equal(a.model.control_matrices, b.model.control_matrices)


def test_oracle_reaches_every_target_precisely(open_field) -> None:
    """The oracle floor: every target within 25 mm, E of a couple of millimetres, no cap."""
    protocol = ProtocolSettings(n_trials=1, test_targets=10)
    model = _start(EkmSettings(), _arena(open_field), TrialStreams.of(0, 0)).model
    result = run_test(model, _arena(open_field), protocol, TrialStreams.of(0, 0), "oracle")
    metrics = ReachingMetrics.of([result])
    assert metrics.capped_fraction == 0.0
    assert metrics.mean_positioning_error_m < 0.003
    k = protocol.epsilons_m.index(0.025)
    assert metrics.reach_probability[k] == 1.0
    # a Khepera covers at most 0.164 m per 1.024 s step: no faster than ~6.1 steps/m
    assert 6.0 < metrics.time_to_target_steps_per_m[k] < 12.0
    np.testing.assert_allclose(
        result.legs_m[1:], np.linalg.norm(np.diff(_targets(protocol), axis=0), axis=1)
    )


def _targets(protocol: ProtocolSettings) -> np.ndarray:
    from hybridnav.trials.protocol import disc_targets

    return disc_targets(
        TrialStreams.of(0, 0).generator("test").spawn(3)[0],
        protocol.test_targets,
        protocol.test_disc_radius_m,
    )


@pytest.mark.parametrize(
    ("reversal", "train_steps", "anneal_steps"),
    [
        ("none", 3000, EkmSettings().anneal_steps),
        # the mirror needs a map that has self-organised first: at 3000-6000 steps it left
        # most of 12 short trainings unable to reach (E 150-400 mm), at 20,000 one in four
        ("mirror", 20000, 16000),
    ],
)
def test_ci_sized_training_learns_to_reach(
    open_field, reversal: str, train_steps: int, anneal_steps: int
) -> None:
    """A short training from a random map: >= 80 % of 20 test targets within 25 mm."""
    protocol = ProtocolSettings(
        n_trials=1, train_steps=train_steps, test_interval_steps=train_steps, test_targets=20
    )
    settings = EkmSettings(reversal=reversal, anneal_steps=anneal_steps)
    outcome = run_trial(
        TrialJob(CompiledKinematic(_arena(open_field)), settings, protocol, seed=0, trial=0)
    )
    untrained, trained = outcome.curve[0], outcome.curve[-1]
    k = protocol.epsilons_m.index(0.025)
    assert outcome.curve_steps == [0, train_steps]
    assert trained.reach_probability[k] >= 0.8
    assert trained.mean_positioning_error_m < untrained.mean_positioning_error_m


def test_resumed_trial_is_bit_identical(open_field, tmp_path: Path) -> None:
    """Killed after its second test, resumed from the checkpoint: the same arrays as one go."""
    protocol = ProtocolSettings(
        n_trials=1, train_steps=900, test_interval_steps=300, test_targets=4, chunk_steps=128
    )
    arena = _arena(open_field)
    job = TrialJob(CompiledKinematic(arena), EkmSettings(), protocol, seed=5, trial=0)
    whole = run_trial(job)
    checkpointed = replace(job, checkpoint=str(tmp_path / "trial_0.h5"), fingerprint="f")
    partial = run_trial(replace(checkpointed, stop_after_step=300))
    assert partial.steps_done == 300
    resumed = run_trial(replace(checkpointed, resume=True))
    assert resumed.curve_steps == whole.curve_steps == [0, 300, 600, 900]
    for name in ("sensory_weights", "control_matrices", "direct_outputs"):
        np.testing.assert_array_equal(getattr(resumed.model, name), getattr(whole.model, name))
    assert resumed.model.updates == whole.model.updates
    assert [c.mean_positioning_error_m for c in resumed.curve] == [
        c.mean_positioning_error_m for c in whole.curve
    ]
    with pytest.raises(HybridNavError, match="fingerprint"):
        run_trial(replace(checkpointed, fingerprint="other", resume=True))


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("stop_rule", "halt", "protocol.stop_rule"),
        ("epsilons_m", (0.01, 0.005), "protocol.epsilons_m"),
        ("n_trials", 0, "protocol.n_trials"),
        ("test_disc_radius_m", -1.0, "protocol.test_disc_radius_m"),
    ],
)
def test_bad_protocol_settings_are_named(field: str, value: object, message: str) -> None:
    with pytest.raises(HybridNavError, match=message):
        ProtocolSettings(**{field: value})  # type: ignore[arg-type]


@pytest.mark.slow
def test_paper_scale_protocol_meets_the_targets(open_field) -> None:
    """5 trials x 100,000 steps per mapping, as ``hnav train`` runs them (about 25 s).

    The issue's accuracy targets for the indirect map, and better than direct on each.
    """
    from hybridnav.trials.assessment import evaluation_of

    protocol = ProtocolSettings()
    direct = EkmSettings(
        mapping="direct",
        direction_band_rad=0.3,
        exploration_initial_mps=0.03,
        exploration_final_mps=0.03,
        reversal="none",
    )
    # train.yaml: the §3.1 protocol reverses toward any target behind
    indirect_settings = EkmSettings(mirror_max_distance_m=None)
    found = {}
    for name, settings in (("indirect", indirect_settings), ("direct", direct)):
        jobs = [
            TrialJob(
                CompiledKinematic(_arena(open_field)),
                settings,
                protocol,
                0,
                r,
                final_evaluation=True,
            )
            for r in range(protocol.n_trials)
        ]
        outcomes = run_trials(jobs, protocol.n_workers(), progress=False)
        found[name] = evaluation_of(
            [o.final for o in outcomes if o.final], [o.model for o in outcomes]
        )
    k5, k25 = protocol.epsilons_m.index(0.005), protocol.epsilons_m.index(0.025)
    indirect, baseline = found["indirect"].pooled, found["direct"].pooled
    assert indirect.mean_positioning_error_m <= 0.0015  # issue 15: E <= 1.5 mm
    assert indirect.reach_probability[k5] >= 0.95
    assert indirect.reach_probability[k25] >= 0.99
    assert indirect.mean_positioning_error_m < baseline.mean_positioning_error_m
    assert indirect.reach_probability[k5] > baseline.reach_probability[k5]
    assert indirect.time_to_target_steps_per_m[k25] < baseline.time_to_target_steps_per_m[k25]
    assert max(found["indirect"].max_distance_m) > max(found["direct"].max_distance_m)
    # issue 15: T(25 mm) <= 9 steps/m and <= 1.15 x the oracle's on the same targets
    oracle = found["indirect"].oracle.time_to_target_steps_per_m[k25]
    assert indirect.time_to_target_steps_per_m[k25] <= min(9.0, 1.15 * oracle)
