"""The one figure writer (plots.style): atomic files, and every figure of the package through it."""

from __future__ import annotations

import contextlib
import os
import struct
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from matplotlib.figure import Figure  # after use(): the backend must be chosen first

from hybridnav.errors import HybridNavError
from hybridnav.io.trajectory import TrajectoryRecord
from hybridnav.plots import style
from hybridnav.plots.ekm import TrainingCurve, figure_4
from hybridnav.plots.run import save_run_figure
from hybridnav.plots.style import save_figure, write_figure
from hybridnav.plots.sweep import Series, save_sweep_figure, sweep_figure
from hybridnav.plots.world import save_plan_figure, save_world_figure
from hybridnav.world.files import load_world, resolve_world

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    width, height = struct.unpack(">II", data[16:24])
    return width, height


def _small_figure() -> Figure:
    return figure_4({"direct": TrainingCurve(np.arange(3), np.array([[0.03, 0.02, 0.01]]))})


# ------------------------------------------------------------------------------- save_figure


def test_save_figure_writes_png_and_pdf(tmp_path: Path) -> None:
    fig = _small_figure()
    out_dir = tmp_path / "a" / "b"  # created
    paths = save_figure(fig, out_dir, "figure_4")
    png, pdf = out_dir / "figure_4.png", out_dir / "figure_4.pdf"
    assert paths == [png, pdf]
    width, height = _png_size(png)
    fig_width, fig_height = fig.get_size_inches()
    assert (width, height) == (round(fig_width * 200), round(fig_height * 200))
    assert pdf.read_bytes()[:5] == b"%PDF-"
    assert pdf.stat().st_size > 1000
    assert sorted(os.listdir(out_dir)) == ["figure_4.pdf", "figure_4.png"]  # no temp files
    mask = os.umask(0o022)
    os.umask(mask)
    assert png.stat().st_mode & 0o777 == 0o666 & ~mask  # not mkstemp's 0600


def test_save_figure_replaces_existing_files(tmp_path: Path) -> None:
    (tmp_path / "fig.png").write_bytes(b"old")
    (tmp_path / "fig.pdf").write_bytes(b"old")
    save_figure(_small_figure(), tmp_path, "fig")
    assert (tmp_path / "fig.png").read_bytes()[:8] == PNG_MAGIC
    assert (tmp_path / "fig.pdf").read_bytes()[:5] == b"%PDF-"
    assert sorted(os.listdir(tmp_path)) == ["fig.pdf", "fig.png"]


def test_save_figure_under_a_file_fails_cleanly(tmp_path: Path) -> None:
    blocker = tmp_path / "blocker"
    blocker.write_text("a file, not a folder")
    with pytest.raises(HybridNavError, match="cannot write the figure") as info:
        save_figure(_small_figure(), blocker / "out", "figure_4")
    assert str(blocker / "out" / "figure_4.png") in str(info.value)
    assert sorted(os.listdir(tmp_path)) == ["blocker"]
    assert blocker.read_text() == "a file, not a folder"


@pytest.mark.parametrize(
    ("error", "expected"),
    [(OSError(28, "No space left on device"), HybridNavError), (ValueError("bug"), ValueError)],
    ids=["os-error", "other-error"],
)
def test_save_figure_failing_render_removes_temp_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, error: Exception, expected: type
) -> None:
    fig = _small_figure()

    def broken_savefig(handle: Any, **_: Any) -> None:
        handle.write(b"half a figure")
        raise error

    monkeypatch.setattr(fig, "savefig", broken_savefig)
    with pytest.raises(expected) as info:
        save_figure(fig, tmp_path, "figure_4")
    if expected is HybridNavError:
        assert str(info.value).startswith(f"{tmp_path / 'figure_4.png'}: cannot write the figure")
        assert "No space left on device" in str(info.value)
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("stem", ["", "a/b", ".."])
def test_save_figure_rejects_bad_stems(tmp_path: Path, stem: str) -> None:
    with pytest.raises(HybridNavError, match="stem must be a plain file name"):
        save_figure(_small_figure(), tmp_path, stem)
    assert os.listdir(tmp_path) == []


def test_save_figure_other_formats_and_a_bad_one(tmp_path: Path) -> None:
    assert save_figure(_small_figure(), tmp_path, "f", formats=("svg",)) == [tmp_path / "f.svg"]
    with pytest.raises(HybridNavError, match=r"g\.bmp"):
        save_figure(_small_figure(), tmp_path, "g", formats=("png", "bmp"))
    assert os.listdir(tmp_path) == ["f.svg"]  # checked before anything is written


# ------------------------------------------------------------------------------ write_figure


def test_write_figure_dpi_by_format(tmp_path: Path) -> None:
    fig = _small_figure()
    width_in, height_in = fig.get_size_inches()
    png = write_figure(fig, tmp_path / "sub" / "f.png")
    assert png == tmp_path / "sub" / "f.png"
    assert _png_size(png) == (round(width_in * style.PNG_DPI), round(height_in * style.PNG_DPI))
    write_figure(fig, tmp_path / "g.PNG", dpi=50)
    assert _png_size(tmp_path / "g.PNG") == (round(width_in * 50), round(height_in * 50))
    assert write_figure(fig, tmp_path / "f.pdf").read_bytes()[:5] == b"%PDF-"
    with pytest.raises(
        HybridNavError, match=r"f\.jpg: the image must end in \.png, \.pdf or \.svg"
    ):
        write_figure(fig, tmp_path / "f.jpg")
    assert sorted(os.listdir(tmp_path)) == ["f.pdf", "g.PNG", "sub"]


# ------------------------------------------------------------- every figure goes through it


@pytest.fixture
def sweep_fig() -> Figure:
    x = np.array([1.0, 2.0])
    return sweep_figure({"a": Series(x, x, np.zeros(2), x, x)}, "x", "y")


def _writers(record: TrajectoryRecord, sweep: Figure) -> dict[str, Callable[[Path], object]]:
    """Each figure writer of the package, writing ``<folder>/fig.png``."""
    world = load_world(resolve_world("three_rooms"))
    return {
        "save_figure": lambda d: save_figure(_small_figure(), d, "fig"),
        "save_sweep_figure": lambda d: save_sweep_figure(sweep, d, "fig"),
        "save_run_figure": lambda d: save_run_figure(record, d / "fig.png"),
        "save_plan_figure": lambda d: save_plan_figure(
            world, world.start, world.fixed_checkpoints(), d / "fig.png"
        ),
        "save_world_figure": lambda d: save_world_figure(world, d / "fig.png"),
    }


@pytest.mark.parametrize(
    "writer",
    [
        "save_figure",
        "save_sweep_figure",
        "save_run_figure",
        "save_plan_figure",
        "save_world_figure",
    ],
)
def test_every_figure_writer_is_atomic(
    writer: str,
    changing: TrajectoryRecord,
    sweep_fig: Figure,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A failure half way through rendering leaves the old file, and no temporary file."""
    write = _writers(changing, sweep_fig)[writer]
    targets: list[Path] = []
    atomic_output = style.atomic_output

    @contextlib.contextmanager
    def spy(path: str | Path, what: str = "file") -> Iterator[Path]:
        targets.append(Path(path))
        with atomic_output(path, what) as tmp:
            yield tmp

    def half_written(self: Figure, handle: Any, **_: Any) -> None:
        handle.write(b"\x89PNG half a figure")
        raise OSError(28, "No space left on device")

    (tmp_path / "fig.png").write_bytes(b"the previous figure")
    monkeypatch.setattr(style, "atomic_output", spy)
    monkeypatch.setattr(Figure, "savefig", half_written)
    with pytest.raises(HybridNavError, match=r"fig\.png: cannot write the figure.*No space"):
        write(tmp_path)
    assert targets == [tmp_path / "fig.png"]  # through the one writer
    assert os.listdir(tmp_path) == ["fig.png"]
    assert (tmp_path / "fig.png").read_bytes() == b"the previous figure"

    monkeypatch.undo()
    write(tmp_path)
    assert (tmp_path / "fig.png").read_bytes()[:8] == PNG_MAGIC
