"""The animation of a navigation run (plots.animation), from trajectory files of real runs."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from matplotlib.lines import Line2D  # after use(): the backend must be chosen first
from PIL import Image
from run_records import span_ms, with_replan

from hybridnav.errors import HybridNavError
from hybridnav.io.trajectory import TrajectoryRecord
from hybridnav.plots import animation
from hybridnav.plots.animation import animate_run
from hybridnav.plots.trajectory import robot_track

GIF_STEP_MS = 512  # the default: 1000 * speedup 10.24 / 20 fps


def _data(line: Line2D) -> np.ndarray:
    return np.column_stack([np.asarray(line.get_xdata()), np.asarray(line.get_ydata())])


def test_gif_has_one_frame_per_512_ms(moving: TrajectoryRecord, tmp_path: Path) -> None:
    path = animate_run(moving, tmp_path / "run.gif")
    assert path == tmp_path / "run.gif"
    assert path.stat().st_size > 1000
    with Image.open(path) as gif:
        assert gif.n_frames == math.ceil(span_ms(moving) / GIF_STEP_MS) + 1
        assert gif.info["duration"] == 50  # 20 fps
    assert [p.name for p in tmp_path.iterdir()] == ["run.gif"]


def test_gif_frames_capped(changing: TrajectoryRecord, tmp_path: Path) -> None:
    path = animate_run(with_replan(changing), tmp_path / "capped.gif", max_frames=7)
    with Image.open(path) as gif:
        assert gif.n_frames == 7


def test_frame_shows_the_active_plan_doorways_and_obstacle_then(
    changing: TrajectoryRecord, moving: TrajectoryRecord
) -> None:
    record = with_replan(changing)
    world = record.world()
    track = robot_track(record)
    assert track is not None
    frames = animation._animation_figure(record, world, track)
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

    track = robot_track(moving)
    assert track is not None
    frames = animation._animation_figure(moving, moving.world(), track)
    frames.update(7000.0)
    ((rover, disc),) = frames.moving
    np.testing.assert_allclose(disc.get_center(), rover.path.position_m(7000.0))


def test_mp4_without_ffmpeg_is_a_user_error(
    moving: TrajectoryRecord, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from matplotlib import animation as mpl_animation

    monkeypatch.setattr(mpl_animation.writers, "is_available", lambda name: False)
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
    update = animation._Frames.update

    def fail_on_fifth(self: animation._Frames, t_ms: float) -> None:
        calls.append(t_ms)
        if len(calls) == 5:
            raise RuntimeError("bug in a frame")
        update(self, t_ms)

    monkeypatch.setattr(animation._Frames, "update", fail_on_fifth)
    with pytest.raises(RuntimeError, match="bug in a frame"):
        animate_run(moving, tmp_path / "run.gif")
    assert not list(tmp_path.iterdir())
