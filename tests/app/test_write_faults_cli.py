"""``hnav run`` and ``hnav train`` on a disk that refuses their files: one line, exit code 4.

The commands run in a subprocess whose files may not grow past a size (``RLIMIT_FSIZE``, as
``ulimit -f`` sets it): a real failure of the ``write`` call (EFBIG), in the command's process
and in its worker processes alike, that needs neither root nor a small file system.  Before
the fix, HDF5's own failed write gave a page of tracebacks and a segmentation fault (exit 139),
and in the trial processes of ``hnav train`` a traceback from every object freed.
"""

from __future__ import annotations

import errno
import json
import os
import pickle
import subprocess
from pathlib import Path

import pytest
from cli_helpers import TINY_TRAINING, hnav

from hybridnav.app import sweeps
from hybridnav.app.sweeps import STATUS_FILE, JobResult, SweepLog, job_errors
from hybridnav.errors import WriteError

resource = pytest.importorskip("resource")  # POSIX: the file size limit

TOO_LARGE = f"[Errno {errno.EFBIG}] {os.strerror(errno.EFBIG)}"
PREVIOUS = b"the previous trajectory, which must survive"
RUN = ("run", "reacher=classic", "debug=smoke")
TRAIN_TWO_WORKERS = (
    *TINY_TRAINING,
    "protocol.n_trials=2",
    "protocol.workers=2",
)


def _hnav_with_file_limit(*args: str, cwd: Path, limit: int) -> subprocess.CompletedProcess[str]:
    """``hnav ARGS`` whose files (its workers' too) cannot grow past ``limit`` bytes."""
    _, hard = resource.getrlimit(resource.RLIMIT_FSIZE)

    def limit_files() -> None:  # Python ignores SIGXFSZ: a write past the limit fails (EFBIG)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, hard))

    return hnav(*args, cwd=cwd, preexec_fn=limit_files)


def _status(folder: Path) -> dict:
    return json.loads((folder / STATUS_FILE).read_text())


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob("*") if ".tmp." in p.name)


def test_run_whose_trajectory_cannot_be_written_is_one_line_exit_4(tmp_path: Path) -> None:
    # the numba caches this run loads are written by a run without the limit
    warm = hnav(*RUN, "hydra.run.dir=warm", cwd=tmp_path)
    assert warm.returncode == 0, warm.stderr
    assert (tmp_path / "warm" / "trajectory.h5").stat().st_size > 256 * 1024
    one = tmp_path / "one"
    one.mkdir()
    (one / "trajectory.h5").write_bytes(PREVIOUS)

    result = _hnav_with_file_limit(*RUN, "hydra.run.dir=one", cwd=tmp_path, limit=256 * 1024)
    assert result.returncode == 4, result.stderr[-3000:]
    assert result.stderr == (
        f"hnav: error: {one / 'trajectory.h5'}: cannot write the trajectory ({TOO_LARGE})\n"
    )
    assert "wrote" not in result.stdout
    assert (one / "trajectory.h5").read_bytes() == PREVIOUS
    assert not (one / "metrics.json").exists()
    assert _leftovers(one) == []
    status = _status(one)
    assert (status["status"], status["exit_code"]) == ("failed", 4)


def test_train_whose_checkpoints_cannot_be_written_in_its_workers_is_one_line_exit_4(
    tmp_path: Path,
) -> None:
    warm = hnav("train", *TINY_TRAINING, "hydra.run.dir=warm", cwd=tmp_path)
    assert warm.returncode == 0, warm.stderr[-3000:]
    result = _hnav_with_file_limit(
        "train", *TRAIN_TWO_WORKERS, "hydra.run.dir=two", cwd=tmp_path, limit=48 * 1024
    )
    two = tmp_path / "two"
    assert result.returncode == 4, result.stderr[-3000:]
    assert "on 2 process(es)" in result.stdout  # the trials ran in worker processes
    checkpoint = two / "checkpoints" / "trial_0.h5"
    assert result.stderr == (
        f"hnav: error: {checkpoint}: cannot write the checkpoint ({TOO_LARGE})\n"
    )
    assert not (two / "ekm.h5").exists()
    assert _leftovers(two) == []
    assert _status(two)["exit_code"] == 4


def test_run_whose_trajectory_name_is_taken_by_a_folder_is_one_line_exit_4(
    tmp_path: Path,
) -> None:
    """The same without a file size limit: the final name is a folder (EISDIR at the rename)."""
    one = tmp_path / "one"
    (one / "trajectory.h5").mkdir(parents=True)
    result = hnav(*RUN, "hydra.run.dir=one", cwd=tmp_path)
    assert result.returncode == 4, result.stderr[-3000:]
    lines = result.stderr.splitlines()
    assert lines == [
        f"hnav: error: {one / 'trajectory.h5'}: cannot write the trajectory "
        f"([Errno {errno.EISDIR}] {os.strerror(errno.EISDIR)})"
    ]
    assert (one / "trajectory.h5").is_dir()
    assert _leftovers(one) == []


# --------------------------------------------------------------------- job_errors and sweeps


def test_job_errors_exits_4_for_a_write_error_and_records_it(
    compose_cfg, tmp_path: Path, capsys
) -> None:
    cfg = compose_cfg("run")
    with pytest.raises(SystemExit) as exc, job_errors(cfg):
        raise WriteError(f"{tmp_path}/ekm.h5: cannot write the model ([Errno 28] No space)")
    assert exc.value.code == 4
    assert capsys.readouterr().err == (
        f"hnav: error: {tmp_path}/ekm.h5: cannot write the model ([Errno 28] No space)\n"
    )
    assert (_status(tmp_path)["status"], _status(tmp_path)["exit_code"]) == ("failed", 4)


def test_job_errors_maps_a_bare_full_disk_error_to_one_line(
    compose_cfg, tmp_path: Path, capsys
) -> None:
    """An OSError that only a write raises is a write error, whichever call let it out."""
    cfg = compose_cfg("run")
    where = tmp_path / "checkpoints" / "trial_0.h5"
    with pytest.raises(SystemExit) as exc, job_errors(cfg):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(where))
    assert exc.value.code == 4
    assert capsys.readouterr().err == (
        f"hnav: error: {where}: cannot write ([Errno 28] {os.strerror(errno.ENOSPC)})\n"
    )
    with pytest.raises(FileNotFoundError), job_errors(cfg):  # another OSError stays a bug
        raise FileNotFoundError(errno.ENOENT, "No such file or directory", "x")
    assert _status(tmp_path)["status"] == "crashed"


def test_a_status_that_cannot_be_written_after_a_write_error_adds_no_line(
    compose_cfg, tmp_path: Path, capsys
) -> None:
    cfg = compose_cfg("run")
    (tmp_path / STATUS_FILE).mkdir()  # job_status.json cannot be written either
    with pytest.raises(SystemExit), job_errors(cfg):
        raise WriteError("x/ekm.h5: cannot write the model (full)")
    assert capsys.readouterr().err == "hnav: error: x/ekm.h5: cannot write the model (full)\n"
    with pytest.raises(SystemExit), job_errors(cfg):  # after another error it is a warning
        raise sweeps.HybridNavError("horizon_ms: bad")
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "hnav: error: horizon_ms: bad"
    assert err[1].startswith(f"hnav: warning: {tmp_path / STATUS_FILE}: cannot write the file")


def test_a_sweep_job_write_error_keeps_its_exit_code_across_processes() -> None:
    err = pickle.loads(pickle.dumps(sweeps.SweepJobError("x/ekm.h5: cannot write", 4)))
    assert (err.message, err.exit_code) == ("x/ekm.h5: cannot write", 4)
    assert pickle.loads(pickle.dumps(sweeps.SweepJobError("model: no such file"))).exit_code == 2


def test_a_sweep_with_a_write_error_exits_4() -> None:
    log = SweepLog(sweep_dir="sw")
    log.results += [JobResult(0, "sw/0", ok=True)]
    log.results.append(JobResult(1, "sw/1", ok=False, error="RuntimeError: boom"))
    assert log.exit_code() == 1
    log.results.append(JobResult(2, "sw/2", False, "horizon_ms: bad", True, 2))
    assert log.exit_code() == 2
    log.results.append(JobResult(3, "sw/3", False, "sw/3/ekm.h5: cannot write", True, 4))
    assert log.exit_code() == 4  # the disk first: every later job would fail the same way
