"""Every result writer on a full disk, a read-only folder or a vanished folder (issue 14.8).

Each writer is made to fail the way the disk would fail it, and must raise one
:class:`~hybridnav.errors.WriteError` (exit code 4) naming the final file and the OS error,
leave the file already at that name as it was, and leave no temporary file behind.  The
faults are injected (they run anywhere, as root too): a full disk is a temporary file whose
writes fail with ENOSPC after some bytes (half a file is on the disk when it fails), a
read-only folder is ``mkstemp`` failing with EACCES (or a real ``chmod 0o555`` when not
root), and a vanished folder is the folder removed while the file is being made.
"""

from __future__ import annotations

import builtins
import errno
import functools
import io
import os
import pickle
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from matplotlib.figure import Figure  # after use(): the backend must be chosen first

from hybridnav.errors import EXIT_WRITE_ERROR, HybridNavError, WriteError
from hybridnav.io.files import atomic_write_text
from hybridnav.workers import parallel_map

TEMP_MARK = ".tmp."  # temporary files are .<stem>.tmp.<random><suffix> beside the final one
PREVIOUS = b"the previous file, which must survive"
NO_SPACE = os.strerror(errno.ENOSPC)
DENIED = os.strerror(errno.EACCES)


# --------------------------------------------------------------------------------- the faults


def _is_temporary(name: object) -> bool:
    return isinstance(name, str | os.PathLike) and any(
        part.startswith(".") and TEMP_MARK in part for part in Path(os.fspath(name)).parts
    )


class _Filling:
    """A file on a disk with ``room`` bytes left: writes beyond fail with ENOSPC."""

    def __init__(self, handle: Any, room: list[int]) -> None:
        self._handle = handle
        self._room = room

    def write(self, data: Any) -> int:
        size = len(data) if isinstance(data, str) else memoryview(data).nbytes
        if size <= self._room[0]:
            self._room[0] -= size
            return self._handle.write(data)
        part = bytes(memoryview(data).cast("B")[: self._room[0]])
        self._handle.write(part)
        self._room[0] = 0
        raise OSError(errno.ENOSPC, NO_SPACE)

    def fileno(self) -> int:
        # libraries that find a descriptor write to it directly (Pillow): make them write()
        raise io.UnsupportedOperation("fileno")

    def __enter__(self) -> _Filling:
        return self

    def __exit__(self, *exc: object) -> None:
        self._handle.close()

    def __iter__(self) -> Iterator[Any]:
        return iter(self._handle)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._handle, name)


@pytest.fixture
def full_disk(monkeypatch: pytest.MonkeyPatch) -> Callable[[int], None]:
    """``full_disk(room)``: from now on, our temporary files fill up after ``room`` bytes.

    Only files opened for writing under a temporary name are affected, so the test's own
    files (and pytest's) are written as usual.
    """
    real_open = builtins.open

    def fill(room: int) -> None:
        left = [room]

        def open_(file: Any, mode: str = "r", *args: Any, **kwargs: Any) -> Any:
            handle = real_open(file, mode, *args, **kwargs)
            if _is_temporary(file) and any(c in mode for c in "wax+"):
                return _Filling(handle, left)
            return handle

        monkeypatch.setattr(builtins, "open", open_)

    return fill


@pytest.fixture
def read_only(monkeypatch: pytest.MonkeyPatch) -> Callable[[Path], None]:
    """``read_only(folder)``: nothing can be created in ``folder`` (EACCES).

    A real ``chmod 0o555`` when not root; as root (for whom permissions do not stop a
    write), ``mkstemp`` and ``mkdtemp`` fail there as they would.
    """

    def deny(folder: Path) -> None:
        if os.geteuid() != 0:
            folder.chmod(0o555)
            return
        for name in ("mkstemp", "mkdtemp"):
            real = getattr(tempfile, name)

            def refuse(*args: Any, _real: Any = real, **kwargs: Any) -> Any:
                where = Path(str(kwargs.get("dir") or "."))
                if where.resolve() == folder.resolve():
                    prefix = kwargs.get("prefix") or ""
                    raise PermissionError(errno.EACCES, DENIED, str(where / f"{prefix}x"))
                return _real(*args, **kwargs)

            monkeypatch.setattr(tempfile, name, refuse)

    return deny


@pytest.fixture(autouse=True)
def _writable_again(tmp_path: Path) -> Iterator[None]:
    yield
    for folder in [tmp_path, *tmp_path.rglob("*")]:
        if folder.is_dir():
            folder.chmod(0o755)


# -------------------------------------------------------------------------------- the writers


def _write_text(path: Path) -> None:
    atomic_write_text(path, "x" * 20_000)


def _write_document(path: Path) -> None:
    from hybridnav.io.metrics import JobStatus

    JobStatus("failed", 2, "y" * 20_000, 3, "2026-12-17T00:00:00Z").write(path)


def _write_trajectory(path: Path) -> None:
    from hybridnav.io.hdf5 import atomic_h5
    from hybridnav.io.provenance import provenance
    from hybridnav.io.trajectory import SCHEMA, SCHEMA_VERSION, TrajectoryWriter

    with atomic_h5(path, SCHEMA, SCHEMA_VERSION, provenance("a: 1\n", 0)) as f:
        TrajectoryWriter(f, 8)(_events(500))


def _write_model(path: Path) -> None:
    from hybridnav.control.ekm import EkmModel, EkmSettings
    from hybridnav.io.ekm_file import write_model

    models = [EkmModel.initial(EkmSettings(), np.random.default_rng(i)) for i in range(2)]
    write_model(path, models, {"seed": 0}, 10)


@functools.cache
def _trial_state() -> Any:
    from hybridnav.control.ekm import EkmModel, EkmSettings
    from hybridnav.robot.spec import RobotSpec
    from hybridnav.trials.arena import Arena
    from hybridnav.trials.protocol import TrialStreams
    from hybridnav.trials.state import start_trial
    from hybridnav.world.files import load_world, resolve_world

    arena = Arena.of(RobotSpec(), load_world(resolve_world("open_field")), 8, "slide", 1024, 128)
    streams = TrialStreams.of(0, 0)
    return start_trial(EkmModel.initial(EkmSettings(), streams.generator("init")), arena, streams)


def _write_checkpoint(path: Path) -> None:
    from hybridnav.trials.checkpoint import write_checkpoint

    write_checkpoint(path, _trial_state(), "fingerprint")


def _figure() -> Figure:
    fig = Figure(figsize=(3, 2))
    fig.add_subplot().plot(np.random.default_rng(0).random(500))
    return fig


def _write_figure(path: Path) -> None:
    from hybridnav.plots.style import write_figure

    write_figure(_figure(), path)


def _write_animation(path: Path) -> None:
    from hybridnav.plots.animation import animate_run
    from hybridnav.world.files import load_world, resolve_world

    animate_run(_record(), path, world=load_world(resolve_world("three_rooms")), max_frames=4)


def _events(n: int) -> Any:
    from hybridnav.runtime.recorder import EventBlock

    t = np.arange(n, dtype=np.int64) * 64
    pose = np.column_stack([0.3 + 0.001 * np.arange(n), np.full(n, 0.2), np.zeros(n)])
    zeros2 = np.zeros((n, 2))
    return EventBlock(
        t_ms=t,
        event=np.zeros(n, np.uint8),
        pose=pose,
        wheels=zeros2,
        c_p=zeros2,
        c_o=zeros2,
        c=zeros2,
        ir=np.zeros((n, 8)),
        checkpoint_index=np.zeros(n, np.int32),
        plan_index=np.zeros(n, np.int32),
        contact=np.zeros(n, bool),
    )


def _record() -> Any:
    from hybridnav.io.trajectory import TrajectoryRecord
    from hybridnav.runtime.rules import Plan

    plan = Plan(0, np.array([[0.8, 0.2], [1.2, 0.5]]), "start")
    return TrajectoryRecord(attrs={"world_name": "three_rooms"}, events=_events(200), plans=(plan,))


WRITERS: dict[str, tuple[str, str, Callable[[Path], None]]] = {
    "text": ("REPORT.md", "file", _write_text),
    "json": ("job_status.json", "file", _write_document),
    "trajectory": ("trajectory.h5", "trajectory", _write_trajectory),
    "model": ("ekm.h5", "model", _write_model),
    "checkpoint": ("trial_0.h5", "checkpoint", _write_checkpoint),
    "png": ("fig.png", "figure", _write_figure),
    "pdf": ("fig.pdf", "figure", _write_figure),
    "gif": ("run.gif", "animation", _write_animation),
}


def _previous(tmp_path: Path, name: str) -> Path:
    folder = tmp_path / "run"
    folder.mkdir(exist_ok=True)
    path = folder / name
    path.write_bytes(PREVIOUS)
    return path


def _one_line(err: WriteError, path: Path, what: str) -> str:
    message = str(err)
    assert isinstance(err, WriteError)
    assert err.exit_code == EXIT_WRITE_ERROR == 4
    assert message.startswith(f"{path}: cannot write the {what} (")
    assert "\n" not in message
    assert TEMP_MARK not in message  # the temporary file's random name is not news
    return message


def _untouched(path: Path) -> None:
    assert path.read_bytes() == PREVIOUS
    assert os.listdir(path.parent) == [path.name]  # no temporary file left


# ---------------------------------------------------------------------------------- the tests


@pytest.mark.parametrize("kind", list(WRITERS))
def test_every_writer_works_here(tmp_path: Path, kind: str) -> None:
    """The writers of the fault tests write, and replace, a real file (the control)."""
    name, _, write = WRITERS[kind]
    path = _previous(tmp_path, name)
    write(path)
    assert path.read_bytes() != PREVIOUS
    assert path.stat().st_size > 1000
    assert os.listdir(path.parent) == [name]
    assert path.stat().st_mode & 0o777 == 0o666 & ~_umask()


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@pytest.mark.parametrize("room", [0, 700], ids=["full", "fills-up"])
@pytest.mark.parametrize("kind", list(WRITERS))
def test_a_full_disk_is_one_write_error_and_the_previous_file_stays(
    tmp_path: Path, full_disk: Callable[[int], None], kind: str, room: int
) -> None:
    name, what, write = WRITERS[kind]
    path = _previous(tmp_path, name)
    full_disk(room)
    with pytest.raises(WriteError) as info:
        write(path)
    message = _one_line(info.value, path, what)
    assert message.endswith(f"([Errno {errno.ENOSPC}] {NO_SPACE})")
    _untouched(path)


@pytest.mark.parametrize("kind", list(WRITERS))
def test_a_read_only_folder_is_one_write_error_before_any_work(
    tmp_path: Path, read_only: Callable[[Path], None], kind: str
) -> None:
    name, what, write = WRITERS[kind]
    path = _previous(tmp_path, name)
    read_only(path.parent)
    with pytest.raises(WriteError) as info:
        write(path)
    assert f"[Errno {errno.EACCES}] {DENIED}" in _one_line(info.value, path, what)
    _untouched(path)


@pytest.mark.parametrize("kind", ["trajectory", "model", "checkpoint"])
def test_a_run_folder_removed_meanwhile_is_one_write_error_not_made_again(
    tmp_path: Path, kind: str
) -> None:
    """HDF5 results go into the run folder: one removed during the run is not made again."""
    from hybridnav.io.hdf5 import atomic_h5

    name, what, _ = WRITERS[kind]
    folder = tmp_path / "run"
    folder.mkdir()
    path = folder / name
    schema = {"trajectory": "hybridnav.trajectory", "model": "hybridnav.ekm"}

    def removed_meanwhile() -> None:
        with atomic_h5(path, schema.get(kind, "hybridnav.ekm_checkpoint"), 1, {}) as f:
            f["x"] = np.arange(1000)
            shutil.rmtree(folder)

    with pytest.raises(WriteError) as info:
        removed_meanwhile()
    message = _one_line(info.value, path, what)
    assert f"[Errno {errno.ENOENT}]" in message
    assert message.endswith(f"the folder {folder} does not exist)")
    assert not folder.exists()

    # and one already gone before the write starts
    _, _, write = WRITERS[kind]
    with pytest.raises(WriteError, match=rf"the folder {folder} does not exist"):
        write(path)
    assert not folder.exists()


def test_a_failed_rename_keeps_the_previous_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = _previous(tmp_path, "ekm.h5")

    def no_space(*args: object) -> None:
        raise OSError(errno.ENOSPC, NO_SPACE, *map(str, args))

    monkeypatch.setattr(os, "replace", no_space)
    with pytest.raises(WriteError) as info:
        _write_model(path)
    assert _one_line(info.value, path, "model").endswith(f"([Errno 28] {NO_SPACE})")
    monkeypatch.undo()
    _untouched(path)


def test_a_failed_fsync_keeps_the_previous_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A network disk may report a full disk only when the data is flushed."""
    path = _previous(tmp_path, "metrics.json")

    def quota(fd: int) -> None:
        raise OSError(errno.EDQUOT, os.strerror(errno.EDQUOT))

    monkeypatch.setattr(os, "fsync", quota)
    with pytest.raises(WriteError, match=r"metrics\.json: cannot write the file \(\[Errno"):
        atomic_write_text(path, "{}\n")
    monkeypatch.undo()
    _untouched(path)


def test_an_interrupt_keeps_the_previous_file(tmp_path: Path) -> None:
    from hybridnav.io.hdf5 import atomic_h5

    path = _previous(tmp_path, "trajectory.h5")

    def interrupted() -> None:
        with atomic_h5(path, "hybridnav.trajectory", 1, {}) as f:
            f["x"] = np.arange(10)
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        interrupted()
    _untouched(path)


def test_the_hdf5_file_is_written_by_python_not_by_the_hdf5_library(tmp_path: Path) -> None:
    """HDF5 builds the file in memory: a disk failure cannot reach it (no crash, no
    tracebacks from freed objects), and the bytes are those it would have written itself."""
    import h5py

    from hybridnav.io.hdf5 import atomic_h5

    data = np.random.default_rng(0).random((3000, 7))
    with atomic_h5(tmp_path / "ours.h5", "hybridnav.test", 1, {"seed": 1}) as f:
        f["x"] = data
    with h5py.File(tmp_path / "direct.h5", "w") as f:
        f.attrs["schema"] = "hybridnav.test"
        f.attrs["schema_version"] = 1
        f.attrs["seed"] = 1
        f["x"] = data
    assert (tmp_path / "ours.h5").read_bytes() == (tmp_path / "direct.h5").read_bytes()


def test_the_copy_and_folder_helpers_fail_the_same_way(
    tmp_path: Path, full_disk: Callable[[int], None]
) -> None:
    """``atomic_copy`` and ``make_folder``, for the writes of the application layer (a
    resumed run's checkpoints, its folders)."""
    from hybridnav.io.files import atomic_copy, make_folder

    source = tmp_path / "source.h5"
    source.write_bytes(b"a checkpoint" * 1000)
    path = _previous(tmp_path, "trial_0.h5")
    full_disk(100)
    with pytest.raises(WriteError) as info:
        atomic_copy(source, path, "checkpoint")
    assert _one_line(info.value, path, "checkpoint").endswith(f"([Errno 28] {NO_SPACE})")
    _untouched(path)
    with pytest.raises(HybridNavError, match=r"missing\.h5: cannot read the checkpoint"):
        atomic_copy(tmp_path / "missing.h5", path, "checkpoint")
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    with pytest.raises(WriteError) as made:
        make_folder(blocker / "checkpoints", "checkpoints folder")
    assert str(made.value).startswith(f"{blocker / 'checkpoints'}: cannot make the checkpoints")
    assert f"[Errno {errno.ENOTDIR}]" in str(made.value)


# ------------------------------------------------------------------------------ named models


def test_keeping_a_model_on_a_full_disk_leaves_no_model_and_no_staging(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from hybridnav.io.models import keep_model

    run = tmp_path / "run"
    run.mkdir()
    _write_model(run / "ekm.h5")
    models = tmp_path / "models"
    (models / "older").mkdir(parents=True)
    (models / "older" / "ekm.h5").write_bytes(PREVIOUS)
    real_copy = shutil.copy2

    def copy_half(src: Any, dst: Any, **kwargs: Any) -> Any:
        Path(dst).write_bytes(Path(src).read_bytes()[:100])
        raise OSError(errno.ENOSPC, NO_SPACE, str(dst))

    monkeypatch.setattr(shutil, "copy2", copy_half)
    with pytest.raises(WriteError) as info:
        keep_model(run, "m1", models)
    message = str(info.value)
    assert message == f"name: cannot keep the model as {models / 'm1'} ([Errno 28] {NO_SPACE})"
    assert sorted(os.listdir(models)) == ["older"]
    assert (models / "older" / "ekm.h5").read_bytes() == PREVIOUS
    monkeypatch.setattr(shutil, "copy2", real_copy)
    assert keep_model(run, "m1", models).is_file()


def test_keeping_a_model_in_a_read_only_folder(
    tmp_path: Path, read_only: Callable[[Path], None]
) -> None:
    from hybridnav.io.models import keep_model

    run = tmp_path / "run"
    run.mkdir()
    _write_model(run / "ekm.h5")
    models = tmp_path / "models"
    models.mkdir()
    read_only(models)
    with pytest.raises(WriteError, match=rf"cannot keep the model as .*m1 \(\[Errno 13\] {DENIED}"):
        keep_model(run, "m1", models)
    assert os.listdir(models) == []


# ------------------------------------------------------------------------------- animations


class _DyingFFMpeg:
    """matplotlib's ``FFMpegWriter`` when ffmpeg runs out of disk after two frames."""

    def __init__(self, fps: int) -> None:
        self.frames = 0
        self.outfile = ""

    def setup(self, fig: Any, outfile: str, dpi: float) -> None:
        self.outfile = outfile
        Path(outfile).write_bytes(b"\x00\x00\x00 ftypisom half a movie")

    def grab_frame(self) -> None:
        self.frames += 1
        if self.frames > 2:
            raise BrokenPipeError(errno.EPIPE, os.strerror(errno.EPIPE))

    def finish(self) -> None:
        import logging
        import subprocess

        logging.getLogger("matplotlib.animation").warning("MovieWriter stderr:\nlots\nof log")
        stderr = f"frame=    2 fps=0.0\n[out#0/mp4] Error writing trailer: {NO_SPACE}\n"
        raise subprocess.CalledProcessError(1, ["ffmpeg"], "", stderr)


def test_an_mp4_whose_ffmpeg_fails_is_one_write_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    from matplotlib import animation as mpl_animation

    from hybridnav.plots.animation import animate_run
    from hybridnav.world.files import load_world, resolve_world

    monkeypatch.setattr(mpl_animation.writers, "is_available", lambda name: True)
    monkeypatch.setattr(mpl_animation, "FFMpegWriter", _DyingFFMpeg)
    path = _previous(tmp_path, "run.mp4")
    world = load_world(resolve_world("three_rooms"))
    with pytest.raises(WriteError) as info:
        animate_run(_record(), path, world=world, max_frames=6)
    message = _one_line(info.value, path, "animation")
    assert message.endswith(f"(ffmpeg failed: [out#0/mp4] Error writing trailer: {NO_SPACE})")
    assert not [r for r in caplog.records if r.levelname == "WARNING"]  # not ffmpeg's whole log
    _untouched(path)


# ------------------------------------------------------------------------ worker processes


def test_a_write_error_pickles_with_its_class_message_and_code() -> None:
    err = pickle.loads(pickle.dumps(WriteError("/r/ekm.h5: cannot write the model (x)")))
    assert type(err) is WriteError
    assert isinstance(err, HybridNavError)
    assert (str(err), err.exit_code) == ("/r/ekm.h5: cannot write the model (x)", 4)


def test_a_write_error_in_a_worker_process_arrives_whole(tmp_path: Path) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    paths = [tmp_path / "ok_0.json", blocker / "metrics.json"]
    write = functools.partial(atomic_write_text, text="{}\n")
    with pytest.raises(WriteError) as info:
        parallel_map(write, paths, workers=2)
    assert type(info.value) is WriteError
    assert info.value.exit_code == 4
    assert str(info.value).startswith(f"{blocker / 'metrics.json'}: cannot write the file (")


def _slow_write(path: Path) -> None:
    if path.name != "bad.json":
        time.sleep(0.5)
    atomic_write_text(path, "{}\n")


def test_a_failing_worker_item_drops_the_items_not_started(tmp_path: Path) -> None:
    """The first trial failing on a full disk must not leave the others to train in turn."""
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    out = tmp_path / "out"
    paths = [blocker / "bad.json", *(out / f"{i}.json" for i in range(16))]
    with pytest.raises(WriteError, match=r"bad\.json"):
        parallel_map(_slow_write, paths, workers=2)
    # the other worker may do a few while the failing one starts up, and those queued run
    written = len(os.listdir(out)) if out.is_dir() else 0
    assert written <= 8, f"{written} of 16 items ran after the failure"


def test_the_write_error_exit_code_ends_a_command_with_one_line(capsys: Any) -> None:
    from hybridnav.errors import user_errors

    with pytest.raises(SystemExit) as exc, user_errors():
        raise WriteError("/r/ekm.h5: cannot write the model ([Errno 28] No space left)")
    assert exc.value.code == 4
    assert capsys.readouterr().err == (
        "hnav: error: /r/ekm.h5: cannot write the model ([Errno 28] No space left)\n"
    )
