"""Named models: a kept model is found by name, never replaced, and listed with its figures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from doc_helpers import figures, training_metrics

from hybridnav.control.ekm import EkmModel, EkmSettings
from hybridnav.errors import HybridNavError
from hybridnav.io.ekm_file import write_model
from hybridnav.io.models import (
    check_name,
    keep_model,
    list_models,
    model_names,
    resolve_model,
)


def _run_dir(tmp_path: Path, e_m: float = 0.0012) -> Path:
    run = tmp_path / "run"
    run.mkdir()
    model = EkmModel.initial(EkmSettings(), np.random.default_rng(0))
    prov = {"seed": 7, "git_commit": "abc123def456", "created_utc": "2026-12-13T00:00:00Z"}
    write_model(run / "ekm.h5", [model], prov, training_steps=300)
    training_metrics(figures(e_m, {"0.005": 0.98}, {"0.025": 10.5})).write(run / "metrics.json")
    return run


def test_a_kept_model_resolves_by_name_and_lists_its_figures(tmp_path: Path) -> None:
    models = tmp_path / "models"
    kept = keep_model(_run_dir(tmp_path), "ekm15", models)
    assert kept == models / "ekm15" / "ekm.h5"
    assert kept.is_file()
    assert (models / "ekm15" / "metrics.json").is_file()
    assert resolve_model("ekm15", models) == kept
    (entry,) = list_models(models)
    assert (entry.name, entry.mapping, entry.n_trials, entry.training_steps) == (
        "ekm15",
        "indirect",
        1,
        300,
    )
    assert entry.seed == 7
    assert entry.git_commit == "abc123def456"
    assert entry.metrics is not None
    assert (entry.metrics.E_mm, entry.metrics.P_5mm, entry.metrics.T_25mm) == (1.2, 0.98, 10.5)
    assert entry.metrics.sim == "kinematic"
    assert not [p for p in models.iterdir() if p.name.startswith(".")]  # no staging left


def test_a_path_wins_over_a_name_and_a_run_folder_means_its_model(tmp_path: Path) -> None:
    run = _run_dir(tmp_path)
    assert resolve_model(run / "ekm.h5", tmp_path / "models") == run / "ekm.h5"
    assert resolve_model(run, tmp_path / "models") == run / "ekm.h5"


def test_a_taken_name_is_refused_and_the_kept_model_is_untouched(tmp_path: Path) -> None:
    models = tmp_path / "models"
    kept = keep_model(_run_dir(tmp_path), "m1", models)
    before = kept.read_bytes()
    with pytest.raises(HybridNavError, match=r"^name: .*m1 already exists"):
        keep_model(tmp_path / "run", "m1", models)
    assert kept.read_bytes() == before


def test_unknown_names_suggest_the_kept_ones(tmp_path: Path) -> None:
    models = tmp_path / "models"
    keep_model(_run_dir(tmp_path), "ekm15", models)
    with pytest.raises(HybridNavError, match=r"did you mean 'ekm15'.*hnav train name=ekm16"):
        resolve_model("ekm16", models)
    with pytest.raises(HybridNavError, match=r"^init_model: .*there are none yet"):
        resolve_model("x", tmp_path / "empty", "init_model")
    with pytest.raises(HybridNavError, match=r"^model: some/missing.h5: no such file$"):
        resolve_model("some/missing.h5", models)
    assert model_names(tmp_path / "nowhere") == []


@pytest.mark.parametrize("bad", ["a/b", "../up", ".hidden", "m.h5", "", "x" * 65, 3])
def test_names_are_plain_words(bad: object) -> None:
    with pytest.raises(HybridNavError, match=r"^name: a model name is"):
        check_name(bad)
