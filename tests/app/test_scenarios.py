"""The §3.2 scenarios end to end at CI size: checkpoints, replanning, metrics, the trained EKM."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest

from hybridnav.app.build import build_experiment, build_world
from hybridnav.app.navigation import run
from hybridnav.errors import HybridNavError
from hybridnav.io.trajectory import read_trajectory
from hybridnav.resources import data_dir
from hybridnav.runtime.metrics import body_clearance_m
from hybridnav.world.files import load_world, resolve_world

SCENARIOS = sorted(p.stem for p in data_dir("conf").joinpath("experiment").glob("*.yaml"))
PAPER = ("plain_three_rooms", "fig7_static_obstacle", "fig8_moving_obstacle",
         "fig9_changed_environment")  # fmt: skip


def crossing_y(pose: np.ndarray, x_wall: float) -> float:
    """Where the path last crosses the vertical line x = ``x_wall`` (it must cross)."""
    crossings = np.flatnonzero(np.diff(np.sign(pose[:, 0] - x_wall)))
    assert len(crossings), f"the robot never crossed x = {x_wall}"
    return float(pose[crossings[-1], 1])


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_every_scenario_builds_with_the_paper_architecture(compose_cfg, scenario: str) -> None:
    cfg = compose_cfg("run", f"experiment={scenario}", "reacher=classic")
    assert cfg.planner.name == "cells"
    assert cfg.avoider.name == "braitenberg"
    assert cfg.fusion.beta == 0.7
    exp = build_experiment(cfg)
    assert exp.world.name.startswith("three_rooms")


@pytest.mark.parametrize("scenario", PAPER)
def test_scenarios_with_the_classic_reacher_reach_the_goal(compose_cfg, scenario: str) -> None:
    out = run(compose_cfg("run", f"experiment={scenario}", "reacher=classic", "horizon_ms=61440"))
    assert out.outcome == "reached"
    metrics = json.loads(out.metrics.read_text())
    assert metrics["checkpoints_reached"] >= 3
    assert metrics["path_ratio"] >= 0.99  # never shorter than the shortest collision-free path


@pytest.mark.parametrize(("navigation", "max_path_ratio"), [("paper", 1.5), ("defaults", 2.0)])
@pytest.mark.parametrize("scenario", PAPER)
def test_scenarios_with_a_trained_ekm_reach_the_goal_through_the_doorways(
    compose_cfg, ci_model: Path, scenario: str, navigation: str, max_path_ratio: float
) -> None:
    # the CI-sized map arcs wide: with the defaults its approach and exit checkpoints at each
    # doorway cost it more turning than the full-size map (Fig. 7: 1.68 against 1.40)
    paper = ["navigation=paper"] if navigation == "paper" else []
    cfg = compose_cfg(
        "run", f"experiment={scenario}", f"model={ci_model}", "horizon_ms=61440", *paper
    )
    out = run(cfg)
    record = read_trajectory(out.trajectory)
    metrics = json.loads(out.metrics.read_text())
    assert out.outcome == "reached", metrics
    world = build_world(cfg)
    pose = record.events.pose
    # stopped: commanded to stop once the goal is sensed within 5 mm (with noise), it coasts on
    assert np.linalg.norm(pose[-1, :2] - world.goal_m) < 0.01
    west = world.doorway("west")
    assert abs(crossing_y(pose, 0.5) - west.center_m[1]) < west.width_m / 2
    east = world.doorway("upper" if scenario == "fig9_changed_environment" else "lower")
    assert abs(crossing_y(pose, 1.0) - east.center_m[1]) < east.width_m / 2
    assert metrics["path_ratio"] < max_path_ratio
    assert metrics["min_clearance_m"] >= 0.0


def test_fig9_replans_when_the_doorway_closes_and_the_new_plan_avoids_it(
    compose_cfg, ci_model: Path
) -> None:
    out = run(compose_cfg("run", "experiment=fig9_changed_environment", f"model={ci_model}"))
    record = read_trajectory(out.trajectory)
    first, *later = record.plans
    assert first.reason == "start"
    # in and out of each doorway (planner.doorway_approach_m)
    np.testing.assert_allclose(first.checkpoints_m[:3], [[0.44, 0.35], [0.56, 0.35], [0.94, 0.13]])
    (change,) = [p for p in later if p.reason == "world_change"]
    assert change.t_ms == 8192
    lower = load_world(resolve_world("three_rooms_changing")).doorway("lower")
    near_lower = np.abs(change.checkpoints_m[:, 1] - lower.center_m[1]) < lower.width_m
    assert not np.any(near_lower & (np.abs(change.checkpoints_m[:, 0] - 1.0) < 0.05))
    # the target reacher took the new checkpoint at its next tick: the plan index switched
    ev = record.events
    switched = ev.t_ms[np.flatnonzero(ev.plan_index == 1)[0]]
    assert switched == 8192


def test_metrics_are_stored_with_the_trajectory_and_agree_with_it(compose_cfg) -> None:
    out = run(compose_cfg("run", "experiment=fig7_static_obstacle", "reacher=classic"))
    doc = json.loads(out.metrics.read_text())
    assert doc["schema"] == "hybridnav.run_metrics"
    assert doc["provenance"]["seed"] == 0
    with h5py.File(out.trajectory) as f:
        stored = dict(f["metrics"].attrs)
        assert stored["outcome"] == doc["outcome"] == f.attrs["outcome"]
        assert stored["contacts"] == doc["contacts"] == f.attrs["contacts"]
        assert stored["path_length_m"] == pytest.approx(f.attrs["path_length_m"])
    record = read_trajectory(out.trajectory)
    steps = np.linalg.norm(np.diff(record.events.pose[:, :2], axis=0), axis=1)
    assert doc["path_length_m"] == pytest.approx(steps.sum(), rel=1e-9)
    assert doc["time_to_goal_s"] == pytest.approx(record.events.t_ms[-1] / 1000)
    assert 1.0 < doc["shortest_path_m"] < doc["path_length_m"]
    assert doc["contacts"] == int(np.sum(np.diff(record.events.contact.astype(int)) == 1)) + int(
        record.events.contact[0]
    )


def test_body_clearance_sees_static_moving_and_changed_solids() -> None:
    world = load_world(resolve_world("three_rooms_moving_obstacle"))
    rover = world.moving_obstacles[0]
    at = rover.path.position_m(1000.0)
    # a robot touching the rover at t = 1 s, then the same point at t = 0 (rover elsewhere)
    xy = np.array([at + np.array([0.05, 0.0]), at + np.array([0.05, 0.0])])
    gaps = body_clearance_m(world, np.array([1000, 0]), xy, 0.025)
    assert gaps[0] == pytest.approx(0.0, abs=1e-9)
    assert gaps[1] > 0.0
    changing = load_world(resolve_world("three_rooms_changing"))
    in_door = np.array([[1.0 - 0.04, 0.13]] * 2)
    before, after = body_clearance_m(changing, np.array([0, 8192]), in_door, 0.025)
    assert before > 0.02
    assert after == pytest.approx(0.04 - 0.005 - 0.025)
    assert not changing.at(8192).doorway("lower").is_open


def test_unreachable_goal_is_an_outcome_with_the_robot_stopped(
    compose_cfg, sealed_world: Path
) -> None:
    out = run(compose_cfg("run", f"world={sealed_world}", "reacher=classic"))
    assert out.outcome == "unreachable"
    record = read_trajectory(out.trajectory)
    assert record.attrs["outcome"] == "unreachable"
    assert len(record.plans[0].checkpoints_m) == 0
    assert np.all(record.events.c == 0.0)


def test_an_ekm_run_without_a_model_is_a_one_line_error(compose_cfg) -> None:
    with pytest.raises(HybridNavError, match="model: reacher=ekm needs a trained map"):
        run(compose_cfg("run", "experiment=fig7_static_obstacle"))
