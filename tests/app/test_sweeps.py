"""Sweeps: joblib by default, a failing job recorded while the others finish, progress lines."""

from __future__ import annotations

import importlib.util
import json
import os
import re
from pathlib import Path

import pytest
import yaml
from cli_helpers import hnav

from hybridnav.app import sweeps
from hybridnav.app.sweeps import (
    STATUS_FILE,
    JobResult,
    SweepLog,
    job_errors,
    worker_count,
)
from hybridnav.errors import HybridNavError
from hybridnav.io.metrics import JobStatus

RUN = ("run", "-m", "world=three_rooms", "reacher=classic", "debug=smoke")


def _status(folder: Path) -> dict:
    return json.loads((folder / STATUS_FILE).read_text())


def test_worker_count_shares_the_cores_between_the_jobs_at_once() -> None:
    assert worker_count(8, 2) == 4
    assert worker_count(8, 3) == 2
    assert worker_count(2, 4) == 1
    assert worker_count(4, 0) == 4


def test_sweep_log_summary_and_exit_codes() -> None:
    log = SweepLog(sweep_dir="sw")
    log.results += [JobResult(0, "sw/0", ok=True), JobResult(1, "sw/1", ok=True)]
    assert log.exit_code() == 0
    assert log.summary() == "sweep: 2 of 2 job(s) done in sw"
    log.results.append(JobResult(2, "sw/2", ok=False, error="RuntimeError: boom"))
    assert log.exit_code() == 1  # a crash only
    log.results.append(JobResult(3, "sw/3", ok=False, error="horizon_ms: bad", user_error=True))
    assert log.exit_code() == 2  # any user error
    summary = log.summary()
    assert "\n" not in summary
    assert summary.startswith("hnav: error: sweep: 2 of 4 job(s) done, 2 failed: ")
    assert "job 3 (sw/3): horizon_ms: bad" in summary


def test_job_errors_outside_a_sweep_exits_2_and_records_the_error(
    compose_cfg, tmp_path: Path, capsys
) -> None:
    cfg = compose_cfg("run")
    with pytest.raises(SystemExit) as exc, job_errors(cfg):
        raise HybridNavError("horizon_ms: must be\n a positive integer")
    assert exc.value.code == 2
    assert capsys.readouterr().err == "hnav: error: horizon_ms: must be a positive integer\n"
    status = _status(tmp_path)
    assert (status["status"], status["exit_code"]) == ("failed", 2)
    assert status["error"] == "horizon_ms: must be a positive integer"


def test_job_errors_records_completion_and_crashes(compose_cfg, tmp_path: Path) -> None:
    cfg = compose_cfg("run")
    with job_errors(cfg):
        pass
    assert _status(tmp_path)["status"] == "completed"
    with pytest.raises(ZeroDivisionError), job_errors(cfg):
        1 / 0  # noqa: B018 - a bug keeps its exception
    status = _status(tmp_path)
    assert (status["status"], status["exit_code"]) == ("crashed", 1)
    assert status["error"].startswith("ZeroDivisionError")


def test_sweep_job_error_pickles() -> None:
    import pickle

    err = pickle.loads(pickle.dumps(sweeps.SweepJobError("model: no such file")))
    assert isinstance(err, Exception)
    assert err.message == "model: no such file"


def test_progress_prints_a_line_per_finished_job(tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.setenv("CI", "1")
    for num, status, error in ((0, "completed", ""), (1, "failed", "horizon_ms: bad")):
        (tmp_path / str(num)).mkdir()
        JobStatus(status, 0, error, num, "").write(tmp_path / str(num) / STATUS_FILE)
    with sweeps._Progress(tmp_path, [0, 1], lambda: 2) as progress:
        pass
    progress.announce(JobResult(1, "again", ok=False))  # a job is announced once
    lines = capsys.readouterr().out.splitlines()
    assert sorted(line[:8] for line in lines) == ["job 1/2 ", "job 2/2 "]
    assert sorted(line[8:] for line in lines) == [
        f"done: {tmp_path / '0'}",
        f"failed: {tmp_path / '1'}: horizon_ms: bad",
    ]
    assert (progress.done, progress.failed) == (1, 1)


def test_a_sweep_runs_through_joblib_two_jobs_at_once_one_folder_each(tmp_path: Path) -> None:
    result = hnav(*RUN, "seed=0,1", "hydra.launcher.n_jobs=2", "hydra.sweep.dir=sw", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "Joblib.Parallel(n_jobs=2," in result.stdout + result.stderr
    for num in (0, 1):
        job = tmp_path / "sw" / str(num)
        assert (job / "trajectory.h5").is_file()
        assert (job / "metrics.json").is_file()
        assert _status(job)["status"] == "completed"
    assert re.search(r"^job 2/2 done: ", result.stdout, re.M)
    assert "sweep: 2 of 2 job(s) done in sw" in result.stdout
    launcher = yaml.safe_load((tmp_path / "sw" / "multirun.yaml").read_text())["hydra"]["launcher"]
    assert launcher["_target_"].endswith("JoblibLauncher")


def test_a_failing_job_is_reported_and_the_other_completes(tmp_path: Path) -> None:
    result = hnav(*RUN, "horizon_ms=2048,0", "hydra.sweep.dir=sw", cwd=tmp_path)
    assert result.returncode == 2
    good, bad = tmp_path / "sw" / "0", tmp_path / "sw" / "1"
    assert (good / "trajectory.h5").is_file()
    assert (good / "metrics.json").is_file()
    assert not (bad / "metrics.json").exists()
    assert _status(bad)["error"] == "horizon_ms: must be a positive integer, got 0"
    assert re.search(r"^job \d/2 failed: .*sw/1: horizon_ms: must be", result.stdout, re.M)
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("hnav: error: sweep: 1 of 2 job(s) done, 1 failed: job 1 (")
    assert "Traceback" not in result.stderr


def test_a_failing_single_run_keeps_one_line_exit_2_and_records_it(tmp_path: Path) -> None:
    result = hnav("run", "reacher=classic", "horizon_ms=0", "hydra.run.dir=one", cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr == "hnav: error: horizon_ms: must be a positive integer, got 0\n"
    assert _status(tmp_path / "one")["status"] == "failed"


def test_train_sweep_jobs_share_the_cores_and_may_use_a_trial_pool(tmp_path: Path) -> None:
    # job 0: protocol.workers=0 becomes cores // 2; job 1 starts a 2-process trial pool inside
    # a loky worker, which breaks unless the worker's "loky" start method is reset
    result = hnav(
        "train",
        "-m",
        "protocol=smoke",
        "protocol.train_steps=300",
        "protocol.test_interval_steps=300",
        "protocol.test_targets=3",
        "protocol.workers=0,2",
        "hydra.launcher.n_jobs=2",
        "hydra.sweep.dir=sw",
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    log = (tmp_path / "sw" / "0" / "train.log").read_text() + result.stdout
    assert f"sweep job: protocol.workers={max(1, (cores or 1) // 2)} (" in result.stdout, log
    assert "2 job(s) at once" in result.stdout
    assert "on 2 process(es)" in result.stdout
    for num in (0, 1):
        assert (tmp_path / "sw" / str(num) / "ekm.h5").is_file()


def test_a_missing_launcher_is_one_line_naming_the_installed_ones(tmp_path: Path) -> None:
    result = hnav(*RUN, "seed=0,1", "hydra/launcher=nosuch", cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr.startswith("hnav: error: override hydra/launcher=nosuch: no such config")
    assert "joblib" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_a_launcher_of_a_missing_extra_says_which_to_install(tmp_path: Path) -> None:
    if importlib.util.find_spec("hydra_plugins.hydra_ray_launcher") is not None:
        pytest.skip("the ray extra is installed here")
    result = hnav(*RUN, "seed=0,1", "hydra/launcher=ray", cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr.strip().endswith('(hydra/launcher=ray needs pip install "hybridnav[ray]")')
