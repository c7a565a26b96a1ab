"""Beyond the paper: each §3.2 scenario over many seeds and randomised variants of its world.

A *nominal* run is the scenario's world as shipped with a new seed (sensor and motor noise);
a *randomised* run also perturbs the world from the same seed: the static obstacle's position
and size, the moving obstacle's phase and speed, the time the doorway closes.  Every run is
scored with :mod:`hybridnav.runtime.metrics`; the table says, per scenario and
variant, how often the robot reached the goal, how often it touched something, and how long
its path was against the shortest.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import OmegaConf

from hybridnav.app.build import build_experiment
from hybridnav.app.config import seed_generators
from hybridnav.errors import HybridNavError, check_number
from hybridnav.io.metrics import RobustnessDoc, RobustnessRow
from hybridnav.progress import counter, progress_display
from hybridnav.runtime.metrics import reversing_figures, run_metrics
from hybridnav.workers import parallel_map
from hybridnav.world.geometry import clearance, solid_geometry
from hybridnav.world.model import CircularPath, World

VARIANTS = ("nominal", "randomised")


@dataclass(frozen=True, slots=True)
class Perturbation:
    """How far a randomised variant moves things.

    Attributes:
        obstacle_shift_m: static obstacles move uniformly within +- this in x and y.
        obstacle_radius_m: a disc obstacle's radius is drawn uniformly from this range.
        moving_speed_factor: the moving obstacle's angular speed is scaled by a factor
            drawn uniformly from this range; its phase is uniform on the circle.
        change_shift_ms: timed changes move by a multiple of the reach period within +- this
            (the doorway of Fig. 9 still closes while the robot is on its way to it).
    """

    obstacle_shift_m: float = 0.03
    obstacle_radius_m: tuple[float, float] = (0.02, 0.04)
    moving_speed_factor: tuple[float, float] = (0.7, 1.3)
    change_shift_ms: int = 2048


def perturb_world(
    world: World,
    rng: np.random.Generator,
    radius_m: float,
    how: Perturbation | None = None,
    period_ms: int = 1024,
) -> World:
    """A randomised variant of ``world``; obstacles stay clear of the start, goal and walls.

    An obstacle whose new place would block the start or the goal, or leave less than a
    robot diameter beside a wall, is drawn again (up to 50 times, then left where it was).
    """
    how = how or Perturbation()
    walls_only = solid_geometry(replace(world, obstacles=()))
    obstacles = []
    for obstacle in world.obstacles:
        moved = obstacle
        for _ in range(50):
            shift = rng.uniform(-how.obstacle_shift_m, how.obstacle_shift_m, size=2)
            centre = obstacle.center_m + shift
            if obstacle.shape == "circle":
                size = float(rng.uniform(*how.obstacle_radius_m))
                candidate = replace(obstacle, center_m=centre, radius_m=size)
                gap = float(clearance(centre.reshape(1, 2), walls_only)[0]) - size
            else:
                size = float(np.max(np.linalg.norm(obstacle.polygon_m - obstacle.center_m, axis=1)))
                candidate = replace(obstacle, center_m=centre, polygon_m=obstacle.polygon_m + shift)
                gap = float(clearance(candidate.polygon_m, walls_only).min())
            ends = np.vstack([world.start.xy_m, world.goal_m])
            ends_clear = np.all(np.linalg.norm(ends - centre, axis=1) > size + 3 * radius_m)
            # the robot must still fit between the obstacle and every wall
            if ends_clear and gap > 2.2 * radius_m:
                moved = candidate
                break
        obstacles.append(moved)
    moving = []
    for m in world.moving_obstacles:
        factor = float(rng.uniform(*how.moving_speed_factor))
        path = CircularPath(
            center_m=m.path.center_m,
            radius_m=m.path.radius_m,
            angular_speed_rad_s=m.path.angular_speed_rad_s * factor,
            anticlockwise=m.path.anticlockwise,
            phase_rad=float(rng.uniform(0.0, 2.0 * math.pi)),
        )
        moving.append(replace(m, path=path))
    steps = how.change_shift_ms // period_ms
    changes = tuple(
        replace(c, t_ms=max(period_ms, c.t_ms + period_ms * int(rng.integers(-steps, steps + 1))))
        for c in world.changes
    )
    return replace(
        world,
        obstacles=tuple(obstacles),
        moving_obstacles=tuple(moving),
        changes=tuple(sorted(changes, key=lambda c: c.t_ms)),
    )


SUITE_KEY = "_suite"
"""The key under which a suite's config carries the suite's spec (its mapping)."""


@dataclass(frozen=True, slots=True)
class RobustnessJob:
    """One run of the sweep: a scenario's resolved config, a seed and a variant.

    For a world of a generated suite, ``suite`` holds the suite's spec (as its mapping) and
    ``world_index`` the world's index in it: the worker generates the world itself.
    """

    scenario: str
    config: dict[str, Any]
    seed: int
    variant: str
    suite: dict[str, Any] | None = None
    world_index: int = 0


def job_world(job: RobustnessJob, default: World) -> World:
    """The world a job runs in: its suite's generated world, else ``default`` (its config's)."""
    if job.suite is None:
        return default
    from hybridnav.world.floorplans import floor_plan, spec_from_mapping

    return floor_plan(spec_from_mapping(job.suite, f"suite {job.scenario}"), job.world_index)


def run_one(job: RobustnessJob) -> dict[str, Any]:
    """Run one job (in a worker process) and return its metrics as a flat dict."""
    cfg = OmegaConf.create(job.config)
    exp = build_experiment(cfg)
    run_rng, world_rng = seed_generators(job.seed, 2)
    world = job_world(job, exp.world)
    if job.variant == "randomised":
        period_ms = exp.runtime.settings.reach_period_ms
        world = perturb_world(world, world_rng, exp.robot.radius_m, period_ms=period_ms)
    t0 = time.perf_counter()
    try:
        result = exp.runtime.run(world, run_rng, int(cfg.horizon_ms))
    finally:
        exp.runtime.sim.close()
    wall_s = time.perf_counter() - t0
    assert result.events is not None
    ev = result.events
    metrics = run_metrics(
        result, world, exp.robot.radius_m, ev.t_ms, ev.pose[:, :2], contact=ev.contact
    )
    reversing_s, contacts_reversing = reversing_figures(ev.t_ms, ev.c, ev.contact)
    return {
        "scenario": job.scenario,
        "world": world.name,
        "variant": job.variant,
        "seed": job.seed,
        **metrics.as_dict(),
        "recoveries": len(metrics.recoveries),
        "reversing_s": reversing_s,
        "contacts_reversing": contacts_reversing,
        "wall_s": wall_s,
        "realtime_factor": result.duration_ms / 1000.0 / max(wall_s, 1e-9),
    }


def summarise(rows: Sequence[dict[str, Any]]) -> list[RobustnessRow]:
    """Per (scenario, variant): runs, success rate, contacts, path ratio, clearance, time."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault((row["scenario"], row["variant"]), []).append(row)
    table = []
    for (scenario, variant), group in groups.items():
        reached = [r for r in group if r["outcome"] == "reached"]
        ratios = [r["path_ratio"] for r in reached if r["path_ratio"] is not None]
        outcomes: dict[str, int] = {}
        for r in group:
            outcomes[r["outcome"]] = outcomes.get(r["outcome"], 0) + 1
        table.append(
            RobustnessRow(
                scenario=scenario,
                variant=variant,
                runs=len(group),
                success_rate=len(reached) / len(group),
                mean_contacts=float(np.mean([r["contacts"] for r in group])),
                runs_with_contact=sum(r["contacts"] > 0 for r in group),
                mean_path_ratio=float(np.mean(ratios)) if ratios else None,
                max_path_ratio=float(np.max(ratios)) if ratios else None,
                median_min_clearance_mm=1000
                * float(np.median([r["min_clearance_m"] for r in group])),
                mean_time_to_goal_s=(
                    float(np.mean([r["time_to_goal_s"] for r in reached])) if reached else None
                ),
                mean_replans=float(np.mean([r["replans"] for r in group])),
                outcomes=outcomes,
                mean_reversing_s=float(np.mean([r["reversing_s"] for r in group])),
                contacts_reversing=int(sum(r["contacts_reversing"] for r in group)),
                worlds=len({r.get("world", scenario) for r in group}),
                mean_stalls=float(np.mean([r["stalls"] for r in group])),
                runs_with_stall=sum(r["stalls"] > 0 for r in group),
                mean_recoveries=float(np.mean([r["recoveries"] for r in group])),
            )
        )
    return table


def percent(fraction: float) -> str:
    """A rate in per cent, whole when it is whole, else to a tenth (98.8, not a rounded 99)."""
    value = 100.0 * fraction
    return f"{value:.0f}" if abs(value - round(value)) < 1e-9 else f"{value:.1f}"


def markdown_table(table: Sequence[RobustnessRow]) -> str:
    """The summary as a Markdown table."""

    def fmt(value: float | None, spec: str) -> str:
        return "—" if value is None else format(value, spec)

    lines = [
        "| scenario | variant | runs | success | mean contacts | runs with contact "
        "| mean path ratio (max) | median min clearance | mean time to goal | replans |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    reversing = any(r.contacts_reversing is not None for r in table)
    if reversing:
        lines = [lines[0] + " reversing: time, contacts |", lines[1] + " --- |"]
    stalls = any(r.mean_stalls is not None for r in table)
    if stalls:
        lines = [lines[0] + " stalls (runs), recoveries |", lines[1] + " --- |"]
    for r in table:
        others = ", ".join(f"{k} {v}" for k, v in r.outcomes.items() if k != "reached")
        lines.append(
            f"| {r.scenario} | {r.variant} | {r.runs} "
            f"| {percent(r.success_rate)} %{' (' + others + ')' if others else ''} "
            f"| {r.mean_contacts:.2f} | {r.runs_with_contact} "
            f"| {fmt(r.mean_path_ratio, '.2f')} ({fmt(r.max_path_ratio, '.2f')}) "
            f"| {r.median_min_clearance_mm:.1f} mm "
            f"| {fmt(r.mean_time_to_goal_s, '.1f')} s | {r.mean_replans:.1f} |"
            + (
                f" {fmt(r.mean_reversing_s, '.1f')} s, {fmt(r.contacts_reversing, 'd')} |"
                if reversing
                else ""
            )
            + (
                f" {fmt(r.mean_stalls, '.2f')} ({fmt(r.runs_with_stall, 'd')}), "
                f"{fmt(r.mean_recoveries, '.2f')} |"
                if stalls
                else ""
            )
        )
    return "\n".join(lines) + "\n"


def has_variants(world: World) -> bool:
    """Whether :func:`perturb_world` has anything to change in ``world``."""
    return bool(world.obstacles or world.moving_obstacles or world.changes)


def sweep_jobs(
    configs: dict[str, dict[str, Any]], seeds: int, variants: Sequence[str]
) -> list[RobustnessJob]:
    """Every (scenario, variant, seed) job; ``configs`` maps a scenario to its resolved config.

    A world with nothing to randomise gets no ``randomised`` jobs: they would repeat the
    nominal ones.
    """
    from hybridnav.world.files import load_world, resolve_world

    for variant in variants:
        if variant not in VARIANTS:
            raise HybridNavError(
                f"variants: unknown variant {variant!r}; use {', '.join(VARIANTS)}"
            )
    jobs: list[RobustnessJob] = []
    for name, config in configs.items():
        suite = config.get(SUITE_KEY)
        if suite is not None:  # every world of a generated suite, as generated (nominal)
            run_config = {k: v for k, v in config.items() if k != SUITE_KEY}
            jobs.extend(
                RobustnessJob(name, run_config, seed, "nominal", suite, index)
                for index in range(int(suite["count"]))
                for seed in range(seeds)
            )
            continue
        world = load_world(resolve_world(str(config["world"])))
        for variant in variants:
            if variant == "randomised" and not has_variants(world):
                continue
            jobs.extend(RobustnessJob(name, config, seed, variant) for seed in range(seeds))
    return jobs


def run_sweep(
    configs: dict[str, dict[str, Any]],
    seeds: int,
    variants: Sequence[str],
    workers: int,
    out_dir: Path,
) -> list[Path]:
    """Run every job, write ``runs.jsonl``, ``robustness.json`` and ``robustness.md``."""
    from hybridnav.io.files import atomic_write_text

    check_number("seeds", seeds, gt=0, integer=True)
    jobs = sweep_jobs(configs, seeds, variants)
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    for name in configs:
        part = [j for j in jobs if j.scenario == name]
        with progress_display():
            done = parallel_map(run_one, part, workers, counter(name, len(part)))
        rows.extend(done)
        reached = sum(r["outcome"] == "reached" for r in done)
        print(f"{name}: {reached}/{len(done)} reached", flush=True)
    wall_s = time.perf_counter() - t0
    table = summarise(rows)
    simulated_s = float(sum(r["duration_s"] for r in rows))
    runs = atomic_write_text(
        out_dir / "runs.jsonl", "".join(json.dumps(r, allow_nan=False) + "\n" for r in rows)
    )
    doc = RobustnessDoc(seeds, list(variants), wall_s, simulated_s, table)
    summary = doc.write(out_dir / "robustness.json")
    report = atomic_write_text(out_dir / "robustness.md", markdown_table(table))
    print(markdown_table(table))
    print(
        f"{len(rows)} runs, {simulated_s:.0f} s simulated in {wall_s:.1f} s wall "
        f"({simulated_s / max(wall_s, 1e-9):.0f}x real time on {workers} worker(s))"
    )
    return [runs, summary, report]


def scenario_configs(
    scenarios: Sequence[str],
    overrides: Sequence[str],
    worlds: Sequence[str] = (),
    suites: Sequence[str] = (),
) -> dict[str, dict[str, Any]]:
    """Compose ``run`` for each scenario (an ``experiment`` name), each world (a name in
    worlds/ or a world file's path; rows are labelled with the world's name) and each
    generated suite (a conf/suite name or path), with the same overrides.

    Raises:
        HybridNavError: nothing to run, a world or suite file that does not validate, or two
            rows with one label.
    """
    from hybridnav.app.build import check_reacher_model
    from hybridnav.app.config import compose
    from hybridnav.world.files import load_world, resolve_world
    from hybridnav.world.floorplans import load_suite, spec_mapping

    if not (scenarios or worlds or suites):
        raise HybridNavError(
            "--scenarios: give at least one experiment name (or --worlds, or --suite)"
        )
    configs: dict[str, dict[str, Any]] = {}

    def add(label: str, words: list[str], flag: str) -> dict[str, Any]:
        if label in configs:
            raise HybridNavError(f"{flag}: {label!r} comes twice; each row needs its own name")
        composed = compose("run", [*words, *overrides, "paths.output_dir=."])
        check_reacher_model(composed)
        container = OmegaConf.to_container(composed, resolve=True)
        assert isinstance(container, dict)
        configs[label] = {str(k): v for k, v in container.items()}
        return configs[label]

    for name in scenarios:
        add(name, [f"experiment={name}"], "--scenarios")
    for name in worlds:
        path = resolve_world(name)
        add(load_world(path).name, [f"world={path}"], "--worlds")
    for name in suites:
        spec = load_suite(name)
        add(spec.name, [], "--suite")[SUITE_KEY] = spec_mapping(spec)
    return configs
