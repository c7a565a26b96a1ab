"""RL training for the leaderboard: PPO and SAC through the envs, seeded, saved, reloadable.

The ``rl`` extra provides the library (stable-baselines3 on PyTorch's CPU build; see
docs/compare.md for the measurement behind the choice).  A policy is saved as the library's
zip and a JSON file beside it that says what made it: algorithm, env, budget in steps and in
simulated hours, seed, library version, hybridnav version and commit.  A leaderboard run with
a kept policy loads it instead of training, so its rows are reproduced without training.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from hybridnav.errors import HybridNavError

ALGORITHMS = ("ppo", "sac")
SCHEMA = "hybridnav.rl_policy"
SCHEMA_VERSION = 1


def _library() -> Any:
    try:
        import stable_baselines3
    except ModuleNotFoundError as err:
        raise HybridNavError(
            'controller rl: needs the rl extra: pip install "hybridnav[rl]" (see docs/compare.md)'
        ) from err
    return stable_baselines3


def _algorithm(name: str) -> Any:
    sb3 = _library()
    return {"ppo": sb3.PPO, "sac": sb3.SAC}[name]


def _hyperparameters(algorithm: str, options: dict[str, Any]) -> dict[str, Any]:
    """The library's defaults, except where the leaderboard's config sets a value."""
    chosen = dict(options.get(algorithm, {}) or {})
    return {k: v for k, v in chosen.items() if v is not None}


def recipe(
    algorithm: str, env_id: str, steps: int, seed: int, options: dict[str, Any]
) -> dict[str, Any]:
    """What makes a policy: a kept one is reused only if its recipe is the one asked for."""
    return {
        "algorithm": algorithm,
        "env_id": env_id,
        "budget_steps": int(steps),
        "seed": int(seed),
        "n_envs": int(options.get("n_envs", 1) or 1),
        "hyperparameters": _hyperparameters(algorithm, options),
        "env_kwargs": dict(options.get("env_kwargs") or {}),
    }


def recipe_of(meta: dict[str, Any]) -> dict[str, Any] | None:
    """The recipe a saved policy's metadata records."""
    found = meta.get("recipe")
    return dict(found) if isinstance(found, dict) else None


def policy_name(r: dict[str, Any]) -> str:
    """A file stem for the recipe: algorithm, env, budget, and a digest of the rest."""
    import hashlib

    digest = hashlib.sha256(json.dumps(r, sort_keys=True).encode()).hexdigest()[:8]
    env = str(r["env_id"]).split("/")[-1].lower()
    return f"{r['algorithm']}_{env}_{r['budget_steps']}_{digest}"


def train(
    algorithm: str,
    env_id: str,
    steps: int,
    seed: int,
    path: Path,
    options: dict[str, Any] | None = None,
) -> tuple[Any, dict[str, Any]]:
    """Train ``algorithm`` on ``env_id`` for ``steps`` env steps; save it at ``path``.

    Single-threaded and seeded: the same seed gives the same policy.

    Returns:
        The model and its metadata (also written beside it as ``path`` with ``.json``).
    """
    import torch
    from stable_baselines3.common.env_util import make_vec_env

    import hybridnav.envs  # noqa: F401  (registers the ids)
    from hybridnav.io.files import atomic_write_text, make_folder
    from hybridnav.io.provenance import provenance

    options = dict(options or {})
    torch.set_num_threads(1)  # reproducible, and the 2 cores go to the envs
    n_envs = int(options.get("n_envs", 1) or 1)
    env_kwargs = dict(options.get("env_kwargs") or {})
    envs = make_vec_env(env_id, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs)
    step_ms = int(envs.get_attr("step_ms")[0])  # the env's own step, its default or step_ms=
    cls = _algorithm(algorithm)
    model = cls(
        "MlpPolicy",
        envs,
        seed=seed,
        device="cpu",
        verbose=0,
        **_hyperparameters(algorithm, options),
    )
    started = time.perf_counter()
    label = f"{algorithm} on {env_id}"
    model.learn(total_timesteps=steps, progress_bar=False, callback=_progress(label, steps))
    wall_s = time.perf_counter() - started
    envs.close()
    make_folder(path.parent, "models folder")
    # the library writes the zip itself: write it beside, then rename into place
    tmp = path.with_name(f".{path.stem}.tmp.zip")
    model.save(tmp)
    tmp.replace(path)
    sb3 = _library()
    done = int(model.num_timesteps)  # PPO rounds the budget up to whole rollouts
    meta = {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        "algorithm": algorithm,
        "env_id": env_id,
        "steps": done,
        "recipe": recipe(algorithm, env_id, steps, seed, options),
        "step_ms": step_ms,
        "sim_hours": done * step_ms / 3.6e6,
        "train_wall_s": wall_s,
        "n_envs": n_envs,
        "library": f"stable-baselines3 {sb3.__version__}, torch {torch.__version__}",
        **provenance(json.dumps(options, sort_keys=True), seed),
    }
    atomic_write_text(
        path.with_suffix(".json"), json.dumps(meta, indent=2) + "\n", "policy metadata"
    )
    return model, meta


def _progress(label: str, steps: int) -> Any:
    """A callback reporting the steps done, a line every tenth of the budget."""
    from stable_baselines3.common.callbacks import BaseCallback

    from hybridnav.progress import report

    class Progress(BaseCallback):  # type: ignore[misc]
        def _on_training_start(self) -> None:
            self.started = time.perf_counter()
            self.next_line = 0

        def _on_step(self) -> bool:
            done = min(int(self.num_timesteps), steps)
            line = None
            if done >= self.next_line:
                self.next_line += max(steps // 10, 1)
                elapsed = time.perf_counter() - self.started
                line = f"{label}: {done:,}/{steps:,} steps ({elapsed:.0f} s)"
            report(label, done, steps, line)
            return True

    return Progress()


def load(path: Path) -> tuple[Any, dict[str, Any]]:
    """A saved policy and its metadata, with a one-line error naming a missing or bad file."""
    from hybridnav.io.files import read_json_object

    meta_path = path.with_suffix(".json")
    if not path.is_file() or not meta_path.is_file():
        raise HybridNavError(f"{path}: no saved policy there (and its .json beside it)")
    meta = read_json_object(meta_path)
    if meta.get("schema") != SCHEMA or meta.get("algorithm") not in ALGORITHMS:
        raise HybridNavError(f"{meta_path}: schema: not a hybridnav RL policy's metadata")
    try:
        model = _algorithm(str(meta["algorithm"])).load(path, device="cpu")
    except (OSError, ValueError, KeyError) as err:
        raise HybridNavError(f"{path}: cannot load the policy: {err}") from err
    return model, meta


class RlPolicy:
    """A trained model as an obs -> action policy (deterministic actions)."""

    def __init__(self, model: Any) -> None:
        self.model = model

    def reset(self) -> None:
        """The MLP policies keep no state between steps."""

    def __call__(self, observation: Any) -> Any:
        action, _ = self.model.predict(np.asarray(observation, np.float32), deterministic=True)
        return np.asarray(action, dtype=np.float32)
