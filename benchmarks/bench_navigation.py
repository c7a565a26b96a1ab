"""Scenario runs on the kinematic backend: simulated seconds per wall second, one core.

Each §3.2 scenario (planner, reacher, Braitenberg avoider, fusion, recorder in memory) is run
for a few seeds after one warm-up run; the clock covers ``Runtime.run`` only (not the metrics).
Prints one JSON object per line.

    python benchmarks/bench_navigation.py [--model results/.../ekm.h5] [--seeds 10]
"""

from __future__ import annotations

import argparse

import numpy as np
from common import REPORT, emit, parse_args

from hybridnav.app.robustness import RobustnessJob, run_one, scenario_configs

SCENARIOS = (
    "plain_three_rooms",
    "fig7_static_obstacle",
    "fig8_moving_obstacle",
    "fig9_changed_environment",
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--model", help="a trained ekm.h5; default: the classic reacher")
    parser.add_argument("--seeds", type=int, default=10)
    args = parse_args(parser)
    overrides = [f"model={args.model}"] if args.model else ["reacher=classic"]
    configs = scenario_configs(SCENARIOS, overrides)
    reacher = "ekm" if args.model else "classic"
    total_sim = total_wall = 0.0
    for name, config in configs.items():
        run_one(RobustnessJob(name, config, 0, "nominal"))  # compile / load caches
        rows = [run_one(RobustnessJob(name, config, s, "nominal")) for s in range(args.seeds)]
        sim_s = sum(r["duration_s"] for r in rows)
        wall_s = sum(r["wall_s"] for r in rows)
        total_sim, total_wall = total_sim + sim_s, total_wall + wall_s
        emit(
            f"navigation.{name}.{reacher}",
            sim_s / wall_s,
            "x real time",
            median=round(float(np.median([r["realtime_factor"] for r in rows])), 1),
            reached=sum(r["outcome"] == "reached" for r in rows),
            runs=len(rows),
        )
    emit(f"navigation.all.{reacher}", total_sim / total_wall, "x real time")
    REPORT.close()


if __name__ == "__main__":
    main()
