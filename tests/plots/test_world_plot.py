"""Every shipped world draws to a non-empty PNG with the axes at its bounds; the world figure
(``hnav worlds show``) is written to scale and atomically."""

from __future__ import annotations

import os
import struct
from pathlib import Path
from typing import Any

import matplotlib
import pytest

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # after use(): the backend must be chosen first
from matplotlib.figure import Figure

from hybridnav.errors import HybridNavError
from hybridnav.plots.world import draw_world, save_world_figure
from hybridnav.world.files import list_worlds, load_world, resolve_world
from hybridnav.world.model import WorldChange


@pytest.mark.parametrize("path", list_worlds(), ids=lambda p: p.stem)
@pytest.mark.parametrize("show_unknown", [True, False], ids=["all", "known"])
def test_draw_shipped_world(tmp_path: Path, path: Path, show_unknown: bool) -> None:
    world = load_world(path)
    fig, ax = plt.subplots(figsize=(6, 3))
    try:
        assert draw_world(ax, world, show_unknown=show_unknown) is ax
        out = tmp_path / f"{world.name}.png"
        fig.savefig(out, dpi=80)
        assert out.stat().st_size > 1000
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        b = world.bounds
        assert ax.get_xlim() == pytest.approx((b.x_min_m, b.x_max_m))
        assert ax.get_ylim() == pytest.approx((b.y_min_m, b.y_max_m))
        assert ax.get_xlabel() == "x [m]"
    finally:
        plt.close(fig)


def test_draw_closed_doorway_and_absent_obstacle(tmp_path: Path) -> None:
    world = load_world(resolve_world("three_rooms_static_obstacle"))
    world = world.apply(WorldChange(0, "close", "lower")).apply(WorldChange(0, "remove", "crate"))
    fig, ax = plt.subplots()
    try:
        draw_world(ax, world)
        dashed = [line for line in ax.get_lines() if line.get_linestyle() == "--"]
        assert len(dashed) == 2  # west and upper stay open
        # frame, 5 walls, the closed doorway, the (outlined) absent crate, the robot
        assert len(ax.patches) == 1 + 5 + 1 + 1 + 1
        fig.savefig(tmp_path / "closed.png")
    finally:
        plt.close(fig)


# ---------------------------------------------------------------------------------------------
# save_world_figure: what `hnav worlds show` writes

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("path", list_worlds(), ids=lambda p: p.stem)
def test_world_figure_is_a_png_of_the_worlds_aspect(tmp_path: Path, path: Path) -> None:
    world = load_world(path)
    out = save_world_figure(world, tmp_path / "sub" / "world.png")  # the folder is created
    assert out == tmp_path / "sub" / "world.png"
    data = out.read_bytes()
    assert data[:8] == PNG_MAGIC
    width_px, height_px = struct.unpack(">II", data[16:24])
    # 8 in along the longer side (at least 3 in x 2.5 in), 0.6 in more for the title, 150 dpi
    b = world.bounds
    width_m, height_m = b.x_max_m - b.x_min_m, b.y_max_m - b.y_min_m
    scale_in_per_m = 8.0 / max(width_m, height_m)
    width_in = max(width_m * scale_in_per_m, 3.0)
    height_in = max(height_m * scale_in_per_m, 2.5) + 0.6
    assert (width_px, height_px) == (round(width_in * 150), round(height_in * 150))
    assert os.listdir(out.parent) == ["world.png"]  # no temporary file


def test_world_figure_vector_formats(tmp_path: Path) -> None:
    world = load_world(resolve_world("three_rooms"))
    assert save_world_figure(world, tmp_path / "w.pdf").read_bytes()[:5] == b"%PDF-"
    assert save_world_figure(world, tmp_path / "w.svg").read_bytes().lstrip()[:5] == b"<?xml"


def test_world_figure_bad_suffix_is_one_user_error(tmp_path: Path) -> None:
    world = load_world(resolve_world("three_rooms"))
    with pytest.raises(HybridNavError) as info:
        save_world_figure(world, tmp_path / "world.bmp")
    message = str(info.value)
    assert message.startswith(f"{tmp_path / 'world.bmp'}: ")
    assert "\n" not in message
    assert os.listdir(tmp_path) == []


def test_world_figure_failed_write_leaves_the_old_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    world = load_world(resolve_world("three_rooms"))
    old = tmp_path / "world.png"
    old.write_bytes(b"the previous image")

    def half_written(self: Figure, handle: Any, **_: Any) -> None:
        handle.write(b"\x89PNG half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", half_written)
    with pytest.raises(HybridNavError, match=r"world\.png: cannot write the figure.*No space"):
        save_world_figure(world, old)
    assert os.listdir(tmp_path) == ["world.png"]
    assert old.read_bytes() == b"the previous image"


def test_world_figure_under_a_file_names_it(tmp_path: Path) -> None:
    blocker = tmp_path / "blocker"
    blocker.write_text("a file, not a folder")
    world = load_world(resolve_world("three_rooms"))
    with pytest.raises(HybridNavError, match="cannot write the figure") as info:
        save_world_figure(world, blocker / "world.png")
    assert str(blocker / "world.png") in str(info.value)
    assert os.listdir(tmp_path) == ["blocker"]
