"""Kinematic backend throughput on three_rooms: simulated seconds per wall second, one core.

The paper's loop: IR read every 128 ms (every ``advance`` returns them), a new wheel command
every 1024 ms, collision checks every substep.  Prints one JSON object per line:

* ``kinematic.numba_import``: importing the compiled kernel's module (numba itself; numba
  compiles nothing until a kernel is first called);
* ``kinematic.first_step.warm_cache`` / ``.cold_cache``: the first ``reset`` and ``advance`` of
  a backend in a fresh process, with numba's cache as it is (the kernels load from it) and
  with an empty one (they compile); interpreter start-up and imports are off the clock;
* ``kinematic.<world>.<engine>``: a bare ``advance(128)`` loop, the command changing every
  1024 ms; ``runtime.three_rooms.classic_reacher``: the whole runtime to the goal.

    python benchmarks/bench_kinematic.py [--seconds 2000] [--out results/benchmarks/bench_kinematic.jsonl]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from common import REPORT, emit, parse_args

from hybridnav.control.avoid import NoAvoider
from hybridnav.control.classic import ClassicReacher
from hybridnav.control.fusion import WeightedFusion
from hybridnav.plan.waypoints import WaypointsPlanner
from hybridnav.robot.spec import RobotSpec
from hybridnav.runtime.scheduler import Runtime
from hybridnav.signals import WheelSpeeds
from hybridnav.sim.kinematic import KinematicBackend
from hybridnav.world.files import load_world, resolve_world

FIRST_STEP = """
import json, time
t0 = time.perf_counter()
from hybridnav.sim import kernel  # numba, and the kernels' definitions (compiled when called)
t1 = time.perf_counter()
import numpy as np
from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import WheelSpeeds
from hybridnav.sim.kinematic import KinematicBackend
from hybridnav.world.files import load_world, resolve_world
world = load_world(resolve_world("three_rooms"))
sim = KinematicBackend()
t2 = time.perf_counter()
sim.reset(world, RobotSpec(), world.start, np.random.default_rng(0))  # the IR kernel
sim.advance(128, WheelSpeeds(0.1, 0.1))  # the step kernel
print(json.dumps({"import_s": t1 - t0, "first_step_s": time.perf_counter() - t2}))
"""


def first_step(cold: bool) -> dict[str, float]:
    """:data:`FIRST_STEP` in a fresh interpreter, with an empty numba cache if ``cold``."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache) if cold else dict(os.environ)
        done = subprocess.run(
            [sys.executable, "-c", FIRST_STEP], env=env, check=True, capture_output=True, text=True
        )
    return json.loads(done.stdout.splitlines()[-1])  # type: ignore[no-any-return]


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
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2000.0, help="simulated seconds")
    args = parse_args(parser)
    first_step(cold=False)  # fill the cache, if this checkout has never run the kernels
    warm = first_step(cold=False)
    emit("kinematic.numba_import", warm["import_s"], "s")
    emit("kinematic.first_step.warm_cache", warm["first_step_s"], "s")
    emit("kinematic.first_step.cold_cache", first_step(cold=True)["first_step_s"], "s")
    for engine, world, seconds in (
        ("numba", "three_rooms", args.seconds),
        ("numba", "three_rooms_moving_obstacle", args.seconds),
        ("numpy", "three_rooms", args.seconds / 50),
    ):
        emit(f"kinematic.{world}.{engine}", backend_loop(engine, world, seconds), "x real time")
    emit("runtime.three_rooms.classic_reacher", runtime_loop("three_rooms", 50), "x real time")
    REPORT.close()


if __name__ == "__main__":
    main()
