"""Kinematic backend throughput on three_rooms: simulated seconds per wall second, one core.

The paper's loop: IR read every 128 ms (every ``advance`` returns them), a new wheel command
every 1024 ms, collision checks every substep.  Prints one JSON object per line.

    python benchmarks/bench_kinematic.py [--seconds 2000]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from hybridnav.control.avoid import NoAvoider
from hybridnav.control.classic import ClassicReacher
from hybridnav.control.fusion import WeightedFusion
from hybridnav.plan.waypoints import WaypointsPlanner
from hybridnav.robot.spec import RobotSpec
from hybridnav.runtime.scheduler import Runtime
from hybridnav.signals import WheelSpeeds
from hybridnav.sim.kinematic import KinematicBackend
from hybridnav.world.files import load_world, resolve_world


def emit(name: str, value: float, unit: str) -> None:
    print(json.dumps({"name": name, "value": round(value, 3), "unit": unit}), flush=True)


def backend_loop(engine: str, world_name: str, sim_seconds: float) -> float:
    """Random wandering: a command every 1024 ms, observations every 128 ms."""
    world = load_world(resolve_world(world_name))
    backend = KinematicBackend(engine=engine)
    rng = np.random.default_rng(0)
    backend.reset(world, RobotSpec(), world.start, rng)
    backend.advance(128, WheelSpeeds(0.0, 0.0))  # compile (or load the cache) outside the clock
    n_ticks = int(sim_seconds * 1000 / 128)
    commands = rng.uniform(-0.16, 0.16, (n_ticks // 8 + 1, 2))
    command = WheelSpeeds(0.0, 0.0)
    start = time.perf_counter()
    for tick in range(n_ticks):
        if tick % 8 == 0:
            command = WheelSpeeds(*commands[tick // 8])
        backend.advance(128, command)
    return n_ticks * 0.128 / (time.perf_counter() - start)


def runtime_loop(world_name: str, runs: int) -> float:
    """The whole runtime (planner, reach, avoid, fusion, recorder) driving to the goal."""
    world = load_world(resolve_world(world_name))
    runtime = Runtime(
        KinematicBackend(),
        WaypointsPlanner(),
        ClassicReacher(),
        NoAvoider(),
        WeightedFusion(1.0),
        RobotSpec(),
    )
    runtime.run(world, np.random.default_rng(0), 2048)
    simulated_ms = 0
    start = time.perf_counter()
    for seed in range(runs):
        simulated_ms += runtime.run(world, np.random.default_rng(seed), 120_000).duration_ms
    return simulated_ms / 1000 / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=2000.0, help="simulated seconds")
    args = parser.parse_args()
    t0 = time.perf_counter()
    from hybridnav.sim import kernel  # noqa: F401  (numba import and cache load)

    emit("kinematic.import_and_cache_load", time.perf_counter() - t0, "s")
    for engine, world, seconds in (
        ("numba", "three_rooms", args.seconds),
        ("numba", "three_rooms_moving_obstacle", args.seconds),
        ("numpy", "three_rooms", args.seconds / 50),
    ):
        emit(f"kinematic.{world}.{engine}", backend_loop(engine, world, seconds), "x real time")
    emit("runtime.three_rooms.classic_reacher", runtime_loop("three_rooms", 50), "x real time")


if __name__ == "__main__":
    main()
