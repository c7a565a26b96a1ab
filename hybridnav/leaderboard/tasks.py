"""The leaderboard's tasks: each runs one controller's policy and measures it the same way.

- ``reaching``: the §3.1 test through :class:`~hybridnav.envs.reaching.ReachingEnv`, on the
  protocol's own test targets (trial k's 50 targets of the seed, as ``hnav eval`` tests).
- ``scenarios``: the paper's worlds (the plain rooms, Figs. 7-9) through
  :class:`~hybridnav.envs.navigation.NavigationEnv`, several seeds each.
- ``suite``: worlds of a generated floor-plan suite (:mod:`hybridnav.world.floorplans`).

Every episode becomes one record (a plain dict, one line of ``runs.jsonl``); :func:`summarise`
pools a controller's records of a task into its table row.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hybridnav.leaderboard.controllers import Controller

SUCCESS_TOLERANCE_M = 0.005
"""A reaching target counts as reached if the robot comes to rest within this (the paper's 5 mm)."""
SCENARIO_WORLDS = (
    "three_rooms",
    "three_rooms_static_obstacle",
    "three_rooms_moving_obstacle",
    "three_rooms_changing",
)


@dataclass(frozen=True, slots=True)
class TaskSpec:
    """One task of the leaderboard.

    Attributes:
        name: ``reaching``, ``scenarios`` or ``suite``.
        episodes: reaching: the protocol trials whose test targets are used; navigation: the
            seeds each world runs with.
        targets: reaching: targets per trial (the protocol's 50).
        worlds: navigation: world names (``scenarios``) or the suite's name (``suite``).
        first: ``suite``: the first of the suite's worlds.
        count: ``suite``: how many of its worlds (0: all).
    """

    name: str
    episodes: int
    targets: int = 50
    worlds: tuple[str, ...] = ()
    first: int = 0
    count: int = 0


def run_task(task: TaskSpec, controller: Controller, seed: int) -> list[dict[str, Any]]:
    """Every episode of ``task`` driven by ``controller`` (already prepared)."""
    if task.name == "reaching":
        return _reaching(task, controller, seed)
    return _navigation(task, controller, seed)


def _reaching(task: TaskSpec, controller: Controller, seed: int) -> list[dict[str, Any]]:
    from hybridnav.envs.reaching import ReachingEnv
    from hybridnav.trials.protocol import ProtocolSettings, TrialStreams, trial_test_inputs

    protocol = ProtocolSettings(test_targets=task.targets)
    # each controller acts at its own period, and each target starts on one of its ticks: a
    # reacher's is the reach period (the env's default step), a navigating controller's the
    # avoidance period; the step cap is the protocol's 50 ticks whatever the step
    env = ReachingEnv(targets_per_episode=task.targets, step_cap=protocol.test_step_cap)
    settings = env.settings
    step_ms = controller.period_ms or (
        settings.avoid_period_ms if controller.navigates else settings.reach_period_ms
    )
    if step_ms != env.step_ms:
        env.close()
        env = ReachingEnv(
            targets_per_episode=task.targets,
            step_ms=step_ms,
            step_cap=protocol.test_step_cap * settings.reach_period_ms // step_ms,
        )
    records = []
    try:
        for trial in range(task.episodes):
            targets, _, _ = trial_test_inputs(protocol, TrialStreams.of(seed, trial))
            policy = controller.policy(env)
            policy.reset()
            started = time.perf_counter()
            obs, _ = env.reset(seed=seed * 1000 + trial, options={"targets": targets})
            while True:
                obs, _, terminated, truncated, _ = env.step(policy(obs))
                if terminated or truncated:
                    break
            out = env.outcomes()
            paths = env.path_lengths_m()
            records.append(
                {
                    "task": task.name,
                    "world": env.initial_world.name,
                    "trial": trial,
                    "final_m": out.final_m.tolist(),
                    "first_steps": out.first_steps.tolist(),
                    "ticks": out.ticks.tolist(),
                    "capped": out.capped.tolist(),
                    "legs_m": out.legs_m.tolist(),
                    "closest_m": out.closest_m.tolist(),
                    "path_m": paths.tolist(),
                    "step_ms": step_ms,
                    "wall_s": time.perf_counter() - started,
                }
            )
    finally:
        env.close()
    return records


def task_worlds(task: TaskSpec) -> list[Any]:
    """The worlds a navigation task runs in: names, or the suite's generated worlds."""
    if task.name == "suite":
        from hybridnav.world.floorplans import floor_plan, load_suite

        spec = load_suite(task.worlds[0])
        count = task.count or spec.count
        return [floor_plan(spec, i) for i in range(task.first, task.first + count)]
    return list(task.worlds)


def _navigation(task: TaskSpec, controller: Controller, seed: int) -> list[dict[str, Any]]:
    from hybridnav.envs.navigation import NavigationEnv
    from hybridnav.runtime.metrics import shortest_reference_m

    env = NavigationEnv()
    records = []
    try:
        for world in task_worlds(task):
            shortest: float | None = None
            for k in range(task.episodes):
                policy = controller.policy(env)
                policy.reset()
                started = time.perf_counter()
                obs, info = env.reset(seed=seed * 1000 + k, options={"world": world})
                if shortest is None:
                    shortest = shortest_reference_m(env.world, env.robot.radius_m)
                while True:
                    obs, _, terminated, truncated, info = env.step(policy(obs))
                    if terminated or truncated:
                        break
                records.append(
                    {
                        "task": task.name,
                        "world": env.world.name,
                        "seed": seed * 1000 + k,
                        "outcome": info["outcome"],
                        "contacts": info["contacts"],
                        "path_m": info["path_length_m"],
                        "shortest_m": shortest,
                        "time_s": info["t_ms"] / 1000.0,
                        "wall_s": time.perf_counter() - started,
                    }
                )
    finally:
        env.close()
    return records


def _mean(values: Sequence[float]) -> float:
    return float(np.mean(values)) if len(values) else math.nan


def summarise(task: str, records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """A controller's table row for ``task`` from its episode records."""
    if task == "reaching":
        return _summarise_reaching(records)
    reached = [r for r in records if r["outcome"] == "reached"]
    return {
        "runs": len(records),
        "success": _mean([r["outcome"] == "reached" for r in records]),
        "contacts": _mean([r["contacts"] for r in records]),
        "path_ratio": _mean([r["path_m"] / r["shortest_m"] for r in reached if r["shortest_m"]]),
        "time_s": _mean([r["time_s"] for r in reached]),
        "wall_s": float(sum(r["wall_s"] for r in records)),
    }


def _summarise_reaching(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    from hybridnav.trials.assessment import ReachingMetrics, TargetOutcomes
    from hybridnav.trials.protocol import DEFAULT_EPSILONS_M

    outcomes = [
        TargetOutcomes(
            final_m=np.asarray(r["final_m"]),
            closest_m=np.asarray(r["closest_m"]),
            first_steps=np.asarray(r["first_steps"], dtype=float).reshape(
                len(r["final_m"]), len(DEFAULT_EPSILONS_M)
            ),
            ticks=np.asarray(r["ticks"]),
            capped=np.asarray(r["capped"]),
            legs_m=np.asarray(r["legs_m"]),
        )
        for r in records
    ]
    m = ReachingMetrics.of(outcomes)
    final = np.concatenate([o.final_m for o in outcomes])
    legs = np.concatenate([o.legs_m for o in outcomes])
    paths = np.concatenate([np.asarray(r["path_m"]) for r in records])
    ticks = np.concatenate([o.ticks for o in outcomes])
    eps = DEFAULT_EPSILONS_M
    moved = legs > 0
    return {
        "runs": int(final.size),
        "success": float(np.mean(final < SUCCESS_TOLERANCE_M)),
        "contacts": 0.0,
        "path_ratio": float(np.mean(paths[moved] / legs[moved])),
        "time_s": float(np.mean(ticks)) * records[0]["step_ms"] / 1000.0,
        "E_mm": 1000.0 * m.mean_positioning_error_m,
        "P_5mm": m.reach_probability[eps.index(0.005)],
        "T_25mm": m.time_to_target_steps_per_m[eps.index(0.025)],
        "capped": m.capped_fraction,
        "wall_s": float(sum(r["wall_s"] for r in records)),
    }
