"""Sweeps through the cluster launchers: a local Ray cluster and submitit's local mode.

hydra-ray-launcher pins ``cloudpickle<3``, older than the dev venv's, so ``make cluster`` (which
CI runs) installs the ray and slurm extras into a venv of their own, ``.venv-cluster``, and runs
the tests marked ``cluster`` there with ``HNAV_REQUIRE_CLUSTER=1``: a launcher that is missing
then fails the test instead of skipping it. Elsewhere a missing launcher skips, naming its extra.

The documented commands are read from docs/sweeps.md, not copied: the test runs the page's
``hnav`` command as it stands, with smoke-scale training appended.
"""

from __future__ import annotations

import importlib
import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from cli_helpers import TINY_TRAINING, hnav

from hybridnav.app.sweeps import STATUS_FILE
from hybridnav.io.ekm_file import read_model
from hybridnav.io.metrics import JobStatus
from hybridnav.io.metrics.training import TrainingMetrics

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "docs"))
from doc_pages import ROOT, blocks, logical_lines

pytestmark = pytest.mark.cluster

SWEEPS_PAGE = ROOT / "docs" / "sweeps.md"
RUN = ("run", "-m", "world=three_rooms", "reacher=classic", "debug=smoke")
EXTRAS = {
    "hydra_plugins.hydra_ray_launcher": "ray",
    "hydra_plugins.hydra_submitit_launcher": "slurm",
}
REQUIRE = "HNAV_REQUIRE_CLUSTER"


def require_launcher(module: str) -> None:
    """Skip unless the launcher plugin ``module`` imports; fail instead under ``make cluster``."""
    extra = EXTRAS[module]
    try:
        importlib.import_module(module)
    except ImportError as err:
        why = f'needs the {extra} extra: pip install "hybridnav[{extra}]" (make cluster runs it)'
        if os.environ.get(REQUIRE) == "1":
            pytest.fail(f"{REQUIRE}=1 but {module} does not import ({err}); {why}")
        pytest.skip(why)


def docs_commands(launcher: str, *, remote: bool = False) -> list[str]:
    """The ``hnav`` commands of docs/sweeps.md that sweep with ``hydra/launcher=LAUNCHER``:
    those that name no cluster address (they run on this machine), or with ``remote`` those
    that do."""
    return [
        line.strip()
        for block in blocks(SWEEPS_PAGE)
        if block.lang == "bash"
        for line in logical_lines(block.text)
        if line.strip().startswith("hnav ")
        and f"hydra/launcher={launcher}" in shlex.split(line, comments=True)
        and ("address=" in line) == remote
    ]


def docs_command(launcher: str) -> str:
    """The one command of docs/sweeps.md that sweeps on this machine with LAUNCHER."""
    found = docs_commands(launcher)
    assert len(found) == 1, f"{SWEEPS_PAGE}: {len(found)} local {launcher} commands: {found}"
    return found[0]


def first_value(word: str) -> str:
    """A sweep override ``key=a,b`` as its first value ``key=a``; any other word as it is."""
    key, eq, value = word.partition("=")
    return f"{key}={value.split(',')[0]}" if eq and not value.startswith(("[", "{")) else word


def run_docs_command(command: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """``command`` (``hnav VERB ...``) as ``python -m hybridnav``, smoke-scale training appended."""
    words = shlex.split(command, comments=True)
    assert words[:2] == ["hnav", "train"], command
    return hnav(*words[1:], *TINY_TRAINING, cwd=cwd)


def sweep_folder(result: subprocess.CompletedProcess[str], cwd: Path) -> Path:
    m = re.search(r"^sweep: (\d+) of \1 job\(s\) done in (?P<dir>.+)$", result.stdout, re.M)
    assert m, f"no 'sweep: N of N job(s) done' line:\n{result.stdout[-2000:]}"
    return cwd / m.group("dir").strip()


def check_training_jobs(sweep: Path, expected: list[dict[str, object]]) -> None:
    """Job ``i`` of ``sweep`` trained with the overrides ``expected[i]`` and wrote a readable
    model and metrics.json."""
    for num, overrides in enumerate(expected):
        job = sweep / str(num)
        assert JobStatus.read(job / STATUS_FILE).status == "completed"
        model = read_model(job / "ekm.h5")
        assert len(model.models) == 1  # TINY_TRAINING: one trial
        metrics = TrainingMetrics.read(job / "metrics.json")
        assert metrics.n_trials == 1
        assert metrics.E_mm == metrics.E_mm  # a number, not NaN
        config = _job_overrides(job)
        for key, value in overrides.items():
            assert config[key] == str(value), (job, key, config)


def _job_overrides(job: Path) -> dict[str, str]:
    lines = yaml.safe_load((job / ".hydra" / "overrides.yaml").read_text())
    return dict(line.split("=", 1) for line in lines)


def _status(folder: Path) -> dict:
    return json.loads((folder / STATUS_FILE).read_text())


# -- submitit's local mode ------------------------------------------------------------------------


def test_the_docs_submitit_local_sweep_trains_both_jobs(tmp_path: Path) -> None:
    require_launcher("hydra_plugins.hydra_submitit_launcher")
    command = docs_command("submitit_local")
    result = run_docs_command(command, tmp_path)
    assert result.returncode == 0, f"{command}\n{result.stderr[-3000:]}"
    sweep = sweep_folder(result, tmp_path)
    assert sweep == tmp_path / "sweeps" / "local"
    assert "sweep: 2 of 2 job(s) done" in result.stdout
    assert (sweep / ".submitit").is_dir()  # submitit ran them, each in its own process
    check_training_jobs(sweep, [{"seed": 0}, {"seed": 1}])


def test_submitit_local_launcher_records_a_failing_job(tmp_path: Path) -> None:
    require_launcher("hydra_plugins.hydra_submitit_launcher")
    result = hnav(
        *RUN,
        "horizon_ms=2048,0",
        "hydra/launcher=submitit_local",
        "hydra.launcher.timeout_min=5",
        "hydra.sweep.dir=sw",
        cwd=tmp_path,
    )
    assert result.returncode == 2, result.stderr
    assert (tmp_path / "sw" / "0" / "metrics.json").is_file()
    assert _status(tmp_path / "sw" / "1")["status"] == "failed"
    assert "1 of 2 job(s) done, 1 failed" in result.stderr


# -- a local Ray cluster --------------------------------------------------------------------------


def test_the_docs_local_ray_sweep_trains_every_job(tmp_path: Path) -> None:
    require_launcher("hydra_plugins.hydra_ray_launcher")
    command = docs_command("ray")
    result = run_docs_command(command, tmp_path)
    assert result.returncode == 0, f"{command}\n{result.stderr[-3000:]}"
    assert "sweep: 6 of 6 job(s) done" in result.stdout
    expected = [{"reacher.gamma_d": g, "seed": s} for g in (500, 1500) for s in (0, 1, 2)]
    check_training_jobs(sweep_folder(result, tmp_path), expected)


def test_the_docs_ray_commands_for_a_running_cluster_compose(tmp_path: Path) -> None:
    # they need a cluster to run: Hydra composes them (the launcher's keys are checked) instead,
    # without -m and with each swept value its first
    require_launcher("hydra_plugins.hydra_ray_launcher")
    commands = docs_commands("ray", remote=True)
    assert commands, f"{SWEEPS_PAGE}: no hydra/launcher=ray command with an address"
    for command in commands:
        words = [first_value(w) for w in shlex.split(command, comments=True)[1:] if w != "-m"]
        result = hnav(*words, "--cfg", "hydra", cwd=tmp_path)
        assert result.returncode == 0, f"{command}\n{result.stderr[-3000:]}"
        assert "address: auto" in result.stdout


def test_ray_launcher_runs_the_sweep_on_a_local_cluster(tmp_path: Path) -> None:
    require_launcher("hydra_plugins.hydra_ray_launcher")
    result = hnav(
        *RUN, "horizon_ms=2048,0", "hydra/launcher=ray", "hydra.sweep.dir=sw", cwd=tmp_path
    )
    assert result.returncode == 2, result.stderr
    assert (tmp_path / "sw" / "0" / "metrics.json").is_file()
    assert _status(tmp_path / "sw" / "1")["status"] == "failed"
    assert "1 of 2 job(s) done, 1 failed" in result.stderr
