"""A navigation run as a movie: a GIF, or an MP4 when ffmpeg is installed.

:func:`animate_run` samples simulated time evenly and draws each frame as
:func:`~hybridnav.plots.run.draw_run` would at that moment (the rooms and obstacles as they
were then, the path so far, the active plan), writing the movie atomically.  GIF frames are
drawn over a saved background and only the artists that change are redrawn (see
:class:`_GifWriter`); MP4 frames go to ffmpeg through matplotlib.  Nothing here touches
pyplot's global state.
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle
from PIL import Image

from hybridnav.errors import HybridNavError
from hybridnav.io.files import atomic_output
from hybridnav.plots.artists import (
    GID_MOVING_OBSTACLE,
    base_world,
    figure_size_in,
    mark_closed_doorway,
    moving_path_patch,
    obstacle_patch,
)
from hybridnav.plots.style import (
    ACTIVE_COLOR,
    CONTACT_COLOR,
    PATH_COLOR,
    TEXT_STYLE,
    checkpoint_style,
    moving_shades,
    serif_axes,
)
from hybridnav.plots.trajectory import (
    Track,
    frame_times_ms,
    heading_ticks,
    new_checkpoint_masks,
    plan_points,
    robot_radius_m,
    robot_track,
    world_states,
)
from hybridnav.plots.world import draw_doorway, draw_world

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.text import Text

    from hybridnav.io.trajectory import TrajectoryRecord
    from hybridnav.signals import FloatArray
    from hybridnav.world.model import MovingObstacle, World

ANIMATION_WIDTH_IN = 6.0
ANIMATION_DPI = 100
ANIMATION_FPS = 20
# 1000 * 10.24 / 20 fps = one frame per 512 ms of simulated time
ANIMATION_SPEEDUP = 10.24
# a 120 s run at one frame per 512 ms is 236 frames; longer runs are sampled more coarsely
ANIMATION_MAX_FRAMES = 240


# ---------------------------------------------------------------------------------------------
# the frames


@dataclass(eq=False)
class _Toggle:
    """Artists shown from ``since_ms`` until just before ``until_ms``."""

    artists: list[Artist]
    since_ms: float
    until_ms: float

    def update(self, t_ms: float) -> None:
        shown = self.since_ms <= t_ms < self.until_ms
        for artist in self.artists:
            artist.set_visible(shown)


def _draw_world_states(ax: Axes, world: World, t_end_ms: float) -> list[_Toggle]:
    """Doorways and static obstacles for each state of the world, each shown in its time."""
    toggles = []
    was_open = {d.name for d in world.doorways if d.is_open}
    for since_ms, until_ms, state in world_states(world, t_end_ms):
        artists: list[Artist] = []
        for door in state.doorways:
            artists.extend(draw_doorway(ax, door))
            if not door.is_open and door.name in was_open:
                artists.append(mark_closed_doorway(ax, door))  # closed during the run
        for obstacle in state.obstacles:
            patch = obstacle_patch(obstacle, present=obstacle.present)
            ax.add_patch(patch)
            artists.append(patch)
        toggles.append(_Toggle(artists, since_ms, until_ms))
    return toggles


@dataclass(eq=False)
class _Frames:
    """The artists an animation frame updates."""

    record: TrajectoryRecord
    world: World
    track: Track
    radius_m: float
    new_masks: list[np.ndarray]
    toggles: list[_Toggle]
    path: Line2D
    robot: Circle
    heading: Line2D
    moving: list[tuple[MovingObstacle, Circle]]
    pending: Line2D
    pending_new: Line2D
    reached: Line2D
    active: Line2D
    contacts: Line2D
    clock: Text

    @property
    def figure(self) -> Figure:
        fig = self.path.get_figure(root=True)
        assert isinstance(fig, Figure)
        return fig

    def artists(self) -> list[Artist]:
        """Every artist a frame may change (the rest is the same in every frame)."""
        # in this order: the GIF writer draws artists of equal zorder in turn
        changing: list[Artist] = [self.path, self.robot, self.heading, self.pending]
        changing += [self.pending_new, self.reached, self.active, self.contacts, self.clock]
        changing += [disc for _, disc in self.moving]
        return changing + [artist for toggle in self.toggles for artist in toggle.artists]

    def freeze_layout(self, t_ms: float, dpi: float) -> None:
        """Lay the figure out once, at ``t_ms`` (the longest clock text), and keep it so:
        laying it out for every frame costs more than drawing one, and would let it move."""
        fig = self.figure
        fig.set_dpi(dpi)
        self.update(t_ms)
        fig.draw_without_rendering()
        fig.set_layout_engine("none")

    def update(self, t_ms: float) -> None:
        for toggle in self.toggles:
            toggle.update(t_ms)
        pose = self.track.pose_at(np.array([t_ms]))[0]
        row = self.track.row_at(t_ms)
        events = self.record.events
        upto = events.t_ms <= t_ms
        xy = np.vstack([np.asarray(events.pose)[upto, :2], pose[:2]])
        self.path.set_data(xy[:, 0], xy[:, 1])
        self.robot.set_center((pose[0], pose[1]))
        tick = heading_ticks(pose[None, :], self.radius_m)[0]
        self.heading.set_data(tick[:, 0], tick[:, 1])
        for moving, disc in self.moving:
            x, y = np.asarray(moving.path.position_m(t_ms), dtype=float)
            disc.set_center((float(x), float(y)))
        hit = np.asarray(events.contact, dtype=bool) & upto
        self.contacts.set_data(np.asarray(events.pose)[hit, 0], np.asarray(events.pose)[hit, 1])
        self._update_plan(int(events.plan_index[row]), int(events.checkpoint_index[row]))
        self.clock.set_text(f"t = {t_ms / 1000.0:5.1f} s")

    def _update_plan(self, plan: int, index: int) -> None:
        empty = np.zeros((0, 2))
        points, new = empty, np.zeros(0, dtype=bool)
        if 0 <= plan < len(self.record.plans):
            points, new = plan_points(self.record, plan), self.new_masks[plan]
        ahead = np.arange(len(points)) >= index
        for line, select in (
            (self.reached, ~ahead),
            (self.pending, ahead & ~new),
            (self.pending_new, ahead & new),
        ):
            line.set_data(points[select, 0], points[select, 1])
        current = points[index : index + 1] if 0 <= index < len(points) else empty
        self.active.set_data(current[:, 0], current[:, 1])


def _animation_figure(record: TrajectoryRecord, world: World, track: Track) -> _Frames:
    fig = Figure(layout="constrained")
    fig.set_size_inches(*figure_size_in(world, ANIMATION_WIDTH_IN, 0))
    ax = fig.add_subplot()
    # walls, start and goal once; the doorways and obstacles change with time
    draw_world(ax, replace(base_world(world), doorways=()))
    toggles = _draw_world_states(ax, world, track.t_end_ms)
    serif_axes(ax)
    radius_m = robot_radius_m(record)
    moving = []
    for obstacle in world.moving_obstacles:
        ax.add_patch(moving_path_patch(obstacle))
        disc = Circle((0.0, 0.0), obstacle.radius_m, facecolor=moving_shades(2)[1], edgecolor="0.2")
        disc.set(linewidth=0.5, zorder=3, gid=GID_MOVING_OBSTACLE)
        ax.add_patch(disc)
        moving.append((obstacle, disc))
    robot = Circle((0.0, 0.0), radius_m, facecolor=(0.5, 0.5, 0.5, 0.6), edgecolor="0.2")
    robot.set(linewidth=0.8, zorder=6)
    ax.add_patch(robot)

    def line(**style: Any) -> Line2D:
        (artist,) = ax.plot([], [], **style)
        return artist

    frames = _Frames(
        record=record,
        world=world,
        track=track,
        radius_m=radius_m,
        new_masks=new_checkpoint_masks(record),
        toggles=toggles,
        path=line(color=PATH_COLOR, linewidth=0.8, zorder=4),
        robot=robot,
        heading=line(color="0.1", linewidth=1.2, zorder=6.5),
        moving=moving,
        pending=line(zorder=7, **checkpoint_style(False, False)),
        pending_new=line(zorder=7, **checkpoint_style(True, False)),
        # reached ones fade to gray (hollow means superseded, as in the figure)
        reached=line(
            zorder=7,
            **{
                **checkpoint_style(False, False),
                "markerfacecolor": "0.6",
                "markeredgecolor": "0.6",
            },
        ),
        active=line(
            marker="o",
            markersize=9,
            markerfacecolor="none",
            markeredgecolor=ACTIVE_COLOR,
            markeredgewidth=1.4,
            linestyle="none",
            zorder=7.5,
        ),
        contacts=line(marker="x", color=CONTACT_COLOR, markersize=5, linestyle="none", zorder=8),
        clock=ax.set_title("", loc="right", **TEXT_STYLE),
    )
    ax.set_title(str(record.attrs.get("world_name") or world.name), loc="left", **TEXT_STYLE)
    return frames


class _GifWriter:
    """Frames drawn over a saved background, made palette images as they come, and saved by
    Pillow at the end.

    matplotlib's ``PillowWriter`` re-renders and re-lays-out the whole figure for every frame
    (about 90 ms a frame here, 21 s for a 120 s run); redrawing only the artists that change
    takes a tenth of that, and palette frames need a third of the memory of RGB ones.
    """

    def __init__(self, fps: int) -> None:
        self.fps = fps
        self._images: list[Image.Image] = []
        self._outfile = ""
        self._canvas: Any = None
        self._background: Any = None
        self._artists: list[Artist] = []
        self._palette: Image.Image | None = None

    def setup(self, frames: _Frames, outfile: str, dpi: float) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        self._outfile = outfile
        fig = frames.figure
        fig.set_dpi(dpi)
        self._canvas = FigureCanvasAgg(fig)
        self._artists = sorted(frames.artists(), key=lambda a: a.get_zorder())
        for artist in self._artists:
            artist.set_animated(True)  # left out of the background
        self._canvas.draw()
        self._background = self._canvas.copy_from_bbox(fig.bbox)
        # one palette for every frame (a palette per frame makes colours flicker), from the
        # background and the frame the layout was frozen at, the last, which has the most in it
        # (the background alone lacks the moving things; the last frame may hide the goal)
        background = self._snapshot()
        last = self._render(frames)
        both = Image.new("RGB", (background.width, 2 * background.height))
        both.paste(background, (0, 0))
        both.paste(last, (0, background.height))
        self._palette = both.quantize(256, method=Image.Quantize.MEDIANCUT)

    def _snapshot(self) -> Image.Image:
        canvas = self._canvas
        rgba = Image.frombuffer(
            "RGBA", canvas.get_width_height(), canvas.buffer_rgba(), "raw", "RGBA", 0, 1
        )
        return rgba.convert("RGB")

    def _render(self, frames: _Frames) -> Image.Image:
        self._canvas.restore_region(self._background)
        for artist in self._artists:
            frames.figure.draw_artist(artist)
        return self._snapshot()

    def grab(self, frames: _Frames) -> None:
        image = self._render(frames).quantize(palette=self._palette, dither=Image.Dither.NONE)
        self._images.append(image)

    def finish(self) -> None:
        first, *rest = self._images
        first.save(
            self._outfile,
            format="GIF",
            save_all=True,
            append_images=rest,
            duration=round(1000 / self.fps),
            loop=0,
        )

    def abandon(self) -> None:
        self._images.clear()


class _Mp4Writer:
    """matplotlib's ``FFMpegWriter``: every frame rendered in full and piped to ffmpeg.

    ffmpeg writes the file itself: when it fails (a full disk, say) it stops reading frames
    and exits non-zero.  That is raised as an ``OSError`` with ffmpeg's last line of
    complaint, so :func:`~hybridnav.io.files.atomic_output` reports one line, instead of a
    broken pipe and a ``CalledProcessError`` with ffmpeg's whole log.
    """

    def __init__(self, fps: int) -> None:
        from matplotlib import animation

        self._writer = animation.FFMpegWriter(fps=fps)

    def setup(self, frames: _Frames, outfile: str, dpi: float) -> None:
        self._writer.setup(frames.figure, outfile, dpi=dpi)

    def grab(self, frames: _Frames) -> None:
        try:
            self._writer.grab_frame()
        except BrokenPipeError:
            self.finish()  # ffmpeg has gone: raises what it said, if it said anything
            raise

    def finish(self) -> None:
        import logging
        import subprocess

        # matplotlib logs ffmpeg's whole output as a warning when it fails: the error says it
        log = logging.getLogger("matplotlib.animation")
        level = log.level
        log.setLevel(logging.ERROR)
        try:
            self._writer.finish()
        except subprocess.CalledProcessError as err:
            raise OSError(f"ffmpeg failed: {_last_line(err.stderr)}") from None
        finally:
            log.setLevel(level)

    def abandon(self) -> None:
        # close the pipe and let ffmpeg end, so no process is left behind (quietly: the error
        # that got us here is the one to report)
        with contextlib.suppress(Exception):
            self.finish()


def _last_line(output: str | bytes | None) -> str:
    """The last non-empty line of a program's output (``no message`` if there is none)."""
    text = output.decode(errors="replace") if isinstance(output, bytes) else output or ""
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return lines[-1] if lines else "no message"


def _movie_writer(path: Path, fps: int) -> _GifWriter | _Mp4Writer:
    from matplotlib import animation

    suffix = path.suffix.lower()
    if suffix == ".gif":
        return _GifWriter(fps)
    if suffix == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise HybridNavError(
                f"{path}: writing an MP4 needs ffmpeg, which is not installed; "
                f"ask for {path.with_suffix('.gif').name} instead"
            )
        return _Mp4Writer(fps)
    raise HybridNavError(
        f"{path}: cannot write an animation as {suffix or 'a file without a suffix'!r}; "
        "use .gif (or .mp4 with ffmpeg installed)"
    )


def animate_run(
    record: TrajectoryRecord,
    path: str | Path,
    *,
    world: World | None = None,
    fps: int = ANIMATION_FPS,
    speedup: float = ANIMATION_SPEEDUP,
    max_frames: int = ANIMATION_MAX_FRAMES,
    dpi: float = ANIMATION_DPI,
) -> Path:
    """Animate one run into a GIF (or an MP4 when ffmpeg is installed).

    Frames sample simulated time evenly from the first event to the last, ``1000 * speedup /
    fps`` ms apart (512 ms by default), fewer and further apart if that would exceed
    ``max_frames``.  Each frame shows the rooms and obstacles as they were then, the path so
    far, the robot with its heading, the moving obstacles, the active plan's checkpoints (the
    one being reached ringed in blue, ones already reached hollow, replanned ones as
    triangles), the contacts so far, and the time.

    The movie is written to a temporary file beside ``path`` and renamed into place, so a
    failed animation leaves nothing behind.

    Args:
        record: the run.
        path: the file to write, ending in ``.gif`` or ``.mp4``.
        world: the world of the run; by default rebuilt from the copy stored in ``record``.
        fps: frames per second of the movie.
        speedup: simulated seconds per second of movie (before ``max_frames`` applies).
        max_frames: the most frames to render.
        dpi: pixels per inch of the 6-inch-wide frames.

    Returns:
        ``path``.

    Raises:
        HybridNavError: an unsupported suffix, MP4 without ffmpeg, bad numbers, a record
            without events, or the file cannot be written.
    """
    path = Path(path)
    if isinstance(fps, bool) or not isinstance(fps, int) or fps <= 0:
        raise HybridNavError(f"animate_run: fps must be a positive integer, got {fps!r}")
    if isinstance(max_frames, bool) or not isinstance(max_frames, int) or max_frames <= 0:
        raise HybridNavError(
            f"animate_run: max_frames must be a positive integer, got {max_frames!r}"
        )
    if not (isinstance(speedup, int | float) and math.isfinite(speedup) and speedup > 0):
        raise HybridNavError(f"animate_run: speedup must be a positive number, got {speedup!r}")
    writer = _movie_writer(path, fps)
    track = robot_track(record)
    if track is None:
        raise HybridNavError(f"{record.path}: the run recorded no events; nothing to animate")
    world = record.world() if world is None else world
    frames = _animation_figure(record, world, track)
    times_ms = frame_times_ms(track, 1000.0 * speedup / fps, max_frames)
    _write_movie_atomically(path, writer, frames, times_ms, dpi)
    return path


def _write_movie_atomically(
    path: Path, writer: _GifWriter | _Mp4Writer, frames: _Frames, times_ms: FloatArray, dpi: float
) -> None:
    with atomic_output(path, "animation") as tmp:
        frames.freeze_layout(float(times_ms[-1]), dpi)
        writer.setup(frames, str(tmp), dpi)
        try:
            for t_ms in times_ms:
                frames.update(float(t_ms))
                writer.grab(frames)
        except BaseException:
            writer.abandon()
            raise
        writer.finish()
