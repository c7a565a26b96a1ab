"""The RL rows: stable-baselines3's checker and VecEnvs, seeded training, saved policies.

They need the ``rl`` extra (PyTorch's CPU build and stable-baselines3), which ``make rl``
installs into ``.venv-rl`` and runs these in with ``HNAV_REQUIRE_RL=1``: there a missing
library fails the test instead of skipping it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import hybridnav.envs
from hybridnav.app.config import compose

pytestmark = pytest.mark.rl
REQUIRE = "HNAV_REQUIRE_RL"


def _sb3() -> Any:
    try:
        import stable_baselines3
    except ImportError:
        if os.environ.get(REQUIRE) == "1":
            raise
        pytest.skip('needs the rl extra: pip install "hybridnav[rl]" (make rl runs it)')
    return stable_baselines3


@pytest.mark.parametrize("env_id", sorted(hybridnav.envs.ENVS))
def test_sb3s_checker_passes_without_a_warning(env_id: str) -> None:
    _sb3()
    import gymnasium as gym
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, warn=True)
    env.close()


@pytest.mark.parametrize("vec", ["DummyVecEnv", "SubprocVecEnv"])
def test_sb3s_vec_envs_run_across_replans_and_resets(vec: str) -> None:
    _sb3()
    from stable_baselines3.common import vec_env
    from stable_baselines3.common.env_util import make_vec_env

    # the module-prefixed id: a subprocess imports hybridnav.envs, which registers the ids
    env_id = "hybridnav.envs:hybridnav/ThreeRoomsChanging-v1"
    envs = make_vec_env(env_id, n_envs=2, seed=0, vec_env_cls=getattr(vec_env, vec))
    envs.reset()
    rng = np.random.default_rng(0)
    dones = 0
    for _ in range(400):
        _, _, done, infos = envs.step(rng.uniform(-1, 1, (2, 2)).astype(np.float32))
        dones += int(done.sum())
        assert all(info["checkpoint_m"].shape == (2,) for info in infos)
    envs.close()


def _ppo(seed: int, tmp: Path) -> tuple[Any, dict[str, Any]]:
    from hybridnav.leaderboard import rl

    options = {"ppo": {"n_steps": 128, "batch_size": 64}}
    return rl.train("ppo", "hybridnav/Reaching-v1", 256, seed, tmp / f"ppo_{seed}.zip", options)


def test_training_is_seeded_and_a_saved_policy_reloads_in_a_fresh_process(tmp_path: Path) -> None:
    _sb3()
    import torch

    first, meta = _ppo(0, tmp_path)
    again, _ = _ppo(0, tmp_path / "again")
    other, _ = _ppo(1, tmp_path / "other")
    a, b, c = (m.policy.state_dict() for m in (first, again, other))
    assert all(torch.equal(a[k], b[k]) for k in a)  # same seed: the same network
    assert not all(torch.equal(a[k], c[k]) for k in a)
    assert meta["sim_hours"] == pytest.approx(256 * 1.024 / 3600)
    written = json.loads((tmp_path / "ppo_0.json").read_text())
    assert written["seed"] == 0
    assert written["git_commit"]
    obs = np.linspace(-1, 1, 12).astype(np.float32)
    here = first.predict(obs, deterministic=True)[0]
    script = (
        "import numpy as np, sys; from hybridnav.leaderboard import rl; "
        f"m, _ = rl.load(__import__('pathlib').Path({str(tmp_path / 'ppo_0.zip')!r})); "
        "print(m.predict(np.linspace(-1, 1, 12).astype(np.float32), deterministic=True)[0].tolist())"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    np.testing.assert_allclose(json.loads(out.stdout), here, rtol=1e-6)


def test_the_rl_rows_train_once_and_reuse_the_kept_policies(tmp_path: Path) -> None:
    _sb3()
    from hybridnav.leaderboard.compare import compare

    overrides = [
        "leaderboard=smoke",
        f"out_dir={tmp_path}",
        "run=[ppo_1s_10k,sac_128ms_80k,ppo_nav_200k]",
        "tasks=[reaching,scenarios]",
    ]
    compare(compose("compare", overrides))
    rows = json.loads((tmp_path / "results.json").read_text())["rows"]
    assert {(r["controller"], r["task"]) for r in rows} == {
        (c, t)
        for c in ("ppo_1s_10k", "sac_128ms_80k", "ppo_nav_200k")
        for t in ("reaching", "scenarios")
    }
    assert all(r["training_source"] == "trained here" for r in rows)
    compare(compose("compare", overrides))
    again = json.loads((tmp_path / "results.json").read_text())["rows"]
    assert all(r["training_source"].startswith("kept policy") for r in again)
    for r, s in zip(rows, again, strict=True):  # from the saved policies, the same rows
        assert (r["success"], r.get("E_mm")) == (s["success"], s.get("E_mm"))


def test_the_docs_rl_examples_run(tmp_path: Path) -> None:
    """docs/compare.md's examples that need the rl extra (the docs tests skip them elsewhere)."""
    _sb3()
    sys.path.insert(0, str(Path(__file__).parents[1] / "docs"))
    from doc_pages import ROOT, blocks

    examples = [
        b
        for b in blocks(ROOT / "docs" / "compare.md")
        if b.lang == "python" and any(d.name == "requires" for d in b.directives)
    ]
    assert examples
    for block in examples:
        done = subprocess.run(
            [sys.executable, "-c", block.text], cwd=tmp_path, capture_output=True, text=True
        )
        assert done.returncode == 0, f"{block.where}: {done.stderr[-2000:]}"
        assert "simulated hours" in done.stdout
