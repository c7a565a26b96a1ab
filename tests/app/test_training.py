"""hnav train / eval / figures as tasks: the files they write, reproducibility, resume."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from hybridnav.app.figures import draw_figures
from hybridnav.app.training import (
    _fingerprint,
    build_ekm_settings,
    build_protocol,
    build_testbed,
    evaluate_model,
    train,
)
from hybridnav.errors import HybridNavError
from hybridnav.io.ekm_file import ModelFile, read_model
from hybridnav.resources import data_dir
from hybridnav.trials.engine import TrialJob, run_trial

TINY = (
    "protocol=smoke",
    "protocol.n_trials=2",
    "protocol.train_steps=400",
    "protocol.test_interval_steps=200",
    "protocol.test_targets=5",
    "protocol.workers=1",
)
ARRAYS = ("sensory_weights", "control_matrices", "direct_outputs")
BY_EPSILON = ("reach_probability", "time_to_target_steps_per_m")
METRIC_KEYS = ("mean_positioning_error_m", "median_positioning_error_m", "capped_fraction")


def _compose(verb: str, out: Path, *overrides: str) -> Any:
    with initialize_config_dir(config_dir=str(data_dir("conf")), version_base="1.3"):
        return compose(verb, overrides=[*TINY, *overrides, f"paths.output_dir={out}"])


def _train(out: Path, *overrides: str) -> ModelFile:
    path = train(_compose("train", out, *overrides))
    assert path == out / "ekm.h5"
    return read_model(path)


def _assert_same_maps(a: ModelFile, b: ModelFile) -> None:
    assert len(a.models) == len(b.models)
    for x, y in zip(a.models, b.models, strict=True):
        for name in ARRAYS:
            np.testing.assert_array_equal(getattr(x, name), getattr(y, name))
        assert x.updates == y.updates


def _strict_json(path: Path) -> dict[str, Any]:
    def refuse(token: str) -> None:
        raise AssertionError(f"{path} holds {token}")

    return json.loads(path.read_text(), parse_constant=refuse)


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> Callable[[str], Path]:
    """Run folders trained once per module: ``indirect`` and ``direct``."""
    made: dict[str, Path] = {}
    overrides = {"indirect": (), "direct": ("reacher=ekm_direct",)}

    def get(name: str) -> Path:
        if name not in made:
            out = tmp_path_factory.mktemp(name)
            _train(out, *overrides[name])
            made[name] = out
        return made[name]

    return get


def test_train_writes_model_and_metrics_and_removes_checkpoints(runs) -> None:
    out = runs("indirect")
    assert sorted(p.name for p in out.iterdir()) == ["ekm.h5", "metrics.json"]
    model = read_model(out / "ekm.h5")
    assert model.attrs["n_trials"] == 2
    assert len(model.models) == 2
    assert model.attrs["training_steps"] == 400
    assert model.attrs["mapping"] == "indirect"
    assert model.attrs["seed"] == 0
    assert json.loads(model.attrs["protocol_json"])["train_steps"] == 400
    assert model.curve is not None
    np.testing.assert_array_equal(model.curve.steps, [0, 200, 400])
    assert model.curve.mean_positioning_error_m.shape == (2, 3)
    assert model.curve.reach_probability.shape == (2, 3, 25)
    # training helps even this little: the final test beats the untrained one in every trial
    assert (
        model.curve.mean_positioning_error_m[:, -1] < model.curve.mean_positioning_error_m[:, 0]
    ).all()
    assert all(m.updates > 0 for m in model.models)


def _assert_metrics_block(block: dict[str, Any]) -> None:
    for key in METRIC_KEYS:
        assert isinstance(block[key], float), key
    for key in BY_EPSILON:
        values = block[key]
        assert {"0.001", "0.005", "0.01", "0.025"} <= set(values), key
        assert len(values) == 25
        for v in values.values():
            assert v is None or (isinstance(v, float) and math.isfinite(v)), (key, v)
    assert all(0.0 <= p <= 1.0 for p in block["reach_probability"].values())


def _leaves(value: Any) -> list[Any]:
    if isinstance(value, dict):
        return [x for v in value.values() for x in _leaves(v)]
    if isinstance(value, list):
        return [x for v in value for x in _leaves(v)]
    return [value]


def test_metrics_json_layout(runs) -> None:
    out = runs("indirect")
    doc = _strict_json(out / "metrics.json")
    assert doc["schema"] == "hybridnav.metrics"
    assert doc["schema_version"] == 2
    assert doc["n_trials"] == 2
    assert doc["n_targets"] == 5
    assert doc["mapping"] == "indirect"
    assert doc["model"] == str(out / "ekm.h5")
    assert doc["seed"] == 0
    assert "protocol:" in doc["config_yaml"]
    assert doc["git_commit"]
    assert doc["test_targets"]["radius_m"] == 0.5
    assert doc["test_targets"]["mean_leg_m"] > 0
    _assert_metrics_block(doc)
    _assert_metrics_block(doc["oracle"])
    _assert_metrics_block(doc["oracle_forward_only"])
    ratio = doc["time_to_target_ratio_to_oracle"]
    assert set(ratio) == set(doc["time_to_target_steps_per_m"])
    for key, r in ratio.items():
        t, o = (
            doc["time_to_target_steps_per_m"][key],
            doc["oracle"]["time_to_target_steps_per_m"][key],
        )
        assert r == (None if t is None or o is None else pytest.approx(t / o))
    assert 0.0 <= doc["capped_fraction"] <= 1.0
    assert len(doc["per_trial"]) == 2
    for r, trial in enumerate(doc["per_trial"]):
        assert trial["trial"] == r
        _assert_metrics_block(trial)
        _assert_metrics_block(trial["oracle"])
        assert trial["max_sensory_distance_m"] > 0
    pooled = np.mean([t["mean_positioning_error_m"] for t in doc["per_trial"]])
    assert doc["mean_positioning_error_m"] == pytest.approx(pooled)
    # the oracle is the best the robot can do: it positions better than the 400-step map
    assert doc["oracle"]["mean_positioning_error_m"] < doc["mean_positioning_error_m"]
    metrics = {k: v for k, v in doc.items() if k not in ("timing",)}
    for leaf in _leaves(metrics):
        assert leaf is None or isinstance(leaf, str | int | float), leaf
        if isinstance(leaf, float):
            assert math.isfinite(leaf)


def test_final_curve_point_is_the_metrics_test(runs) -> None:
    out = runs("indirect")
    model = read_model(out / "ekm.h5")
    doc = _strict_json(out / "metrics.json")
    assert model.curve is not None
    for r, trial in enumerate(doc["per_trial"]):
        assert trial["mean_positioning_error_m"] == model.curve.mean_positioning_error_m[r, -1]


def test_same_seed_gives_identical_maps_and_another_seed_does_not(runs, tmp_path: Path) -> None:
    first = read_model(runs("indirect") / "ekm.h5")
    again = _train(tmp_path / "again")
    _assert_same_maps(first, again)
    assert first.curve is not None
    assert again.curve is not None
    np.testing.assert_array_equal(
        first.curve.mean_positioning_error_m, again.curve.mean_positioning_error_m
    )
    other = _train(tmp_path / "other", "seed=1")
    assert other.attrs["seed"] == 1
    assert not np.array_equal(first.models[0].control_matrices, other.models[0].control_matrices)


def test_ekm_direct_trains_a_direct_mapping_file(runs) -> None:
    out = runs("direct")
    model = read_model(out / "ekm.h5")
    assert model.attrs["mapping"] == "direct"
    assert model.settings.mapping == "direct"
    assert model.settings.direction_band_rad == 0.3
    assert model.settings.exploration_initial_mps == 0.03
    assert _strict_json(out / "metrics.json")["mapping"] == "direct"


@pytest.mark.parametrize("mapping", ["indirect", "direct"])
def test_eval_of_a_trained_model_repeats_the_training_test(runs, tmp_path: Path, mapping) -> None:
    run = runs(mapping)
    path = evaluate_model(_compose("eval", tmp_path, f"model={run / 'ekm.h5'}"))
    assert path == tmp_path / "metrics.json"
    evaluated = _strict_json(path)
    trained = _strict_json(run / "metrics.json")
    assert evaluated["model"] == str(run / "ekm.h5")
    assert evaluated["mapping"] == mapping
    for key in (*METRIC_KEYS, *BY_EPSILON, "oracle", "per_trial", "test_targets"):
        assert evaluated[key] == trained[key], key


def test_eval_of_a_missing_model_names_the_file(tmp_path: Path) -> None:
    missing = tmp_path / "nope" / "ekm.h5"
    with pytest.raises(HybridNavError, match="no such file") as err:
        evaluate_model(_compose("eval", tmp_path, f"model={missing}"))
    assert str(missing) in str(err.value)
    assert not (tmp_path / "metrics.json").exists()


def test_init_model_continues_from_the_saved_map(runs, tmp_path: Path) -> None:
    run = runs("indirect")
    start = read_model(run / "ekm.h5")
    best = start.trial_model()
    continued = _train(tmp_path / "continued", f"init_model={run / 'ekm.h5'}")
    fresh = start  # the same config without init_model
    for m in continued.models:
        assert m.updates == best.updates + fresh.models[0].updates
    assert not np.array_equal(
        continued.models[0].control_matrices, fresh.models[0].control_matrices
    )
    # a trained map starts far better than an untrained one
    assert continued.curve is not None
    assert fresh.curve is not None
    assert (
        continued.curve.mean_positioning_error_m[:, 0] < fresh.curve.mean_positioning_error_m[:, 0]
    ).all()


def test_init_model_trial_picks_the_trial(runs, tmp_path: Path) -> None:
    run = runs("indirect")
    start = read_model(run / "ekm.h5")
    one = _train(tmp_path / "one", f"init_model={run / 'ekm.h5'}", "model_trial=1")
    assert one.curve is not None
    # the test at step 0 is the start map's final test (same test targets and noise)
    assert start.curve is not None
    assert one.curve.mean_positioning_error_m[1, 0] == start.curve.mean_positioning_error_m[1, -1]
    with pytest.raises(HybridNavError, match=r"model_trial"):
        _train(tmp_path / "bad", f"init_model={run / 'ekm.h5'}", "model_trial=7")


def _assert_resumed(printed: str, resumed: ModelFile, whole: ModelFile) -> None:
    """Both trials resumed from their step-200 checkpoints, not from scratch (only the test at
    step 400 ran again), and the maps and curves are the uninterrupted run's, bit for bit."""
    for r in (0, 1):
        assert f"trial {r}: step     400/400" in printed
        assert f"trial {r}: step     200/400" not in printed
    _assert_same_maps(resumed, whole)
    assert resumed.curve is not None
    assert whole.curve is not None
    for name in ("steps", "mean_positioning_error_m", "reach_probability"):
        np.testing.assert_array_equal(getattr(resumed.curve, name), getattr(whole.curve, name))


def _kill_after(cfg: Any, out: Path, step: int, trials: Sequence[int] | None = None) -> None:
    """What a killed ``train`` leaves: each trial's (or ``trials``') checkpoint after its test
    at ``step``."""
    fingerprint = _fingerprint(cfg)
    settings, testbed, protocol = build_ekm_settings(cfg), build_testbed(cfg), build_protocol(cfg)
    (out / "checkpoints").mkdir(parents=True, exist_ok=True)  # as train makes it
    for r in range(protocol.n_trials) if trials is None else trials:
        partial = run_trial(
            TrialJob(
                testbed=testbed,
                settings=settings,
                protocol=protocol,
                seed=int(cfg.seed),
                trial=r,
                checkpoint=str(out / "checkpoints" / f"trial_{r}.h5"),
                fingerprint=fingerprint,
                stop_after_step=step,
            )
        )
        assert partial.steps_done == step


def test_resume_from_a_killed_run_gives_the_uninterrupted_maps(
    runs, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    whole = read_model(runs("indirect") / "ekm.h5")
    killed = tmp_path / "killed"
    _kill_after(_compose("train", killed), killed, 200)
    capsys.readouterr()
    assert sorted(p.name for p in (killed / "checkpoints").iterdir()) == [
        "trial_0.h5",
        "trial_1.h5",
    ]
    resumed = _train(tmp_path / "resumed", f"resume={killed}")
    # it continued from the checkpoints: only the test at step 400 ran again
    _assert_resumed(capsys.readouterr().out, resumed, whole)
    assert not (tmp_path / "resumed" / "checkpoints").exists()
    resumed_doc = _strict_json(tmp_path / "resumed" / "metrics.json")
    whole_doc = _strict_json(runs("indirect") / "metrics.json")
    assert resumed_doc["per_trial"] == whole_doc["per_trial"]


def test_resume_in_place_gives_the_uninterrupted_maps(
    runs, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    whole = read_model(runs("indirect") / "ekm.h5")
    cfg = _compose("train", tmp_path)
    _kill_after(cfg, tmp_path, 200)
    capsys.readouterr()
    resumed = _train(tmp_path, f"resume={tmp_path}")
    # it continued from the checkpoints in place: only the test at step 400 ran again
    _assert_resumed(capsys.readouterr().out, resumed, whole)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ekm.h5", "metrics.json"]


class _Killed(BaseException):
    """A kill in the middle of a write (a BaseException: no ``except Exception`` stops it)."""


def test_resume_in_place_after_a_kill_mid_checkpoint_write(
    runs, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import h5py

    whole = read_model(runs("indirect") / "ekm.h5")
    cfg = _compose("train", tmp_path)
    _kill_after(cfg, tmp_path, 200)
    checkpoints = tmp_path / "checkpoints"
    at_200 = {p.name: p.read_bytes() for p in checkpoints.iterdir()}
    assert sorted(at_200) == ["trial_0.h5", "trial_1.h5"]

    # trial 0 trains on to its test at step 400 and is killed while writing that checkpoint,
    # half its datasets written; whatever the file being written held on disk then stays, as
    # a SIGKILL (which runs no cleanup) leaves it
    setitem = h5py.Group.__setitem__
    left: dict[str, bytes] = {}

    def kill_halfway(group: Any, name: str, value: Any) -> None:
        if name == "kernel_state" and Path(group.file.filename).parent == checkpoints:
            group.file.flush()
            left[group.file.filename] = Path(group.file.filename).read_bytes()
            raise _Killed
        setitem(group, name, value)

    monkeypatch.setattr(h5py.Group, "__setitem__", kill_halfway)
    job = TrialJob(
        testbed=build_testbed(cfg),
        settings=build_ekm_settings(cfg),
        protocol=build_protocol(cfg),
        seed=int(cfg.seed),
        trial=0,
        checkpoint=str(checkpoints / "trial_0.h5"),
        fingerprint=_fingerprint(cfg),
        resume=True,
    )
    with pytest.raises(_Killed):
        run_trial(job)
    monkeypatch.undo()
    assert len(left) == 1
    for name, partial in left.items():
        Path(name).write_bytes(partial)
    # the interrupted write left no partial file under a final name: each trial_<r>.h5 is
    # still its complete step-200 checkpoint, what was being written only under another name
    after_kill = {p.name: p.read_bytes() for p in checkpoints.iterdir()}
    changed = sorted(n for n, data in at_200.items() if after_kill.get(n) != data)
    assert changed == [], f"the interrupted write left a partial {changed} under its final name"
    (stray,) = set(after_kill) - set(at_200)
    assert not re.fullmatch(r"trial_\d+\.h5", stray), stray

    capsys.readouterr()
    resumed = _train(tmp_path, f"resume={tmp_path}")
    # both trials resumed from their step-200 checkpoints, not from the half-written file
    _assert_resumed(capsys.readouterr().out, resumed, whole)
    # the half-written file went with the checkpoints
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ekm.h5", "metrics.json"]


def test_resume_from_another_configuration_is_refused(tmp_path: Path) -> None:
    killed = tmp_path / "killed"
    _kill_after(_compose("train", killed, "seed=4"), killed, 0)
    with pytest.raises(HybridNavError, match=r"another configuration or seed; .* seed \(4 there"):
        _train(tmp_path / "resumed", f"resume={killed}")


def test_resume_without_checkpoints_names_resume(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    with pytest.raises(HybridNavError, match=r"^resume: .*checkpoints") as err:
        _train(tmp_path / "out", f"resume={tmp_path / 'empty'}")
    assert str(tmp_path / "empty") in str(err.value)
    assert not (tmp_path / "out" / "ekm.h5").exists()


def test_train_refuses_another_reacher(tmp_path: Path) -> None:
    with pytest.raises(HybridNavError, match=r"^reacher\.name: .*'classic'"):
        _train(tmp_path, "reacher=classic")
    assert not (tmp_path / "ekm.h5").exists()


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("protocol.n_trials=0", "protocol.n_trials"),
        ("protocol.stop_rule=halt", "protocol.stop_rule"),
        ("seed=-1", "seed"),
        ("+reacher.rowz=3", "reacher.rowz: unknown EKM setting"),
        pytest.param("reacher.schedule=cosine", "reacher.schedule"),
    ],
)
def test_train_bad_setting_names_the_key(tmp_path: Path, override: str, message: str) -> None:
    with pytest.raises(HybridNavError, match=rf"^{message}"):
        _train(tmp_path, override)
    assert not (tmp_path / "ekm.h5").exists()


def test_draw_figures_writes_figures_4_to_6(runs, tmp_path: Path) -> None:
    out = tmp_path / "figures"
    written = draw_figures([runs("indirect"), runs("direct")], out)
    names = sorted(p.name for p in written)
    assert names == sorted(
        f"{stem}.{ext}"
        for stem in ("fig4_positioning_error", "fig5_reaching", "fig6_self_organisation")
        for ext in ("png", "pdf")
    )
    assert sorted(p.name for p in out.iterdir()) == names
    for path in written:
        assert path.parent == out
        head = path.read_bytes()[:8]
        assert head.startswith(b"\x89PNG" if path.suffix == ".png" else b"%PDF")


def test_draw_figures_without_models_is_a_user_error(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    with pytest.raises(HybridNavError, match=r"no ekm\.h5 below") as err:
        draw_figures([tmp_path / "empty"], tmp_path / "figures")
    assert str(tmp_path / "empty") in str(err.value)
    with pytest.raises(HybridNavError, match="no such folder"):
        draw_figures([tmp_path / "missing"], tmp_path / "figures")
    assert not (tmp_path / "figures").exists()


def _snapshot(folder: Path) -> dict[str, tuple[bytes, int]]:
    return {
        str(p.relative_to(folder)): (p.read_bytes(), p.stat().st_mtime_ns)
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.mark.parametrize(
    ("override", "named"),
    [
        ("seed=1", "seed (0 there, 1 now)"),
        ("reacher.eta_initial=0.4", "reacher.eta_initial (0.5 there, 0.4 now)"),
    ],
)
def test_a_resume_from_another_config_is_refused_before_any_work(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, override: str, named: str
) -> None:
    from hybridnav.app import training

    killed = tmp_path / "killed"
    three = "protocol.n_trials=3"  # trials 1 and 2 have no checkpoint: they would start at once
    _kill_after(_compose("train", killed, three), killed, 200, trials=(0,))
    before = _snapshot(killed)
    trained: list[int] = []
    monkeypatch.setattr(training, "run_trials", lambda jobs, n: trained.append(len(jobs)))
    with pytest.raises(HybridNavError, match="another configuration or seed") as err:
        train(_compose("train", tmp_path / "new", three, f"resume={killed}", override))
    assert named in str(err.value)
    assert "trial_0.h5" in str(err.value)
    assert trained == []  # refused before any trial ran
    assert _snapshot(killed) == before
    assert not (tmp_path / "new" / "checkpoints").exists()


def test_a_resume_says_which_trials_continue_from_which_step(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    killed = tmp_path / "killed"
    three = "protocol.n_trials=3"
    _kill_after(_compose("train", killed, three), killed, 200, trials=(0, 2))
    capsys.readouterr()
    _train(tmp_path / "resumed", three, f"resume={killed}")
    printed = capsys.readouterr().out
    assert f"resuming {killed}: trial 0 at step 200, trial 2 at step 200; 1 trial(s) start" in (
        printed
    )
