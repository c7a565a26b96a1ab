"""The run task end to end: a trajectory file that reaches the goal and says what made it."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from hybridnav.app.build import build_world
from hybridnav.app.config import seed_generators
from hybridnav.app.navigation import run
from hybridnav.errors import HybridNavError
from hybridnav.io.trajectory import read_trajectory
from hybridnav.runtime.events import EVENT_NAMES, EventKind
from hybridnav.world.geometry import clearance, inside_solid, solid_geometry


def test_run_reaches_the_goal_through_the_doorways(compose_cfg) -> None:
    cfg = compose_cfg("run", "world=three_rooms", "seed=3")
    path = run(cfg).trajectory
    record = read_trajectory(path)
    attrs = record.attrs
    assert attrs["schema"] == "hybridnav.trajectory"
    assert attrs["outcome"] == "reached"
    assert attrs["checkpoints_reached"] == 5  # in and out of each doorway, and the goal
    assert attrs["seed"] == 3
    assert yaml.safe_load(attrs["config_yaml"])["world"] == "three_rooms"
    assert attrs["world_name"] == "three_rooms"
    for key in ("hybridnav_version", "git_commit", "created_utc", "world_yaml"):
        assert attrs[key]
    ev = record.events
    assert len(ev) > 100
    assert set(np.unique(ev.event)) <= {int(k) for k in EventKind}
    world = build_world(cfg)
    goal = world.goal_m
    assert np.linalg.norm(ev.pose[-1, :2] - goal) < 0.01
    # it went through both doorways: it crossed x = 0.5 and x = 1.0 inside the gaps
    for x_wall, door in ((0.5, "west"), (1.0, "lower")):
        i = np.flatnonzero(np.diff(np.sign(ev.pose[:, 0] - x_wall)))[0]
        gap = world.doorway(door)
        assert abs(ev.pose[i, 1] - gap.center_m[1]) < gap.width_m / 2
    g = solid_geometry(world)
    bounds = np.array([0.0, 0.0, 1.5, 0.5])
    assert np.all(clearance(ev.pose[:, :2], g) >= 0.025 - 1e-6)
    assert not inside_solid(ev.pose[:, :2], g, bounds).any()
    assert len(record.plans) == 1
    np.testing.assert_allclose(record.plans[0].checkpoints_m[-1], goal)


def test_same_seed_gives_identical_trajectories(compose_cfg, tmp_path) -> None:
    a = read_trajectory(run(compose_cfg("run", "seed=5", "debug=smoke")).trajectory)
    b = read_trajectory(run(compose_cfg("run", "seed=5", "debug=smoke")).trajectory)
    for name in ("t_ms", "event", "pose", "wheels", "c", "ir"):
        np.testing.assert_array_equal(getattr(a.events, name), getattr(b.events, name))


def test_file_layout_is_documented_types(compose_cfg) -> None:
    import h5py

    path = run(compose_cfg("run", "debug=smoke")).trajectory
    with h5py.File(path, "r") as f:
        ev = f["events"]
        assert ev["t_ms"].dtype == np.int64
        assert ev["event"].dtype == np.uint8
        assert list(ev["event"].attrs["labels"]) == EVENT_NAMES
        assert ev["pose"].shape[1] == 3
        assert ev["ir"].shape[1] == 8
        assert ev["pose"].maxshape == (None, 3)
        assert ev["pose"].attrs["units"] == "m, m, rad"


def test_bad_seed_and_horizon_are_user_errors(compose_cfg) -> None:
    with pytest.raises(HybridNavError, match="seed: must be a non-negative integer"):
        run(compose_cfg("run", "seed=-1"))
    with pytest.raises(HybridNavError, match="horizon_ms: must be a positive integer"):
        run(compose_cfg("run", "horizon_ms=0"))


def test_seed_generators_are_independent_and_reproducible() -> None:
    a1, b1 = seed_generators(1, 2)
    a2, _ = seed_generators(1, 2)
    assert a1.random() == a2.random()
    assert a1.random() != b1.random()
