"""Environment steps per second: the gymnasium envs one at a time, vectorised, and batched.

Random actions in [-1, 1]; an env that ends is reset (the vector envs reset themselves).
Prints one JSON object per line (``value`` in env steps per wall second, a batch of N robots
counting N steps per call):

* ``envs.reaching.single`` / ``envs.navigation.single``: one ``hybridnav/Reaching-v1`` /
  ``hybridnav/ThreeRooms-v1`` made with ``gymnasium.make``;
* ``envs.reaching.make_vec.sync`` / ``.async``: ``gymnasium.make_vec`` of two Reaching-v1;
* ``envs.batched.n<N>.step<ms>.<serial|parallel>``: :class:`BatchedReachingEnv` with N robots
  holding each action ``ms``, on one core or on all (numba's prange);
* ``envs.batched.first_call.<warm|cold>_cache.<serial|parallel>``: the first ``reset`` and
  ``step`` in a fresh process with numba's cache as it is, and empty (everything compiles);
  none of the rates above include it.

    python benchmarks/bench_envs.py [--quick] [--out results/benchmarks/bench_envs.jsonl]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from common import REPORT, emit, parse_args

import hybridnav.envs  # noqa: F401  (registers the hybridnav/ ids)
from hybridnav.envs.batched import BatchedReachingEnv

FIRST_CALL = """
import json, sys, time
import numpy as np
t0 = time.perf_counter()
from hybridnav.envs.batched import BatchedReachingEnv
env = BatchedReachingEnv(num_envs=16, parallel=sys.argv[1] == "parallel")
t1 = time.perf_counter()
env.reset(seed=0)
env.step(np.zeros((16, 2)))
print(json.dumps({"build_s": t1 - t0, "first_call_s": time.perf_counter() - t1}))
"""


def first_call(cold: bool, mode: str) -> dict[str, float]:
    """:data:`FIRST_CALL` in a fresh interpreter, with an empty numba cache if ``cold``."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache) if cold else dict(os.environ)
        done = subprocess.run(
            [sys.executable, "-c", FIRST_CALL, mode],
            env=env,
            check=True,
            capture_output=True,
            text=True,
        )
    return json.loads(done.stdout.splitlines()[-1])  # type: ignore[no-any-return]


def rate(step: Callable[[], int], seconds: float) -> float:
    """Env steps per second of ``step`` (which returns the steps it took), over ``seconds``."""
    step()  # compile or load anything lazy off the clock
    steps = 0
    start = time.perf_counter()
    while (elapsed := time.perf_counter() - start) < seconds:
        steps += step()
    return steps / elapsed


def single(env_id: str, seconds: float) -> float:
    env: Any = gym.make(env_id)
    env.reset(seed=0)
    env.action_space.seed(0)

    def step() -> int:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
        return 1

    out = rate(step, seconds)
    env.close()
    return out


def make_vec(mode: str, seconds: float) -> float:
    envs: Any = gym.make_vec("hybridnav/Reaching-v1", num_envs=2, vectorization_mode=mode)
    envs.reset(seed=0)
    envs.action_space.seed(0)

    def step() -> int:
        envs.step(envs.action_space.sample())
        return 2

    out = rate(step, seconds)
    envs.close()
    return out


def make_vec_long(mode: str, steps: int) -> tuple[float, int]:
    """``steps`` env steps of make_vec through replans and resets: the rate and the episodes."""
    envs: Any = gym.make_vec("hybridnav/ThreeRoomsChanging-v1", num_envs=2, vectorization_mode=mode)
    envs.reset(seed=0)
    envs.action_space.seed(0)
    episodes = 0
    t0 = time.perf_counter()
    for _ in range(steps // 2):
        _, _, terminated, truncated, _ = envs.step(envs.action_space.sample())
        episodes += int(np.sum(terminated | truncated))
    elapsed = time.perf_counter() - t0
    envs.close()  # an async close that hung would never get here
    return steps / elapsed, episodes


def batched(num_envs: int, step_ms: int, parallel: bool, seconds: float) -> float:
    env = BatchedReachingEnv(num_envs=num_envs, step_ms=step_ms, parallel=parallel)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1.0, 1.0, (64, num_envs, 2))
    calls = [0]

    def step() -> int:
        env.step(actions[calls[0] % 64])
        calls[0] += 1
        return num_envs

    return rate(step, seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter timings (noisier)")
    args = parse_args(parser)
    seconds = 0.5 if args.quick else 2.0
    for mode in ("serial", "parallel"):
        first_call(cold=False, mode=mode)  # fill the cache if this checkout never ran it
        warm = first_call(cold=False, mode=mode)
        emit(f"envs.batched.first_call.warm_cache.{mode}", warm["first_call_s"], "s")
        if not args.quick:
            cold = first_call(cold=True, mode=mode)
            emit(f"envs.batched.first_call.cold_cache.{mode}", cold["first_call_s"], "s")
    emit("envs.reaching.single", single("hybridnav/Reaching-v1", seconds), "steps/s")
    emit("envs.navigation.single", single("hybridnav/ThreeRooms-v1", seconds), "steps/s")
    for mode in ("sync", "async"):
        emit(f"envs.reaching.make_vec.{mode}", make_vec(mode, seconds), "steps/s", num_envs=2)
    if not args.quick:
        for mode in ("sync", "async"):
            steps_per_s, episodes = make_vec_long(mode, 100_000)
            emit(
                f"envs.navigation.make_vec.{mode}.100k_steps",
                steps_per_s,
                "steps/s",
                num_envs=2,
                steps=100_000,
                episodes=episodes,
            )
    for step_ms in (1024, 128):
        for num_envs in (16, 64, 256, 1024):
            for parallel in (False, True):
                mode = "parallel" if parallel else "serial"
                emit(
                    f"envs.batched.n{num_envs}.step{step_ms}.{mode}",
                    batched(num_envs, step_ms, parallel, seconds),
                    "steps/s",
                    num_envs=num_envs,
                    step_ms=step_ms,
                )
    print(json.dumps({"load_average": os.getloadavg()}), flush=True)
    REPORT.close()


if __name__ == "__main__":
    main()
