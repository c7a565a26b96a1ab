"""Training checkpoints: a trial continues bit for bit; one from elsewhere is refused."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hybridnav.control.ekm import EkmModel, EkmSettings
from hybridnav.errors import HybridNavError
from hybridnav.io.hdf5 import atomic_h5
from hybridnav.robot.spec import RobotSpec
from hybridnav.trials.arena import Arena
from hybridnav.trials.assessment import ReachingMetrics
from hybridnav.trials.checkpoint import read_checkpoint, write_checkpoint
from hybridnav.trials.compiled import run_test, train_until
from hybridnav.trials.protocol import ProtocolSettings, TrialStreams, training_targets
from hybridnav.trials.state import start_trial
from hybridnav.world.files import load_world, resolve_world

ARRAYS = ("lattice", "sensory_weights", "control_matrices", "direct_outputs")


def _foreign(path: Path) -> Path:
    """An HDF5 result file of another schema."""
    with atomic_h5(path, "hybridnav.ekm", 1, {}):
        pass
    return path


@pytest.fixture(scope="module")
def arena() -> Arena:
    return Arena.of(RobotSpec(), load_world(resolve_world("open_field")), 8, "slide", 1024, 128)


PROTOCOL = ProtocolSettings(n_trials=1, train_steps=200, chunk_steps=64, test_targets=3)


def test_checkpoint_round_trip_continues_bit_for_bit(tmp_path: Path, arena: Arena) -> None:
    settings = EkmSettings(exploration_initial_mps=0.02, exploration_final_mps=0.002)
    streams = TrialStreams.of(4, 1)
    targets = training_targets(streams, PROTOCOL)
    state = start_trial(EkmModel.initial(settings, streams.generator("init")), arena, streams)
    state.curve_steps.append(0)
    state.curve.append(ReachingMetrics.of([run_test(state.model, arena, PROTOCOL, streams)]))
    train_until(state, 150, targets, arena, PROTOCOL)
    path = tmp_path / "trial_0.h5"
    write_checkpoint(path, state, "fingerprint-a")
    assert [p.name for p in tmp_path.iterdir()] == ["trial_0.h5"]
    restored = read_checkpoint(path, "fingerprint-a", settings, arena, streams)
    assert restored.steps_done == 150
    assert restored.model.updates == state.model.updates
    assert restored.curve_steps == [0]
    assert restored.curve[0].mean_positioning_error_m == state.curve[0].mean_positioning_error_m
    np.testing.assert_array_equal(
        restored.curve[0].time_to_target_steps_per_m, state.curve[0].time_to_target_steps_per_m
    )
    np.testing.assert_array_equal(restored.kernel_state, state.kernel_state)
    train_until(state, 200, targets, arena, PROTOCOL)
    train_until(restored, 200, targets, arena, PROTOCOL)
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(restored.model, name), getattr(state.model, name))
    np.testing.assert_array_equal(restored.kernel_state, state.kernel_state)
    assert restored.model.updates == state.model.updates
    assert restored.steps_done == state.steps_done == 200


def test_checkpoint_from_another_configuration_is_refused(tmp_path: Path, arena: Arena) -> None:
    settings = EkmSettings()
    streams = TrialStreams.of(4, 0)
    state = start_trial(EkmModel.initial(settings, streams.generator("init")), arena, streams)
    state.curve_steps.append(0)
    state.curve.append(ReachingMetrics.of([run_test(state.model, arena, PROTOCOL, streams)]))
    path = tmp_path / "trial_0.h5"
    write_checkpoint(path, state, "fingerprint-a")
    with pytest.raises(HybridNavError, match="fingerprint") as err:
        read_checkpoint(path, "fingerprint-b", settings, arena, streams)
    assert str(path) in str(err.value)
    with pytest.raises(HybridNavError, match=r"schema: expected hybridnav\.ekm_checkpoint"):
        read_checkpoint(_foreign(tmp_path / "ekm.h5"), "fingerprint-a", settings, arena, streams)


def test_checkpoint_before_the_first_test(tmp_path: Path, arena: Arena) -> None:
    settings = EkmSettings()
    streams = TrialStreams.of(4, 0)
    state = start_trial(EkmModel.initial(settings, streams.generator("init")), arena, streams)
    train_until(state, 64, training_targets(streams, PROTOCOL), arena, PROTOCOL)
    write_checkpoint(tmp_path / "trial_0.h5", state, "f")
    restored = read_checkpoint(tmp_path / "trial_0.h5", "f", settings, arena, streams)
    assert restored.steps_done == 64
    assert restored.curve == []
