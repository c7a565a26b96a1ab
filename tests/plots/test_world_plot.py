"""Every shipped world draws to a non-empty PNG with the axes at its bounds."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # after use(): the backend must be chosen first

from hybridnav.plots.world import draw_world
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
