"""hnav train name=..., hnav models, and model=NAME in run and eval."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from cli_helpers import TINY_TRAINING, hnav

TRAIN = TINY_TRAINING


@pytest.fixture(scope="module")
def kept(tmp_path_factory: pytest.TempPathFactory) -> Path:
    cwd = tmp_path_factory.mktemp("models_cli")
    done = hnav("train", *TRAIN, "name=tiny", cwd=cwd)
    assert done.returncode == 0, done.stderr
    assert "kept the model as 'tiny': models/tiny/ekm.h5 (use model=tiny)" in done.stdout
    return cwd


def test_models_lists_the_kept_model_with_its_figures(kept: Path) -> None:
    done = hnav("models", cwd=kept)
    assert done.returncode == 0, done.stderr
    header, row, footer = done.stdout.strip().splitlines()
    assert header.split()[:3] == ["name", "mapping", "E"]
    fields = row.split()
    assert fields[:2] == ["tiny", "indirect"]
    assert float(fields[2]) > 0  # E in mm, from the kept metrics.json
    assert "1 x 300" in row
    assert "kinematic" in row
    assert footer == "(1 model(s) in models/; use one with model=NAME)"


def test_run_and_eval_take_the_name(kept: Path) -> None:
    run = hnav("run", "reacher=ekm", "model=tiny", "horizon_ms=2048", cwd=kept)
    assert run.returncode == 0, run.stderr
    assert "/results/run/" in run.stdout
    evaluated = hnav("eval", "model=tiny", *TRAIN, cwd=kept)
    assert evaluated.returncode == 0, evaluated.stderr
    assert "E = " in evaluated.stdout


def test_a_taken_name_stops_before_training(kept: Path) -> None:
    done = hnav("train", *TRAIN, "name=tiny", cwd=kept)
    assert done.returncode == 2
    assert done.stderr.strip() == (
        "hnav: error: name: models/tiny already exists; choose another name, or delete that "
        "folder to replace the model"
    )
    assert "training" not in done.stdout


def test_the_models_dir_comes_from_the_environment(kept: Path, tmp_path: Path) -> None:
    env = {**os.environ, "HNAV_MODELS_DIR": str(kept / "models")}
    done = subprocess.run(
        [sys.executable, "-m", "hybridnav", "models"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
        check=False,
    )
    assert done.returncode == 0
    assert "tiny" in done.stdout
    empty = hnav("models", "--dir", str(tmp_path / "none"), cwd=tmp_path)
    assert empty.returncode == 0
    assert empty.stdout.startswith(f"no models in {tmp_path / 'none'}/ yet")
