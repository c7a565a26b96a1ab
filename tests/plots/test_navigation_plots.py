"""Figs. 7-9 of a navigation run and its animation, from trajectory files made by real runs."""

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
from PIL import Image

from hybridnav.errors import HybridNavError
from hybridnav.io.trajectory import TrajectoryRecord, read_trajectory
from hybridnav.plots import navigation
from hybridnav.plots.navigation import animate_run, draw_run, figure_run, save_run_figure
from hybridnav.resources import data_dir
from hybridnav.runtime.scheduler import Plan
from hybridnav.world.files import load_world, resolve_world

HORIZON_MS = 20480
GIF_STEP_MS = 512  # the default: 1000 * speedup 10.24 / 20 fps
CHANGE_T_MS = 8192  # when three_rooms_changing closes its lower doorway
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _run(world: str, out: Path) -> TrajectoryRecord:
    from hydra import compose, initialize_config_dir

    from hybridnav.app.navigation import run

    with initialize_config_dir(config_dir=str(data_dir("conf")), version_base="1.3"):
        cfg = compose(
            "run", [f"world={world}", f"horizon_ms={HORIZON_MS}", f"paths.output_dir={out}"]
        )
    written = run(cfg)
    # run() returns what it wrote; older versions returned the trajectory path itself
    return read_trajectory(getattr(written, "trajectory", written))


@pytest.fixture(scope="module")
def changing(tmp_path_factory: pytest.TempPathFactory) -> TrajectoryRecord:
    """A 20 s run through the world whose lower doorway closes at 8.192 s."""
    return _run("three_rooms_changing", tmp_path_factory.mktemp("changing"))


@pytest.fixture(scope="module")
def moving(tmp_path_factory: pytest.TempPathFactory) -> TrajectoryRecord:
    """A 20 s run past the obstacle circling in the middle room."""
    return _run("three_rooms_moving_obstacle", tmp_path_factory.mktemp("moving"))


@pytest.fixture
def ax() -> Iterator[Axes]:
    fig, axes = plt.subplots()
    yield axes
    plt.close(fig)


def _span_ms(record: TrajectoryRecord) -> float:
    return float(record.events.t_ms[-1] - record.events.t_ms[0])


def _footprint_times_ms(record: TrajectoryRecord, interval_ms: float) -> np.ndarray:
    """Every interval from the first event, and the last event (once, if it is on the grid)."""
    t0, t1 = float(record.events.t_ms[0]), float(record.events.t_ms[-1])
    regular = t0 + interval_ms * np.arange(math.floor((t1 - t0) / interval_ms) + 1)
    return np.unique(np.append(regular, t1))


def _by_gid(ax: Axes, gid: str) -> list[Line2D]:
    return [line for line in ax.get_lines() if line.get_gid() == gid]


def _data(line: Line2D) -> np.ndarray:
    return np.column_stack([np.asarray(line.get_xdata()), np.asarray(line.get_ydata())])


def _with_replan(record: TrajectoryRecord) -> TrajectoryRecord:
    """Fig. 9 by hand: at 8.192 s the lower-doorway checkpoint gives way to the upper one.

    The events say the robot passed the west doorway (checkpoint 0) at 4.096 s and was on its
    way to the lower one when the new plan came.
    """
    first = Plan(0, np.array([[0.5, 0.35], [1.0, 0.13], [1.35, 0.15]]), "start")
    second = Plan(CHANGE_T_MS, np.array([[1.0, 0.39], [1.35, 0.15]]), "world_change")
    t_ms = record.events.t_ms
    after = t_ms >= CHANGE_T_MS
    events = dataclasses.replace(
        record.events,
        plan_index=after.astype(np.int32),
        checkpoint_index=np.where(after, 0, (t_ms >= 4096).astype(np.int32)).astype(np.int32),
    )
    return dataclasses.replace(record, plans=(first, second), events=events)


# ---------------------------------------------------------------------------------------------
# the figure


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
    span_ms = _span_ms(moving)
    on_grid = span_ms % interval_ms == 0
    assert len(circles) == math.floor(span_ms / interval_ms) + 1 + (0 if on_grid else 1)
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
    expected = rover.path.position_m(_footprint_times_ms(moving, 2048))
    centres = np.array([d.get_center() for d in discs])  # type: ignore[attr-defined]
    np.testing.assert_allclose(centres, expected)
    assert {d.get_radius() for d in discs} == {rover.radius_m}  # type: ignore[attr-defined]
    # light to dark: later discs are darker
    shade = [sum(d.get_facecolor()[:3]) for d in discs]
    assert shade == sorted(shade, reverse=True)


def test_replanned_checkpoint_is_a_triangle(changing: TrajectoryRecord, ax: Axes) -> None:
    draw_run(ax, _with_replan(changing))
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
    contact = np.zeros(len(changing.events), dtype=bool)
    contact[[10, 40]] = True
    record = dataclasses.replace(
        changing, events=dataclasses.replace(changing.events, contact=contact)
    )
    draw_run(ax, record)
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
        empty = dataclasses.replace(
            changing, events=dataclasses.replace(changing.events, **_no_rows(changing))
        )
        draw_run(empty_ax, empty)
        assert not [p for p in empty_ax.patches if p.get_gid() == "footprint"]
        b = changing.world().bounds
        assert empty_ax.get_xlim() == pytest.approx((b.x_min_m, b.x_max_m))
    finally:
        plt.close(fig)
    with pytest.raises(HybridNavError, match="world_yaml"):
        draw_run(ax, dataclasses.replace(changing, attrs={}))
    with pytest.raises(HybridNavError, match="footprint_interval_ms"):
        draw_run(ax, changing, footprint_interval_ms=0)


def _no_rows(record: TrajectoryRecord) -> dict[str, np.ndarray]:
    return {f.name: getattr(record.events, f.name)[:0] for f in dataclasses.fields(record.events)}


# ---------------------------------------------------------------------------------------------
# the animation


def test_gif_has_one_frame_per_512_ms(moving: TrajectoryRecord, tmp_path: Path) -> None:
    path = animate_run(moving, tmp_path / "run.gif")
    assert path == tmp_path / "run.gif"
    assert path.stat().st_size > 1000
    with Image.open(path) as gif:
        assert gif.n_frames == math.ceil(_span_ms(moving) / GIF_STEP_MS) + 1
        assert gif.info["duration"] == 50  # 20 fps
    assert [p.name for p in tmp_path.iterdir()] == ["run.gif"]


def test_gif_frames_capped(changing: TrajectoryRecord, tmp_path: Path) -> None:
    path = animate_run(_with_replan(changing), tmp_path / "capped.gif", max_frames=7)
    with Image.open(path) as gif:
        assert gif.n_frames == 7


def test_frame_shows_the_active_plan_doorways_and_obstacle_then(
    changing: TrajectoryRecord, moving: TrajectoryRecord
) -> None:
    record = _with_replan(changing)
    world = record.world()
    track = navigation._track(record)
    assert track is not None
    frames = navigation._animation_figure(record, world, track)
    frames.update(6000.0)  # plan 0, on the way to the lower doorway
    np.testing.assert_allclose(_data(frames.active), [[1.0, 0.13]])
    np.testing.assert_allclose(_data(frames.reached), [[0.5, 0.35]])
    assert len(_data(frames.pending_new)) == 0
    (before, after) = frames.toggles
    assert all(a.get_visible() for a in before.artists)
    assert not any(a.get_visible() for a in after.artists)
    frames.update(10000.0)  # plan 1: the new checkpoint, a triangle, is the active one
    np.testing.assert_allclose(_data(frames.active), [[1.0, 0.39]])
    np.testing.assert_allclose(_data(frames.pending_new), [[1.0, 0.39]])
    assert frames.pending_new.get_marker() == "^"
    assert not any(a.get_visible() for a in before.artists)
    assert all(a.get_visible() for a in after.artists)  # the lower doorway closed
    assert frames.clock.get_text() == "t =  10.0 s"
    x_m, y_m = np.asarray(frames.path.get_xdata()), np.asarray(frames.path.get_ydata())
    np.testing.assert_allclose([x_m[0], y_m[0]], record.events.pose[0, :2])

    track = navigation._track(moving)
    assert track is not None
    frames = navigation._animation_figure(moving, moving.world(), track)
    frames.update(7000.0)
    ((rover, disc),) = frames.moving
    np.testing.assert_allclose(disc.get_center(), rover.path.position_m(7000.0))


def test_frames_sample_time_evenly() -> None:
    track = navigation._Track(np.array([0.0, 1000.0]), np.zeros((2, 3)), np.array([0, 1]))
    np.testing.assert_allclose(navigation._frame_times_ms(track, 512, 100), [0, 500, 1000])
    np.testing.assert_allclose(navigation._frame_times_ms(track, 100, 3), [0, 500, 1000])


def test_mp4_without_ffmpeg_is_a_user_error(
    moving: TrajectoryRecord, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from matplotlib import animation

    monkeypatch.setattr(animation.writers, "is_available", lambda name: False)
    with pytest.raises(HybridNavError, match=r"run\.mp4.*ffmpeg.*run\.gif"):
        animate_run(moving, tmp_path / "run.mp4")
    with pytest.raises(HybridNavError, match=r"\.avi"):
        animate_run(moving, tmp_path / "run.avi")
    assert not list(tmp_path.iterdir())


def test_failing_writer_leaves_nothing_behind(
    moving: TrajectoryRecord, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    old = tmp_path / "run.gif"
    old.write_bytes(b"the previous animation")

    def half_written(self: Image.Image, fp: object, *args: object, **kwargs: object) -> None:
        Path(str(fp)).write_bytes(b"GIF89a half")
        raise OSError("disk full")

    monkeypatch.setattr(Image.Image, "save", half_written)
    with pytest.raises(HybridNavError, match=r"run\.gif.*disk full"):
        animate_run(moving, old)
    assert [p.name for p in tmp_path.iterdir()] == ["run.gif"]
    assert old.read_bytes() == b"the previous animation"


def test_failing_frame_leaves_nothing_behind(
    moving: TrajectoryRecord, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls = []
    update = navigation._Frames.update

    def fail_on_fifth(self: navigation._Frames, t_ms: float) -> None:
        calls.append(t_ms)
        if len(calls) == 5:
            raise RuntimeError("bug in a frame")
        update(self, t_ms)

    monkeypatch.setattr(navigation._Frames, "update", fail_on_fifth)
    with pytest.raises(RuntimeError, match="bug in a frame"):
        animate_run(moving, tmp_path / "run.gif")
    assert not list(tmp_path.iterdir())
