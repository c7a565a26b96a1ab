"""The values the run figures and animations show (plots.trajectory): no drawing involved."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest
from run_records import CHANGE_T_MS, HORIZON_MS, with_contacts, with_replan

from hybridnav.io.trajectory import TrajectoryRecord
from hybridnav.plots.trajectory import (
    DEFAULT_ROBOT_RADIUS_M,
    Track,
    checkpoint_marks,
    closed_during_run,
    closing_time_ms,
    contact_points_m,
    footprint_times_ms,
    frame_times_ms,
    new_checkpoint_masks,
    replans_label,
    robot_radius_m,
    robot_track,
    run_title,
    world_states,
)


def _first_rows(record: TrajectoryRecord, n: int, **columns: np.ndarray) -> TrajectoryRecord:
    """The first ``n`` events of ``record``, with some columns replaced."""
    events = record.events
    cut = {f.name: getattr(events, f.name)[:n] for f in dataclasses.fields(events)}
    return dataclasses.replace(record, events=dataclasses.replace(events, **{**cut, **columns}))


def test_frames_sample_time_evenly() -> None:
    track = Track(np.array([0.0, 1000.0]), np.zeros((2, 3)), np.array([0, 1]))
    np.testing.assert_allclose(frame_times_ms(track, 512, 100), [0, 500, 1000])
    np.testing.assert_allclose(frame_times_ms(track, 100, 3), [0, 500, 1000])


def test_track_keeps_the_last_event_per_time_and_unwraps_heading(
    changing: TrajectoryRecord,
) -> None:
    pose = np.array([[0.1, 0.1, 3.0], [0.2, 0.1, 3.1], [0.3, 0.1, -3.1], [0.4, 0.1, -3.0]])
    record = _first_rows(changing, 4, t_ms=np.array([0, 0, 16, 32]), pose=pose)
    track = robot_track(record)
    assert track is not None
    np.testing.assert_array_equal(track.t_ms, [0, 16, 32])
    np.testing.assert_array_equal(track.row, [1, 2, 3])  # the state after the modules at 0 ms
    assert track.pose[1, 2] == pytest.approx(2 * math.pi - 3.1)  # across the seam, not round
    np.testing.assert_allclose(track.pose_at(np.array([8.0]))[0, :2], [0.25, 0.1])
    assert track.row_at(20.0) == 2
    assert robot_track(_first_rows(changing, 0)) is None


def test_footprints_on_the_grid_plus_the_end_once() -> None:
    track = Track(np.array([0.0, 5000.0]), np.zeros((2, 3)), np.array([0, 1]))
    np.testing.assert_allclose(footprint_times_ms(track, 2048), [0, 2048, 4096, 5000])
    on_grid = Track(np.array([0.0, 4096.0]), np.zeros((2, 3)), np.array([0, 1]))
    np.testing.assert_allclose(footprint_times_ms(on_grid, 2048), [0, 2048, 4096])


def test_checkpoints_of_a_replan(changing: TrajectoryRecord) -> None:
    record = with_replan(changing)
    masks = new_checkpoint_masks(record)
    assert [m.tolist() for m in masks] == [[False, False, False], [True, False]]
    marks = checkpoint_marks(record).without(np.array([1.35, 0.15]))  # the goal
    np.testing.assert_allclose(marks.points_m, [[0.5, 0.35], [1.0, 0.13], [1.0, 0.39]])
    assert marks.new.tolist() == [False, False, True]
    # the lower doorway was ahead when the plan changed; the west one had been reached
    assert marks.superseded.tolist() == [False, True, False]
    assert replans_label(record) == "replan at 8.2 s"


def test_the_worlds_states_and_the_doorway_that_closed(changing: TrajectoryRecord) -> None:
    world = changing.world()
    states = world_states(world, HORIZON_MS)
    assert [(lo, hi) for lo, hi, _ in states] == [(-math.inf, CHANGE_T_MS), (CHANGE_T_MS, math.inf)]
    assert [s.doorway("lower").is_open for _, _, s in states] == [True, False]
    assert len(world_states(world, CHANGE_T_MS - 1)) == 1
    closed = closed_during_run(world, world.at(HORIZON_MS))
    assert [d.name for d in closed] == ["lower"]
    assert closed_during_run(world, world.at(CHANGE_T_MS - 1)) == []
    assert closing_time_ms(world, "lower", HORIZON_MS) == CHANGE_T_MS
    assert closing_time_ms(world, "lower", CHANGE_T_MS - 1) is None


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        (0.03, 0.03),
        ("0.04", 0.04),
        (None, DEFAULT_ROBOT_RADIUS_M),  # a file from before the radius was recorded
        ("big", DEFAULT_ROBOT_RADIUS_M),
        (-1, DEFAULT_ROBOT_RADIUS_M),
        (math.nan, DEFAULT_ROBOT_RADIUS_M),
    ],
)
def test_robot_radius_from_the_attributes(
    changing: TrajectoryRecord, value: object, expected: float
) -> None:
    attrs = {k: v for k, v in changing.attrs.items() if k != "robot_radius_m"}
    if value is not None:
        attrs["robot_radius_m"] = value
    assert robot_radius_m(dataclasses.replace(changing, attrs=attrs)) == pytest.approx(expected)


def test_title_says_what_the_file_records(changing: TrajectoryRecord) -> None:
    world = changing.world()
    record = with_replan(changing)
    title = run_title(record, world, robot_track(record))
    assert title.startswith(f"three_rooms_changing \N{EM DASH} {changing.attrs['outcome']} after")
    assert "1 replan)" in title
    bare = dataclasses.replace(changing, attrs={}, plans=changing.plans[:1])
    assert run_title(bare, world, None) == "three_rooms_changing \N{EM DASH} outcome not recorded"
    unreachable = dataclasses.replace(
        bare, plans=(dataclasses.replace(changing.plans[0], checkpoints_m=np.zeros((0, 2))),)
    )
    assert run_title(unreachable, world, None).endswith("(goal unreachable)")


def test_contacts_once_per_millimetre(changing: TrajectoryRecord) -> None:
    record = with_contacts(changing, [10, 11, 40])
    pose = record.events.pose.copy()
    pose[10, :2], pose[11, :2] = [0.5001, 0.3001], [0.5003, 0.2999]  # the same millimetre
    record = dataclasses.replace(record, events=dataclasses.replace(record.events, pose=pose))
    expected = np.unique(np.round(pose[[10, 40], :2], 3), axis=0)
    np.testing.assert_allclose(contact_points_m(record), expected)
    assert contact_points_m(with_contacts(changing, [])).shape == (0, 2)


def test_needs_no_matplotlib() -> None:
    code = (
        "import sys, hybridnav.plots.trajectory; "
        "sys.exit(any(m.split('.')[0] == 'matplotlib' for m in sys.modules))"
    )
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0
