"""RL library training speed: PPO and SAC from sbx (SB3 on JAX) or stable-baselines3 (PyTorch).

For each run it prints one line: the library, the algorithm, the env, the warmup [s] (the
model's construction and its first ``--warmup`` steps: JAX's jit or PyTorch's first calls,
and the hybridnav env's numba kernels), then the rate of the ``--steps`` that follow
[environment steps per second of wall time], a fingerprint of the trained policy (the hash
of its deterministic actions on fixed observations: two runs with the same ``--seed`` that
print the same fingerprint trained the same policy) and the interpreter's venv size.

The library is the first of sbx, stable_baselines3 that imports (``--library`` picks one);
with neither installed the script says so and exits 0.  Default MlpPolicy hyperparameters,
one env in a DummyVecEnv unless ``--n-envs``.  ``openfield`` is ``hybridnav/OpenField-v1``
(the ``gymnasium`` extra; v0 where v1 is not registered) with its actions rescaled to [-1, 1].

    python benchmarks/bench_rl_libraries.py [--algo ppo|sac|both] [--env pendulum|openfield]
        [--steps N] [--warmup N] [--torch-threads N] [--seed S] [--library auto|sbx|sb3]
"""

from __future__ import annotations

import argparse
import hashlib
import importlib
import os
import sys
import time
from pathlib import Path
from typing import Any

LIBRARIES = {"sbx": "sbx", "sb3": "stable_baselines3"}
DEFAULT_STEPS = {"ppo": 20_000, "sac": 5_000}
"""Measured steps by default: PPO's are cheap (an update every 2048 steps), SAC's are not."""
DEFAULT_WARMUP = {"ppo": 2048, "sac": 1000}
"""Steps off the clock by default: PPO's first rollout and update; SAC's first 900 updates."""
ENVS = {
    "pendulum": ("Pendulum-v1",),
    "openfield": ("hybridnav/OpenField-v1", "hybridnav/OpenField-v0"),
}
"""Each env's gymnasium ids, the first registered is made (OpenField-v1 acts in [-1, 1] itself,
v0 in wheel speeds [m/s]: RescaleAction makes both [-1, 1])."""


def find_library(choice: str) -> tuple[str, Any] | None:
    """The first importable library of ``choice`` (``auto``: sbx, then sb3) and its module."""
    names = list(LIBRARIES) if choice == "auto" else [choice]
    for name in names:
        try:
            return name, importlib.import_module(LIBRARIES[name])
        except ImportError:
            continue
    return None


def make_env(env: str, seed: int) -> Any:
    """One env of ``--env``, its actions in [-1, 1], seeded."""
    import gymnasium as gym
    import numpy as np
    from stable_baselines3.common.monitor import Monitor

    if env == "openfield":
        import hybridnav.envs  # noqa: F401  (registers hybridnav/...)
    env_id = next((i for i in ENVS[env] if i in gym.registry), ENVS[env][0])
    made = gym.make(env_id)
    one = np.ones(made.action_space.shape, dtype=np.float32)
    made = Monitor(gym.wrappers.RescaleAction(made, -one, one))  # Monitor: episode returns
    made.reset(seed=seed)
    made.action_space.seed(seed)
    return made


def env_factory(env: str, seed: int) -> Any:
    """A no-argument maker of :func:`make_env` (what DummyVecEnv takes)."""
    return lambda: make_env(env, seed)


def fingerprint(model: Any, env: Any, seed: int, n: int = 64) -> str:
    """The hash of the policy's deterministic actions on ``n`` fixed observations."""
    import numpy as np

    space = env.observation_space
    space.seed(seed)
    obs = np.stack([space.sample() for _ in range(n)]).astype(np.float32)
    actions, _ = model.predict(obs, deterministic=True)
    return hashlib.sha256(np.asarray(actions, dtype=np.float32).tobytes()).hexdigest()[:12]


def venv_size_mb() -> float | None:
    """The size of the interpreter's venv [MB] (``None`` outside a venv)."""
    if sys.prefix == sys.base_prefix:
        return None
    total = 0
    for root, _dirs, files in os.walk(sys.prefix):
        for name in files:
            path = Path(root, name)
            if not path.is_symlink():
                total += path.stat().st_size
    return total / 1e6


def run(lib: Any, algo: str, env_name: str, args: argparse.Namespace) -> dict[str, Any]:
    """Train ``algo`` on ``env_name``: warmup, then ``--steps`` on the clock."""
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import DummyVecEnv

    set_random_seed(args.seed)
    start = time.perf_counter()
    vec = DummyVecEnv([env_factory(env_name, args.seed + i) for i in range(args.n_envs)])
    cls = getattr(lib, algo.upper())
    model = cls("MlpPolicy", vec, seed=args.seed, verbose=0, device="cpu")
    model.learn(total_timesteps=args.warmup or DEFAULT_WARMUP[algo])
    warmup_s = time.perf_counter() - start
    done = model.num_timesteps
    steps = args.steps if args.steps is not None else DEFAULT_STEPS[algo]
    start = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    elapsed = time.perf_counter() - start
    measured = model.num_timesteps - done
    returns = [info["r"] for info in model.ep_info_buffer]
    return {
        "env_id": vec.envs[0].spec.id,
        "warmup_s": warmup_s,
        "steps": measured,
        "steps_per_s": measured / elapsed,
        "mean_return": sum(returns) / len(returns) if returns else float("nan"),
        "fingerprint": fingerprint(model, vec, args.seed),
    }


def arguments() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", choices=["ppo", "sac", "both"], default="both")
    parser.add_argument("--env", choices=[*ENVS, "both"], default="pendulum")
    parser.add_argument(
        "--steps", type=int, default=None, help="measured steps (default: PPO 20000, SAC 5000)"
    )
    parser.add_argument(
        "--warmup", type=int, default=None, help="steps off the clock (default: PPO 2048, SAC 1000)"
    )
    parser.add_argument("--n-envs", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--torch-threads", type=int, default=None, help="torch.set_num_threads (default: torch's)"
    )
    parser.add_argument("--library", choices=["auto", *LIBRARIES], default="auto")
    parser.add_argument("--no-size", action="store_true", help="skip measuring the venv's size")
    return parser


def main() -> int:
    from common import REPORT, emit, parse_args

    args = parse_args(arguments())
    found = find_library(args.library)
    if found is None:
        wanted = "sbx or stable_baselines3" if args.library == "auto" else LIBRARIES[args.library]
        print(f"bench_rl_libraries: {wanted} is not installed; nothing to measure")
        return 0
    name, lib = found
    import torch  # both libraries bring it (sbx builds on stable_baselines3)

    if args.torch_threads is not None:
        torch.set_num_threads(args.torch_threads)
    size = None if args.no_size else venv_size_mb()
    size_text = "n/a" if size is None else f"{size:.0f}MB"
    algos = ["ppo", "sac"] if args.algo == "both" else [args.algo]
    envs = list(ENVS) if args.env == "both" else [args.env]
    for env_name in envs:
        for algo in algos:
            r = run(lib, algo, env_name, args)
            emit(
                f"rl.{name}.{algo}.{env_name}",
                r["steps_per_s"],
                "steps/s",
                library=f"{name} {lib.__version__}",
                env_id=r["env_id"],
                warmup_s=round(r["warmup_s"], 2),
                steps=r["steps"],
                torch_threads=torch.get_num_threads(),
                seed=args.seed,
                fingerprint=r["fingerprint"],
                venv=size_text,
            )
    REPORT.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
