"""hnav train / eval / figures from the command line: the files they print, one-line errors."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest
from cli_helpers import TINY_TRAINING, hnav

from hybridnav.io.ekm_file import read_model

TRAIN = TINY_TRAINING


def _written(stdout: str, cwd: Path) -> list[Path]:
    paths = [
        Path(line.removeprefix("wrote "))
        for line in stdout.splitlines()
        if line.startswith("wrote ")
    ]
    return [p if p.is_absolute() else cwd / p for p in paths]


def _one_error_line(result: subprocess.CompletedProcess[str]) -> str:
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("hnav: error: ")
    return lines[0]


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(cwd, run folder) of one tiny ``hnav train``."""
    cwd = tmp_path_factory.mktemp("cli_train")
    result = hnav("train", *TRAIN, cwd=cwd)
    assert result.returncode == 0, result.stderr
    written = _written(result.stdout, cwd)
    names = sorted(p.name for p in written)
    assert names == ["ekm.h5", "metrics.json"], result.stdout
    run_dir = written[0].parent
    assert all(p.parent == run_dir for p in written)
    assert run_dir.resolve().is_relative_to((cwd / "results" / "train").resolve())
    return cwd, run_dir


def test_train_writes_and_prints_model_and_metrics(trained: tuple[Path, Path]) -> None:
    _, run_dir = trained
    model = read_model(run_dir / "ekm.h5")
    assert model.attrs["n_trials"] == 1
    assert model.attrs["training_steps"] == 300
    assert model.curve is not None
    assert model.curve.steps.tolist() == [0, 300]
    doc = json.loads((run_dir / "metrics.json").read_text())
    assert doc["schema"] == "hybridnav.metrics"
    assert doc["n_targets"] == 4
    assert not (run_dir / "checkpoints").exists()


def test_eval_of_a_missing_model_is_one_line(tmp_path: Path) -> None:
    missing = tmp_path / "missing.h5"
    line = _one_error_line(hnav("eval", f"model={missing}", cwd=tmp_path))
    assert str(missing) in line
    assert "no such file" in line
    assert not list(tmp_path.rglob("metrics.json"))


def test_eval_of_a_text_file_is_one_line(tmp_path: Path) -> None:
    text = tmp_path / "model.h5"
    text.write_text("this is not an HDF5 file\n")
    line = _one_error_line(hnav("eval", f"model={text}", cwd=tmp_path))
    assert str(text) in line
    assert "not a readable HDF5 file" in line
    assert not list(tmp_path.rglob("metrics.json"))


def test_figures_of_a_run_folder(trained: tuple[Path, Path]) -> None:
    cwd, run_dir = trained
    result = hnav("figures", str(run_dir), cwd=cwd)
    assert result.returncode == 0, result.stderr
    written = _written(result.stdout, cwd)
    assert sorted(p.name for p in written) == sorted(
        f"{stem}.{ext}"
        for stem in ("fig4_positioning_error", "fig5_reaching", "fig6_self_organisation")
        for ext in ("png", "pdf")
    )
    for path in written:
        assert path.parent == run_dir / "figures"
        assert path.stat().st_size > 0


def test_figures_of_an_empty_folder_is_one_line(tmp_path: Path) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    line = _one_error_line(hnav("figures", str(empty), cwd=tmp_path))
    assert str(empty) in line
    assert "no ekm.h5" in line
    assert not (empty / "figures").exists()
