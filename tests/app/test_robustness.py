"""Randomised scenario worlds and the robustness table."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hybridnav.app.robustness import markdown_table, perturb_world, summarise, sweep_jobs
from hybridnav.errors import HybridNavError
from hybridnav.world.files import load_world, resolve_world
from hybridnav.world.geometry import clearance, solid_geometry


def world(name: str):
    return load_world(resolve_world(name))


def test_perturbed_obstacles_move_and_resize_within_bounds_and_stay_passable() -> None:
    base = world("three_rooms_static_obstacle")
    (crate,) = base.obstacles
    walls = solid_geometry(replace(base, obstacles=()))
    seen = []
    for seed in range(30):
        (moved,) = perturb_world(base, np.random.default_rng(seed), 0.025).obstacles
        shift = moved.center_m - crate.center_m
        assert np.all(np.abs(shift) <= 0.03 + 1e-12)
        assert 0.02 <= moved.radius_m <= 0.04
        gap = clearance(moved.center_m.reshape(1, 2), walls)[0] - moved.radius_m
        assert gap > 2.2 * 0.025  # the robot still fits between it and every wall
        seen.append(moved.radius_m)
    assert np.std(seen) > 0.003


def test_perturbed_moving_obstacle_and_change_time() -> None:
    moving = world("three_rooms_moving_obstacle")
    (m,) = perturb_world(moving, np.random.default_rng(1), 0.025).moving_obstacles
    ratio = m.path.angular_speed_rad_s / moving.moving_obstacles[0].path.angular_speed_rad_s
    assert 0.7 <= ratio <= 1.3
    assert 0.0 <= m.path.phase_rad < 2 * np.pi
    changing = world("three_rooms_changing")
    times = {
        perturb_world(changing, np.random.default_rng(s), 0.025).changes[0].t_ms for s in range(20)
    }
    assert len(times) > 2
    assert all(t % 1024 == 0 and 6144 <= t <= 10240 for t in times)


def test_same_seed_same_variant() -> None:
    base = world("three_rooms_static_obstacle")
    a = perturb_world(base, np.random.default_rng(4), 0.025).obstacles[0]
    b = perturb_world(base, np.random.default_rng(4), 0.025).obstacles[0]
    np.testing.assert_array_equal(a.center_m, b.center_m)
    assert a.radius_m == b.radius_m


def test_summary_counts_and_means() -> None:
    rows = [
        {"scenario": "s", "variant": "nominal", "outcome": "reached", "contacts": 0,
         "path_ratio": 1.1, "min_clearance_m": 0.01, "time_to_goal_s": 20.0, "replans": 0,
         "reversing_s": 0.0, "contacts_reversing": 0, "stalls": 0, "recoveries": 0},
        {"scenario": "s", "variant": "nominal", "outcome": "reached", "contacts": 2,
         "path_ratio": 1.3, "min_clearance_m": 0.0, "time_to_goal_s": 30.0, "replans": 1,
         "reversing_s": 1.5, "contacts_reversing": 1, "stalls": 1, "recoveries": 1},
        {"scenario": "s", "variant": "nominal", "outcome": "timeout", "contacts": 1,
         "path_ratio": None, "min_clearance_m": 0.0, "time_to_goal_s": None, "replans": 3,
         "reversing_s": 4.5, "contacts_reversing": 1, "stalls": 5, "recoveries": 4},
    ]  # fmt: skip
    (row,) = summarise(rows)
    assert row.runs == 3
    assert row.success_rate == pytest.approx(2 / 3)
    assert row.mean_contacts == pytest.approx(1.0)
    assert row.runs_with_contact == 2
    assert row.mean_path_ratio == pytest.approx(1.2)
    assert row.mean_time_to_goal_s == pytest.approx(25.0)
    assert row.outcomes == {"reached": 2, "timeout": 1}
    assert (row.mean_reversing_s, row.contacts_reversing) == (pytest.approx(2.0), 2)
    assert "66.7 % (timeout 1)" in markdown_table([row])
    assert "| 2.0 s, 2 |" in markdown_table([row])
    assert (row.mean_stalls, row.runs_with_stall, row.mean_recoveries) == (2.0, 2, 5 / 3)
    assert row.worlds == 1
    assert "| 2.00 (2), 1.67 |" in markdown_table([row])


def test_unknown_variant_is_an_error() -> None:
    with pytest.raises(HybridNavError, match="variants: unknown variant 'wild'"):
        sweep_jobs({"s": {"world": "three_rooms"}}, 2, ["wild"])


def test_a_world_file_row_is_labelled_with_the_worlds_name(tmp_path) -> None:
    from hybridnav.app.robustness import scenario_configs

    path = resolve_world("three_rooms_u_trap")
    configs = scenario_configs([], [], worlds=[str(path)])
    assert list(configs) == ["three_rooms_u_trap"]
    assert configs["three_rooms_u_trap"]["world"] == str(path)
    with pytest.raises(HybridNavError, match="--worlds: 'three_rooms_u_trap' comes twice"):
        scenario_configs([], [], worlds=[str(path), "three_rooms_u_trap"])


def test_a_suite_runs_each_of_its_worlds_per_seed() -> None:
    from hybridnav.app.robustness import SUITE_KEY, job_world, scenario_configs

    configs = scenario_configs([], [], suites=["floorplans_ci"])
    assert SUITE_KEY in configs["floorplans"]
    jobs = sweep_jobs(configs, 2, ["nominal", "randomised"])
    assert len(jobs) == 10 * 2  # the suite is random already: nominal only
    assert {j.variant for j in jobs} == {"nominal"}
    names = {job_world(j, world("three_rooms")).name for j in jobs[:4]}
    assert names == {"floorplans-000", "floorplans-001"}


def test_an_unknown_suite_is_one_line_naming_the_shipped_ones() -> None:
    from hybridnav.app.robustness import scenario_configs

    with pytest.raises(HybridNavError, match=r"floorplan: unknown suite.*floorplans"):
        scenario_configs([], [], suites=["floorplan"])
