"""The command line: help, exit codes, one-line errors, lazy imports, a real run."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from cli_helpers import hnav
from typer.testing import CliRunner

from hybridnav.cli import app
from hybridnav.resources import data_dir

runner = CliRunner()


def test_help_lists_only_working_verbs() -> None:
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    verbs = ("run", "worlds", "train", "eval", "figures", "plan", "replay", "robustness")
    for verb in (*verbs, "reproduce", "models", "report"):
        assert f" {verb} " in result.output


def test_import_cli_stays_light() -> None:
    code = (
        "import sys, hybridnav.cli; "
        "print(','.join(m for m in ('hydra', 'numba', 'h5py', 'matplotlib', 'pybullet', 'omegaconf')"
        " if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_worlds_list_shows_every_shipped_world() -> None:
    result = runner.invoke(app, ["worlds", "list"])
    assert result.exit_code == 0
    for path in data_dir("worlds").glob("*.yaml"):
        assert path.stem in result.output


def test_worlds_validate_good_and_bad(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("schema: hybridnav.world\nschema_version: 2\n")
    result = runner.invoke(app, ["worlds", "validate", "three_rooms", str(bad)])
    assert result.exit_code == 2
    assert "ok:" in result.output
    error_lines = [line for line in result.output.splitlines() if line.startswith("hnav: error:")]
    assert len(error_lines) == 1
    assert "bad.yaml" in error_lines[0]
    assert "schema_version" in error_lines[0]


def test_worlds_show_draws_a_png(tmp_path: Path) -> None:
    out = tmp_path / "w.png"
    result = runner.invoke(app, ["worlds", "show", "three_rooms", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("worl=x", "override worl: no such config key (did you mean 'world'?)"),
        ("reacher=nope", "override reacher=nope: no such config option; available: classic"),
        ("world=nowhere", "nowhere: unknown world"),
        (
            "runtime.avoid_period_ms=100",
            "runtime.avoid_period_ms=100 is not a multiple of sim.substep_ms=8",
        ),
        ("seed=abc", "seed: must be a non-negative integer"),
    ],
)
def test_run_bad_input_is_one_line_and_exit_2(tmp_path: Path, override: str, message: str) -> None:
    # the folder holds an earlier run's results and a file of the user's: a refused run leaves
    # every one of them as it was -- names, bytes and modification times -- and adds no result
    earlier = tmp_path / "results" / "run" / "2020-01-01_00-00-00"
    (earlier / ".hydra").mkdir(parents=True)
    files = {
        earlier / "trajectory.h5": b"\x89HDF\r\n\x1a\n an earlier run's trajectory",
        earlier / "metrics.json": b'{"outcome": "reached"}\n',
        earlier / "job_status.json": b'{"status": "completed"}\n',
        earlier / "run.log": b"an earlier run's log\n",
        earlier / ".hydra" / "config.yaml": b"world: three_rooms\n",
        tmp_path / "notes.txt": b"the user's own file\n",
    }
    for path, data in files.items():
        path.write_bytes(data)
        os.utime(path, ns=(1_577_836_800_000_000_000,) * 2)  # 2020: a rewrite shows

    def snapshot() -> dict[str, tuple[bytes, int]]:
        return {
            p.relative_to(tmp_path).as_posix(): (p.read_bytes(), p.stat().st_mtime_ns)
            for p in tmp_path.rglob("*")
            if p.is_file()
        }

    before = snapshot()
    assert len(before) == len(files)
    result = hnav("run", override, cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert message in lines[0]
    after = snapshot()
    touched = sorted(name for name, kept in before.items() if after.get(name) != kept)
    assert touched == [], f"the refused run changed or removed {touched}"
    added = sorted(set(after) - set(before))
    assert not [n for n in added if n.endswith((".h5", "metrics.json"))], added


def test_run_writes_a_trajectory_and_prints_its_path(tmp_path: Path) -> None:
    result = hnav("run", "world=three_rooms", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("reached: 5 checkpoint(s)")  # in and out of each doorway
    lines = result.stdout.strip().splitlines()[-2:]
    written = [Path(line.removeprefix("wrote ")) for line in lines]
    assert [p.name for p in written] == ["trajectory.h5", "metrics.json"]
    for path in written:
        assert path.is_file()
        assert path.is_relative_to(tmp_path / "results" / "run")


def test_run_cfg_job_prints_the_composed_config(tmp_path: Path) -> None:
    result = hnav("run", "--cfg", "job", "reacher.heading_gain=0.5", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "heading_gain: 0.5" in result.stdout
    assert "world: three_rooms" in result.stdout
