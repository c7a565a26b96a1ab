"""Model files (ekm.h5): exact round trips, one-line errors, atomicity."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

import h5py
import numpy as np
import pytest

from hybridnav.control.ekm import EkmModel, EkmSettings
from hybridnav.errors import HybridNavError
from hybridnav.io.ekm_file import Curve, read_model, write_model
from hybridnav.io.provenance import provenance
from hybridnav.trials.assessment import ReachingMetrics

PROV = provenance("cfg: 1\n", 3)
ARRAYS = ("lattice", "sensory_weights", "control_matrices", "direct_outputs")
EPS = (0.005, 0.01, 0.025)
CURVE_FIELDS = (
    "steps",
    "epsilons_m",
    "mean_positioning_error_m",
    "median_positioning_error_m",
    "capped_fraction",
    "reach_probability",
    "time_to_target_steps_per_m",
)


def _models(n: int, settings: EkmSettings | None = None) -> list[EkmModel]:
    models = []
    for i in range(n):
        rng = np.random.default_rng(i)
        m = EkmModel.initial(settings or EkmSettings(), rng)
        m.sensory_weights[:, 0] = rng.uniform(-math.pi, math.pi, len(m.sensory_weights))
        m.sensory_weights[:, 1] = rng.uniform(0.0, 0.3, len(m.sensory_weights))
        m.control_matrices += rng.normal(0.0, 1e-3, m.control_matrices.shape)
        m.direct_outputs *= 1.0 + rng.uniform(-0.5, 0.5, m.direct_outputs.shape)
        m.updates = 1000 * (i + 1) + 7
        models.append(m)
    return models


def _metrics(e: float, nan_times: bool = False) -> ReachingMetrics:
    return ReachingMetrics(
        mean_positioning_error_m=e,
        median_positioning_error_m=e / 2,
        reach_probability=(0.1, 0.5, 0.9),
        time_to_target_steps_per_m=(math.nan, 30.0, 12.5) if nan_times else (50.0, 30.0, 12.5),
        capped_fraction=0.25,
    )


def _curve(final_errors: list[float]) -> Curve:
    per_trial = [[_metrics(0.3, nan_times=True), _metrics(0.1), _metrics(e)] for e in final_errors]
    return Curve.of([0, 100, 200], EPS, per_trial)


def _write(path: Path, n: int = 3, final_errors: list[float] | None = None) -> Path:
    errors = final_errors or [0.03, 0.01, 0.02][:n]
    return write_model(path, _models(n), PROV, 200, _curve(errors), {"n_trials": n})


def test_model_round_trip_is_exact(tmp_path: Path) -> None:
    models = _models(3)
    curve = _curve([0.03, 0.01, 0.02])
    path = write_model(tmp_path / "ekm.h5", models, PROV, 200, curve, {"n_trials": 3})
    assert path == tmp_path / "ekm.h5"
    read = read_model(path)
    assert read.path == path
    assert read.settings == models[0].settings
    assert len(read.models) == 3
    for got, want in zip(read.models, models, strict=True):
        for name in ARRAYS:
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
        assert got.updates == want.updates
        assert got.settings == want.settings
    assert read.curve is not None
    for name in CURVE_FIELDS:
        np.testing.assert_array_equal(getattr(read.curve, name), getattr(curve, name))
    assert read.curve.reach_probability.shape == (3, 3, 3)
    attrs = read.attrs
    assert attrs["schema"] == "hybridnav.ekm"
    assert attrs["schema_version"] == 1
    assert attrs["config_yaml"] == "cfg: 1\n"
    assert attrs["seed"] == 3
    for key in ("hybridnav_version", "git_commit", "created_utc"):
        assert isinstance(attrs[key], str)
        assert attrs[key]
    assert attrs["mapping"] == "indirect"
    assert attrs["n_trials"] == 3
    assert attrs["training_steps"] == 200
    assert json.loads(attrs["protocol_json"]) == {"n_trials": 3}
    assert json.loads(attrs["settings_json"]) == models[0].settings.as_dict()


def test_round_trip_of_a_direct_map_without_curve(tmp_path: Path) -> None:
    settings = EkmSettings(mapping="direct", rows=4, cols=6, direction_band_rad=0.3)
    models = _models(2, settings)
    path = write_model(tmp_path / "ekm.h5", models, PROV, 50)
    read = read_model(path)
    assert read.settings == settings
    assert read.curve is None
    assert read.attrs["mapping"] == "direct"
    for got, want in zip(read.models, models, strict=True):
        for name in ARRAYS:
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
    assert read.trial_model().updates == models[0].updates


def test_trial_model_none_picks_the_lowest_final_error(tmp_path: Path) -> None:
    read = read_model(_write(tmp_path / "ekm.h5", final_errors=[0.03, 0.01, 0.02]))
    best = read.trial_model(None)
    np.testing.assert_array_equal(best.control_matrices, read.models[1].control_matrices)
    assert best.updates == read.models[1].updates
    best.control_matrices[:] = 0.0  # a copy: the file's model is untouched
    assert read.models[1].control_matrices.any()
    np.testing.assert_array_equal(
        read.trial_model(2).sensory_weights, read.models[2].sensory_weights
    )


@pytest.mark.parametrize("trial", [5, 3, -1])
def test_trial_model_out_of_range_names_model_trial(tmp_path: Path, trial: int) -> None:
    read = read_model(_write(tmp_path / "ekm.h5"))
    with pytest.raises(HybridNavError, match=r"model_trial") as err:
        read.trial_model(trial)
    assert str(tmp_path / "ekm.h5") in str(err.value)


# -- bad model files --------------------------------------------------------------------------


def _missing(path: Path) -> None:
    path.unlink()


def _truncated(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _empty(path: Path) -> None:
    path.write_bytes(b"")


def _text(path: Path) -> None:
    path.write_text("schema: hybridnav.ekm\nthis is not HDF5\n")


def _attr(name: str, value: object) -> Callable[[Path], None]:
    def edit(path: Path) -> None:
        with h5py.File(path, "r+") as f:
            f.attrs[name] = value

    return edit


def _wrong_schema(path: Path) -> None:
    path.unlink()
    with h5py.File(path, "w") as f:
        f.attrs["schema"] = "hybridnav.trajectory"
        f.attrs["schema_version"] = 1


def _delete(name: str) -> Callable[[Path], None]:
    def edit(path: Path) -> None:
        with h5py.File(path, "r+") as f:
            del f[name]

    return edit


def _replace(name: str, make: Callable[[np.ndarray], np.ndarray]) -> Callable[[Path], None]:
    def edit(path: Path) -> None:
        with h5py.File(path, "r+") as f:
            old = f[name][()]
            del f[name]
            f[name] = make(old)

    return edit


def _with_nan(a: np.ndarray) -> np.ndarray:
    a = a.copy()
    a[1, 2, 0, 1] = np.nan
    return a


def _settings_edit(key: str, value: object) -> Callable[[Path], None]:
    def edit(path: Path) -> None:
        with h5py.File(path, "r+") as f:
            settings = json.loads(f.attrs["settings_json"])
            settings[key] = value
            f.attrs["settings_json"] = json.dumps(settings)

    return edit


def _corrupt(signature: bytes) -> Callable[[Path], None]:
    def edit(path: Path) -> None:
        data = path.read_bytes()
        assert signature in data
        path.write_bytes(data.replace(signature, b"XXXX", 1))

    return edit


BAD_MODELS = [
    pytest.param(_missing, "no such file", id="missing"),
    pytest.param(_truncated, "HDF5", id="truncated"),
    pytest.param(_empty, "HDF5", id="empty"),
    pytest.param(_text, "not a readable HDF5 file", id="text"),
    pytest.param(
        _wrong_schema, "schema: expected hybridnav.ekm, got hybridnav.trajectory", id="schema"
    ),
    pytest.param(_attr("schema_version", 2), "v2 is newer", id="newer-version"),
    pytest.param(_attr("schema_version", "one"), "schema_version", id="version-not-int"),
    pytest.param(_delete("control_matrices"), "/control_matrices is missing", id="no-dataset"),
    pytest.param(_delete("curve/steps"), "/curve/steps is missing", id="no-curve-dataset"),
    pytest.param(
        _replace("sensory_weights", lambda a: a[:, :10]),
        "/sensory_weights has shape (3, 10, 2), expected (3, 225, 2)",
        id="wrong-shape",
    ),
    pytest.param(
        _replace("curve/reach_probability", lambda a: a[:, :2]),
        "/curve/reach_probability has shape (3, 2, 3), expected (3, 3, 3)",
        id="wrong-curve-shape",
    ),
    pytest.param(
        _replace("control_matrices", _with_nan), "/control_matrices holds non-finite", id="nan"
    ),
    pytest.param(
        _replace("sensory_weights", lambda a: a * np.array([1.0, -1.0])),
        "alpha must lie in [-pi, pi] and d >= 0",
        id="negative-distance",
    ),
    pytest.param(
        _replace("direct_outputs", lambda a: a.astype("S8")), "not numeric", id="not-numeric"
    ),
    pytest.param(_attr("settings_json", "{rows: 15"), "settings_json is not JSON", id="not-json"),
    pytest.param(
        _attr("settings_json", "[1, 2]"), "settings_json must hold a JSON object", id="json-list"
    ),
    pytest.param(
        _settings_edit("rowz", 15),
        "settings_json: reacher.rowz: unknown EKM setting",
        id="unknown-key",
    ),
    pytest.param(_settings_edit("rows", 1), "reacher.rows", id="bad-setting"),
    pytest.param(
        _attr("mapping", "direct"), "mapping='direct' disagrees with settings_json", id="mapping"
    ),
    pytest.param(_delete("lattice"), "/lattice is missing", id="no-lattice"),
    pytest.param(_attr("n_trials", 2), "expected (2, 225, 2)", id="n-trials-mismatch"),
    pytest.param(_attr("n_trials", 0), "n_trials must be a positive integer", id="n-trials-zero"),
    pytest.param(_corrupt(b"GCOL"), "HDF5", id="corrupt-global-heap"),
    pytest.param(_corrupt(b"TREE"), "unreadable model file", id="corrupt-b-tree"),
]


@pytest.mark.parametrize(("damage", "message"), BAD_MODELS)
def test_bad_model_file_is_one_line_naming_file_and_problem(
    tmp_path: Path, damage: Callable[[Path], None], message: str
) -> None:
    path = _write(tmp_path / "ekm.h5")
    damage(path)
    with pytest.raises(HybridNavError) as err:
        read_model(path)
    text = str(err.value)
    assert str(path) in text
    assert message in text
    assert "\n" not in text


# -- atomic writes ----------------------------------------------------------------------------


def test_failed_write_leaves_the_old_model_and_no_temporary_files(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = _write(tmp_path / "ekm.h5")
    before = path.read_bytes()

    def boom(self: EkmSettings) -> dict[str, object]:
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(EkmSettings, "as_dict", boom)
    with pytest.raises(RuntimeError, match="disk on fire"):
        write_model(path, _models(2), PROV, 10)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ekm.h5"]
    assert len(read_model(path).models) == 3


def test_unstackable_models_leave_the_old_model_and_no_temporary_files(tmp_path: Path) -> None:
    path = _write(tmp_path / "ekm.h5")
    before = path.read_bytes()
    small = EkmModel.initial(EkmSettings(rows=3, cols=3), np.random.default_rng(0))
    with pytest.raises(ValueError, match="same shape"):
        write_model(path, [*_models(1), small], PROV, 10)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["ekm.h5"]
