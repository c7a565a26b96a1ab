"""The §3.1 protocol through backend calls: it is the compiled loop on the kinematic backend,
and ``hnav train`` / ``hnav eval`` run it on pybullet."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import hnav

from hybridnav.control.ekm import EkmModel, EkmSettings
from hybridnav.io.ekm_file import read_model
from hybridnav.robot.spec import RobotSpec
from hybridnav.trials.arena import Arena
from hybridnav.trials.assessment import ReachingMetrics
from hybridnav.trials.backend import OnBackend, run_test_on_backend
from hybridnav.trials.compiled import run_test, train_until
from hybridnav.trials.engine import TrialJob, run_trial
from hybridnav.trials.protocol import ProtocolSettings, TrialStreams, training_targets
from hybridnav.trials.state import start_trial
from hybridnav.world.files import load_world, resolve_world
from hybridnav.world.model import World


@pytest.fixture(scope="module")
def open_field() -> World:
    return load_world(resolve_world("open_field"))


def _trained_model(world: World, steps: int = 3000) -> EkmModel:
    """A map trained briefly by the compiled loop: good enough to reach targets (driven, as
    the §3.1 protocol drives it, reversing toward any target behind)."""
    settings = EkmSettings(anneal_steps=steps, mirror_max_distance_m=None)
    protocol = ProtocolSettings(n_trials=1, train_steps=steps)
    arena = Arena.of(RobotSpec(), world, 8, "slide", 1024, 128)
    streams = TrialStreams.of(0, 0)
    trial = start_trial(EkmModel.initial(settings, streams.generator("init")), arena, streams)
    train_until(trial, steps, training_targets(streams, protocol), arena, protocol)
    return trial.model


@pytest.mark.parametrize("exploration_mps", [0.0, 0.02])
def test_backend_training_on_kinematic_is_the_compiled_loop(
    open_field: World, exploration_mps: float
) -> None:
    """Trained in two pieces through backend calls: the compiled loop's map, bit for bit."""
    settings = EkmSettings(
        exploration_initial_mps=exploration_mps,
        exploration_final_mps=exploration_mps / 10,
        anneal_steps=200,
    )
    protocol = ProtocolSettings(n_trials=1, train_steps=300, chunk_steps=77)
    arena = Arena.of(RobotSpec(), open_field, 8, "slide", 1024, 128)
    streams = TrialStreams.of(3, 0)
    trial = start_trial(EkmModel.initial(settings, streams.generator("init")), arena, streams)
    reference = trial.model.copy()
    train_until(trial, 300, training_targets(streams, protocol), arena, protocol)

    testbed = OnBackend({"name": "kinematic"}, RobotSpec(), open_field, arena)
    engine = testbed.engine(reference, protocol, streams)
    engine.train_until(120)
    engine.train_until(300)
    engine.close()
    assert engine.steps_done == 300
    assert reference.updates == trial.model.updates == 299
    np.testing.assert_array_equal(reference.sensory_weights, trial.model.sensory_weights)
    np.testing.assert_array_equal(reference.control_matrices, trial.model.control_matrices)


def test_backend_test_on_kinematic_follows_the_compiled_test(open_field: World) -> None:
    """Noise off, the same targets: the same ticks and resting distances target by target."""
    model = _trained_model(open_field)
    robot = RobotSpec(noise=False)
    arena = Arena.of(robot, open_field, 8, "slide", 1024, 128)
    protocol = ProtocolSettings(test_targets=6)
    streams = TrialStreams.of(0, 0)
    compiled = run_test(model, arena, protocol, streams)
    backend = run_test_on_backend(
        model, OnBackend({"name": "kinematic"}, robot, open_field, arena), protocol, streams
    )
    np.testing.assert_array_equal(backend.legs_m, compiled.legs_m)
    np.testing.assert_array_equal(backend.ticks, compiled.ticks)
    np.testing.assert_allclose(backend.final_m, compiled.final_m, atol=1e-9)
    # closest approach is taken every 128 ms, not every substep: never closer than the
    # compiled loop's, never within an epsilon earlier, and mostly within one period of it
    # (a pass that dips inside an epsilon between two samples is seen only on the return)
    assert np.all(backend.closest_m >= compiled.closest_m - 1e-12)
    both = np.isfinite(compiled.first_steps) & np.isfinite(backend.first_steps)
    late = backend.first_steps[both] - compiled.first_steps[both]
    assert np.all(late >= -1e-12)
    assert np.mean(late <= 1 / 8 + 1e-12) > 0.8
    assert not np.any(np.isfinite(backend.first_steps) & ~np.isfinite(compiled.first_steps))
    metrics = ReachingMetrics.of([backend])
    assert metrics.mean_positioning_error_m < 0.005


def test_oracle_runs_on_a_backend(open_field: World) -> None:
    model = _trained_model(open_field, steps=200)
    robot = RobotSpec()
    arena = Arena.of(robot, open_field, 8, "slide", 1024, 128)
    where = OnBackend({"name": "kinematic"}, robot, open_field, arena)
    protocol = ProtocolSettings(test_targets=4)
    oracle = run_test_on_backend(model, where, protocol, TrialStreams.of(1, 0), "oracle")
    # the model-predictive oracle stops within a few millimetres of every target
    assert float(oracle.final_m.max()) < 0.01


def test_backend_trial_fine_tunes_a_copy(open_field: World) -> None:
    model = _trained_model(open_field, steps=500)
    robot = RobotSpec()
    arena = Arena.of(robot, open_field, 8, "slide", 1024, 128)
    protocol = ProtocolSettings(
        n_trials=1, train_steps=40, test_interval_steps=20, test_targets=3, workers=1
    )
    where = OnBackend({"name": "kinematic"}, robot, open_field, arena)
    before = model.copy()
    outcome = run_trial(
        TrialJob(where, model.settings, protocol, 0, 0, model, final_evaluation=True)
    )
    assert outcome.curve_steps == [0, 20, 40]
    assert outcome.steps_done == 40
    assert outcome.model.updates == model.updates + 39
    assert outcome.final is not None
    # the job's map is trained, the map it was given is not
    np.testing.assert_array_equal(model.control_matrices, before.control_matrices)
    assert not np.array_equal(outcome.model.control_matrices, model.control_matrices)


# -- pybullet from the command line ----------------------------------------------------------

TINY = (
    "sim=pybullet_fast",
    "protocol=smoke",
    "protocol.train_steps=30",
    "protocol.test_interval_steps=30",
    "protocol.test_targets=3",
    "protocol.n_trials=1",
)


@pytest.mark.bullet
def test_train_and_eval_on_pybullet(tmp_path: Path) -> None:
    pytest.importorskip("pybullet")
    base = hnav("train", *TINY[1:], f"paths.output_dir={tmp_path / 'base'}", cwd=tmp_path)
    assert base.returncode == 0, base.stderr
    init = tmp_path / "base" / "ekm.h5"
    tuned = hnav(
        "train", *TINY, f"init_model={init}", f"paths.output_dir={tmp_path / 'tuned'}", cwd=tmp_path
    )
    assert tuned.returncode == 0, tuned.stderr
    assert "fine-tuning 1 indirect trial(s) for 30 steps on the pybullet backend" in tuned.stdout
    assert "note:" not in tuned.stdout  # a trained map stays near its targets
    model = read_model(tmp_path / "tuned" / "ekm.h5")
    assert model.curve is not None
    assert model.curve.steps.tolist() == [0, 30]
    start = read_model(init).models[0].updates
    assert model.models[0].updates == start + 29
    doc = json.loads((tmp_path / "tuned" / "metrics.json").read_text())
    assert doc["sim"] == "pybullet"
    assert "substep_ms: 8" in doc["config_yaml"]

    evaluated = hnav(
        "eval", *TINY, f"model={init}", f"paths.output_dir={tmp_path / 'eval'}", cwd=tmp_path
    )
    assert evaluated.returncode == 0, evaluated.stderr
    doc = json.loads((tmp_path / "eval" / "metrics.json").read_text())
    assert doc["n_targets"] == 3
    assert 0.0 <= doc["mean_positioning_error_m"] < 0.5


@pytest.mark.bullet
def test_resume_on_pybullet_is_refused(tmp_path: Path) -> None:
    pytest.importorskip("pybullet")
    result = hnav("train", *TINY, f"resume={tmp_path}", cwd=tmp_path)
    assert result.returncode == 2
    line = result.stderr.strip().splitlines()[-1]
    assert line.startswith("hnav: error: resume: ")
    assert "pybullet backend" in line


def test_a_pinned_trial_is_warned_about(open_field: World) -> None:
    """In a box barely larger than the robot every move touches a wall: the trial says so."""
    from dataclasses import replace

    from hybridnav.world.model import Bounds

    box = replace(open_field, bounds=Bounds(-0.03, -0.03, 0.03, 0.03))
    robot = RobotSpec()
    arena = Arena.of(robot, box, 8, "slide", 1024, 128)
    protocol = ProtocolSettings(
        n_trials=1, train_steps=20, test_interval_steps=20, test_targets=1, test_step_cap=2
    )
    where = OnBackend({"name": "kinematic"}, robot, box, arena)
    lines: list[str] = []
    run_trial(TrialJob(where, EkmSettings(), protocol, 0, 0), lines.append)
    warnings = [line for line in lines if line.startswith("warning: trial 0 was against a surface")]
    assert len(warnings) == 1, lines
    assert "steps 0-20" in warnings[0]
    assert "world=open_field_large" in warnings[0]
    # and an open field gives none
    lines.clear()
    where = OnBackend(
        {"name": "kinematic"}, robot, open_field, Arena.of(robot, open_field, 8, "slide", 1024, 128)
    )
    run_trial(TrialJob(where, EkmSettings(), protocol, 0, 0), lines.append)
    assert not [line for line in lines if line.startswith("warning")], lines


@pytest.mark.bullet
def test_training_from_scratch_near_walls_says_where_to_train(tmp_path: Path) -> None:
    pytest.importorskip("pybullet")
    short = ("protocol.train_steps=4", "protocol.test_interval_steps=4", "protocol.test_step_cap=2")
    result = hnav("train", *TINY, *short, f"paths.output_dir={tmp_path}", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "walls of open_field are 2 m away" in result.stdout
    assert "world=open_field_large" in result.stdout
