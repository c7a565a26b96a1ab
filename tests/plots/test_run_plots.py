"""Figs. 7-9 of a navigation run (plots.run), from trajectory files made by real runs."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import matplotlib.image as mpimg  # after use(): the backend must be chosen first
import matplotlib.pyplot as plt
from matplotlib.axes import Axes
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Polygon
from run_records import (
    expected_footprint_times_ms,
    span_ms,
    with_contacts,
    with_replan,
    without_events,
)

from hybridnav.errors import HybridNavError
from hybridnav.io.trajectory import TrajectoryRecord
from hybridnav.plots.run import draw_run, figure_run, save_run_figure
from hybridnav.world.files import load_world, resolve_world

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def ax() -> Iterator[Axes]:
    fig, axes = plt.subplots()
    yield axes
    plt.close(fig)


def _by_gid(ax: Axes, gid: str) -> list[Line2D]:
    return [line for line in ax.get_lines() if line.get_gid() == gid]


def _data(line: Line2D) -> np.ndarray:
    return np.column_stack([np.asarray(line.get_xdata()), np.asarray(line.get_ydata())])


# ---------------------------------------------------------------------------------------------
# saving


def test_save_run_figure_writes_png_and_pdf_at_the_worlds_aspect(
    changing: TrajectoryRecord, tmp_path: Path
) -> None:
    png, pdf = save_run_figure(changing, tmp_path / "fig9")
    assert (png.name, pdf.name) == ("fig9.png", "fig9.pdf")
    assert png.read_bytes()[:8] == PNG_MAGIC
    assert pdf.read_bytes()[:5] == b"%PDF-"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig9.pdf", "fig9.png"]  # no temp
    image = mpimg.imread(png)
    fig = figure_run(changing)
    width_in, height_in = fig.get_size_inches()
    assert width_in > 1.5 * height_in  # the three rooms are 1.5 m x 0.5 m: a wide figure
    assert image.shape[1] / image.shape[0] == pytest.approx(width_in / height_in, rel=0.01)
    fig.draw_without_rendering()  # lays the figure out, as saving did
    box = fig.axes[0].get_window_extent()
    assert box.height / box.width == pytest.approx(0.5 / 1.5, rel=0.02)  # to scale


def test_save_run_figure_single_path_and_bad_format(
    changing: TrajectoryRecord, tmp_path: Path
) -> None:
    assert save_run_figure(changing, tmp_path / "sub" / "run.svg") == [tmp_path / "sub/run.svg"]
    assert (tmp_path / "sub" / "run.svg").read_bytes().lstrip().startswith(b"<?xml")
    with pytest.raises(HybridNavError, match=r"run\.bmp"):
        save_run_figure(changing, tmp_path / "run", formats=("png", "bmp"))
    assert not list(tmp_path.glob("run*"))  # checked before anything is written
    with pytest.raises(HybridNavError, match="is a folder"):
        save_run_figure(changing, tmp_path / "sub")


# ---------------------------------------------------------------------------------------------
# what is drawn


def test_axes_limits_are_the_world_files_bounds(changing: TrajectoryRecord, ax: Axes) -> None:
    assert draw_run(ax, changing) is ax
    b = load_world(resolve_world("three_rooms_changing")).bounds
    assert ax.get_xlim() == pytest.approx((b.x_min_m, b.x_max_m))
    assert ax.get_ylim() == pytest.approx((b.y_min_m, b.y_max_m))
    assert ax.get_aspect() == 1.0
    assert "three_rooms_changing" in ax.get_title()
    assert str(changing.attrs["outcome"]) in ax.get_title()


@pytest.mark.parametrize("interval_ms", [2048, 1000])
def test_footprints_every_interval_plus_start_and_end(
    moving: TrajectoryRecord, ax: Axes, interval_ms: int
) -> None:
    draw_run(ax, moving, footprint_interval_ms=interval_ms)
    circles = [p for p in ax.patches if p.get_gid() == "footprint"]
    assert isinstance(circles[0], Circle)
    span = span_ms(moving)
    on_grid = span % interval_ms == 0
    assert len(circles) == math.floor(span / interval_ms) + 1 + (0 if on_grid else 1)
    radius_m = float(moving.attrs.get("robot_radius_m", 0.025))
    np.testing.assert_allclose([c.get_radius() for c in circles], radius_m)  # type: ignore[attr-defined]
    centres = np.array([c.get_center() for c in circles])  # type: ignore[attr-defined]
    pose = moving.events.pose
    np.testing.assert_allclose(centres[0], pose[0, :2])
    np.testing.assert_allclose(centres[-1], pose[-1, :2])


def test_moving_obstacle_drawn_along_its_path(moving: TrajectoryRecord, ax: Axes) -> None:
    draw_run(ax, moving)
    discs = [p for p in ax.patches if p.get_gid() == "moving-obstacle"]
    (rover,) = moving.world().moving_obstacles
    expected = rover.path.position_m(expected_footprint_times_ms(moving, 2048))
    centres = np.array([d.get_center() for d in discs])  # type: ignore[attr-defined]
    np.testing.assert_allclose(centres, expected)
    assert {d.get_radius() for d in discs} == {rover.radius_m}  # type: ignore[attr-defined]
    # light to dark: later discs are darker
    shade = [sum(d.get_facecolor()[:3]) for d in discs]
    assert shade == sorted(shade, reverse=True)


def test_replanned_checkpoint_is_a_triangle(changing: TrajectoryRecord, ax: Axes) -> None:
    draw_run(ax, with_replan(changing))
    (new,) = _by_gid(ax, "checkpoints-new")
    assert new.get_marker() == "^"
    np.testing.assert_allclose(_data(new), [[1.0, 0.39]])
    # the lower doorway was still ahead when the plan changed: superseded, drawn hollow
    (old,) = _by_gid(ax, "checkpoints-superseded")
    np.testing.assert_allclose(_data(old), [[1.0, 0.13]])
    assert old.get_markerfacecolor() == "white"
    # the west doorway had been reached, so leaving the new plan does not supersede it
    (first,) = _by_gid(ax, "checkpoints")
    np.testing.assert_allclose(_data(first), [[0.5, 0.35]])  # the goal has its star instead
    assert first.get_marker() == "o"
    assert first.get_markerfacecolor() == "black"
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "new checkpoint (replan at 8.2 s)" in labels
    assert "superseded checkpoint" in labels


def test_the_closed_doorway_is_drawn_closed(changing: TrajectoryRecord, ax: Axes) -> None:
    draw_run(ax, changing)
    lower = changing.world().doorway("lower")
    filled = [
        p
        for p in ax.patches
        if isinstance(p, Polygon)
        and np.allclose(p.get_xy()[: len(lower.polygon_m)], lower.polygon_m)
    ]
    assert filled  # closed at 8.192 s, before the run ended
    (mark,) = _by_gid(ax, "closed-doorway:lower")
    assert np.allclose(np.asarray(mark.get_xdata()), 1.0)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "lower doorway closed at 8.2 s" in labels


def test_contacts_marked(changing: TrajectoryRecord, ax: Axes) -> None:
    draw_run(ax, with_contacts(changing, [10, 40]))
    (marks,) = _by_gid(ax, "contacts")
    assert marks.get_marker() == "x"
    expected = np.round(changing.events.pose[[10, 40], :2], 3)
    np.testing.assert_allclose(np.sort(_data(marks), axis=0), np.sort(expected, axis=0))


def test_missing_attributes_and_no_events(changing: TrajectoryRecord, ax: Axes) -> None:
    attrs = {"world_yaml": changing.attrs["world_yaml"]}  # an old or damaged file
    draw_run(ax, dataclasses.replace(changing, attrs=attrs))
    # the duration falls back on the last event's time; the counts that are missing are left out
    t_end_s = changing.events.t_ms[-1] / 1000.0
    title = ax.get_title()
    assert title.startswith(
        f"three_rooms_changing \N{EM DASH} outcome not recorded after {t_end_s:.1f} s"
    )
    assert "contact" not in title
    fig, empty_ax = plt.subplots()
    try:
        draw_run(empty_ax, without_events(changing))
        assert not [p for p in empty_ax.patches if p.get_gid() == "footprint"]
        b = changing.world().bounds
        assert empty_ax.get_xlim() == pytest.approx((b.x_min_m, b.x_max_m))
    finally:
        plt.close(fig)
    with pytest.raises(HybridNavError, match="world_yaml"):
        draw_run(ax, dataclasses.replace(changing, attrs={}))
    with pytest.raises(HybridNavError, match="footprint_interval_ms"):
        draw_run(ax, changing, footprint_interval_ms=0)
