"""The path ratio's reference is the shortest way in the world at the start (issue 14), and a
run's timed changes are recorded with when they happened: in the result, ``metrics.json`` and
``trajectory.h5`` (older files still read)."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import h5py
import pytest

from hybridnav.app.navigation import run
from hybridnav.errors import HybridNavError
from hybridnav.io.metrics import RunDocument
from hybridnav.io.trajectory import SCHEMA_VERSION, read_trajectory
from hybridnav.runtime.metrics import as_applied, body_clearance_m, shortest_reference_m
from hybridnav.runtime.rules import AppliedChange
from hybridnav.world.files import load_world, resolve_world

R = 0.025  # conf/robot/khepera.yaml
DETOUR = """\
schema: hybridnav.world
schema_version: 1
name: detour
description: A wall with a doorway on the straight way, and a long way round the wall's end.
bounds_m: {{x_min: 0.0, y_min: 0.0, x_max: 1.0, y_max: 0.6}}
walls:
  - {{from_m: [0.5, 0.0], to_m: [0.5, 0.1], thickness_m: 0.01}}
  - {{from_m: [0.5, 0.22], to_m: [0.5, 0.48], thickness_m: 0.01}}
doorways:
  - {{name: near, from_m: [0.5, 0.1], to_m: [0.5, 0.22], thickness_m: 0.01, open: true}}
start: {{xy_m: [{start_x}, 0.16], heading_rad: 0.0}}
goal_m: [0.8, 0.16]
changes:
  - {{t_ms: {t_ms}, action: close, doorway: near}}
"""


def detour(tmp_path: Path, start_x: float, t_ms: int) -> Path:
    path = tmp_path / "detour.yaml"
    path.write_text(DETOUR.format(start_x=start_x, t_ms=t_ms))
    return path


def test_the_reference_is_the_shortest_way_in_the_world_at_the_start() -> None:
    """Fig. 9's world: the way through the lower doorway, open at t = 0; the way after the
    change (through the upper doorway) is reported beside it."""
    changing = load_world(resolve_world("three_rooms_changing"))
    start = shortest_reference_m(changing, R)
    assert start == shortest_reference_m(replace(changing, changes=()), R)
    final = shortest_reference_m(changing, R, final=True)
    assert final == shortest_reference_m(changing.at(8192), R)
    assert start < final


def test_a_doorway_closing_behind_the_robot_leaves_the_path_ratio_at_least_one(
    compose_cfg: Callable[..., Any], tmp_path: Path
) -> None:
    """The robot is through the doorway when it closes; measured in the final world (a long
    way round the wall) the ratio was 0.65."""
    world = detour(tmp_path, 0.2, 5120)
    out = run(compose_cfg("run", f"world={world}", "reacher=classic"))
    doc = json.loads(out.metrics.read_text())
    assert doc["outcome"] == "reached"
    assert doc["path_ratio"] >= 1.0
    assert doc["shortest_path_m"] == pytest.approx(0.6, abs=0.01)  # straight through
    assert doc["shortest_path_final_m"] > 1.5 * doc["shortest_path_m"]  # round the wall
    assert doc["world_changes"] == [
        {"t_ms": 5120, "action": "close", "target": "near", "applied_t_ms": 5120, "delay_ms": 0}
    ]


def test_a_change_that_waited_is_recorded_in_every_file(
    compose_cfg: Callable[..., Any], tmp_path: Path
) -> None:
    """The robot starts in the doorway, which is to close at 128 ms: the closing waits until
    the robot is through, and the result, metrics.json and trajectory.h5 say when."""
    out = run(compose_cfg("run", f"world={detour(tmp_path, 0.5, 128)}", "reacher=classic"))
    document = RunDocument.read(out.metrics)
    (change,) = document.metrics.changes
    assert (change.t_ms, change.action, change.target) == (128, "close", "near")
    assert change.delay_ms > 0
    record = read_trajectory(out.trajectory)
    assert record.attrs["schema_version"] == SCHEMA_VERSION == 3
    assert record.changes == document.metrics.changes
    assert json.loads(out.metrics.read_text())["world_changes"][0]["delay_ms"] == change.delay_ms
    with h5py.File(out.trajectory) as f:
        assert f["metrics"].attrs["shortest_path_final_m"] == document.metrics.shortest_path_final_m
    # the clearance sees the doorway from when it closed: the body was never in it
    world = record.world()
    assert record.world_as_run().changes[0].t_ms == change.applied_t_ms
    xy = record.events.pose[:, :2]
    applied = body_clearance_m(as_applied(world, record.changes), record.events.t_ms, xy, R)
    assert applied.min() >= 0.0
    assert document.metrics.min_clearance_m == pytest.approx(max(applied.min(), 0.0))
    as_scheduled = body_clearance_m(world, record.events.t_ms, xy, R)
    assert as_scheduled.min() < 0.0  # had it closed on time, it would have closed on the robot


def _closing_run(compose_cfg: Callable[..., Any], tmp_path: Path) -> Any:
    """``hnav run`` of the classic reacher in a world whose doorway closes at 5.12 s."""
    return run(compose_cfg("run", f"world={detour(tmp_path, 0.2, 5120)}", "reacher=classic"))


def _as_version(
    out: Any, tmp_path: Path, version: int, groups: tuple[str, ...], keys: tuple[str, ...]
) -> tuple[Path, dict[str, Any], Path]:
    """A run's trajectory.h5 and metrics.json as an older ``version`` wrote them, without the
    ``groups`` and ``keys`` it lacked: the trajectory's path, the document and its path."""
    old = tmp_path / f"v{version}.h5"
    shutil.copy(out.trajectory, old)
    with h5py.File(old, "a") as f:
        f.attrs["schema_version"] = version
        for group in groups:
            del f[group]
    doc = json.loads(out.metrics.read_text())
    doc["schema_version"] = version
    for key in keys:
        del doc[key]
    path = tmp_path / f"v{version}.json"
    path.write_text(json.dumps(doc))
    return old, doc, path


def test_version_1_files_still_read_without_the_changes(
    compose_cfg: Callable[..., Any], tmp_path: Path
) -> None:
    """Files written before the changes were recorded (every run before version 2)."""
    out = _closing_run(compose_cfg, tmp_path)
    lacked = ("shortest_path_final_m", "world_changes", "contact_surfaces", "stalls", "recoveries")
    old, doc, path = _as_version(out, tmp_path, 1, ("changes",), lacked)
    record = read_trajectory(old)
    assert record.changes == ()
    assert record.world_as_run().changes == record.world().changes  # as scheduled
    assert len(record.plans) == 2
    v1 = RunDocument.read(path)
    assert v1.metrics.shortest_path_final_m is None
    assert v1.metrics.changes == ()
    assert v1.metrics.path_ratio == doc["path_ratio"]
    assert v1.to_dict() == doc  # written back as it was read


def test_version_2_files_still_read_without_the_stalls(
    compose_cfg: Callable[..., Any], tmp_path: Path
) -> None:
    """Files written before stalls and recoveries were recorded."""
    out = _closing_run(compose_cfg, tmp_path)
    old, doc, path = _as_version(out, tmp_path, 2, ("recoveries",), ("stalls", "recoveries"))
    assert read_trajectory(old).recoveries == ()
    v2 = RunDocument.read(path)
    assert (v2.metrics.stalls, v2.metrics.recoveries) == (None, ())
    assert v2.metrics.changes == RunDocument.read(out.metrics).metrics.changes
    assert v2.to_dict() == doc  # written back as it was read


def test_a_damaged_change_record_is_one_line_naming_it(
    compose_cfg: Callable[..., Any], tmp_path: Path
) -> None:
    out = _closing_run(compose_cfg, tmp_path)
    broken = tmp_path / "broken.h5"
    shutil.copy(out.trajectory, broken)
    with h5py.File(broken, "a") as f:
        del f["changes/applied_t_ms"]
    with pytest.raises(HybridNavError, match="/changes/applied_t_ms is missing"):
        read_trajectory(broken)
    doc = json.loads(out.metrics.read_text())
    doc["world_changes"][0]["delay_ms"] = 7
    bad = tmp_path / "metrics.json"
    bad.write_text(json.dumps(doc))
    with pytest.raises(HybridNavError, match=r"world_changes\[0\]\.delay_ms"):
        RunDocument.read(bad)


def test_an_applied_change_names_its_delay() -> None:
    change = AppliedChange(8192, "close", "lower", 8704)
    assert change.delay_ms == 512
    assert change.change.t_ms == 8192
