"""DWA local planner speed: mean time per ``DynamicWindow.command`` call [µs].

Three situations, 2000 calls each, 8 obstacle points (a wall 6 cm ahead, as the IR sensors
return it) unless said otherwise: en route (goal 0.3 m away: the coarse window search),
en route in free space, and the final approach (goal 2 cm away: the grid plus the zoom
around the best rest point).  The compiled rollouts load (or compile) before the clock.

    python benchmarks/bench_dwa.py [--calls 2000] [--out FILE]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from common import REPORT, emit, parse_args

from hybridnav.control.dwa import DynamicWindow
from hybridnav.robot.spec import RobotSpec

WALL_M = np.stack([np.full(8, 0.06), np.linspace(-0.035, 0.035, 8)], axis=1)
NONE_M = np.zeros((0, 2))
WHEELS_MPS = (0.10, 0.12)


def per_call_us(planner: DynamicWindow, goal: tuple[float, float], obstacles, calls: int) -> float:
    planner.command(goal, obstacles, WHEELS_MPS)  # loads the compiled code
    start = time.perf_counter()
    for _ in range(calls):
        planner.command(goal, obstacles, WHEELS_MPS)
    return (time.perf_counter() - start) / calls * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=2000)
    args = parse_args(parser)
    planner = DynamicWindow(RobotSpec(noise=False))
    for name, goal, obstacles in (
        ("dwa.command.en_route_8_points", (0.3, 0.1), WALL_M),
        ("dwa.command.en_route_free", (0.3, 0.1), NONE_M),
        ("dwa.command.final_approach_8_points", (0.02, 0.01), WALL_M),
    ):
        us = per_call_us(planner, goal, obstacles, args.calls)
        emit(name, us, "us", calls=args.calls, obstacle_points=len(obstacles))
    REPORT.close()


if __name__ == "__main__":
    main()
