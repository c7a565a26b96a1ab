"""Shared fixtures: a headless matplotlib, seeded generators, configs composed from conf/."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from hybridnav.resources import data_dir

CONF = data_dir("conf")


@pytest.fixture(autouse=True)
def _close_figures() -> Iterator[None]:
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


@pytest.fixture
def rng() -> np.random.Generator:
    """A generator with a fixed seed."""
    return np.random.default_rng(12345)


@pytest.fixture
def compose_cfg(tmp_path: Path) -> Callable[..., object]:
    """Compose a verb's config from conf/ with overrides; outputs go to ``tmp_path``."""
    from hydra import compose, initialize_config_dir

    def _compose(verb: str, *overrides: str) -> object:
        with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
            return compose(verb, overrides=[*overrides, f"paths.output_dir={tmp_path}"])

    return _compose


# A CI-sized training run: one 20k-step trial, its schedules annealed over 16k steps.
CI_TRAINING = (
    "protocol=smoke",
    "protocol.n_trials=1",
    "protocol.train_steps=20000",
    "protocol.test_interval_steps=20000",
    "protocol.test_targets=10",
    "reacher.anneal_steps=16000",
)


@pytest.fixture(scope="session")
def ci_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An indirect EKM trained at CI size with the §3.1 protocol (about 1 s), shared."""
    from hydra import compose, initialize_config_dir

    from hybridnav.app.training import train

    out = tmp_path_factory.mktemp("ci_model")
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        cfg = compose("train", overrides=[*CI_TRAINING, f"paths.output_dir={out}"])
    return train(cfg)


@pytest.fixture
def sealed_world(tmp_path: Path) -> Path:
    """The three rooms with every doorway closed: no plan can reach the goal."""
    from hybridnav.world.files import resolve_world

    text = resolve_world("three_rooms").read_text()
    text = text.replace("open: true}", "open: false}").replace("name: three_rooms\n", "")
    lines = [line for line in text.splitlines() if not line.startswith("checkpoints_m:")]
    path = tmp_path / "sealed.yaml"
    path.write_text("\n".join(lines) + "\n")
    return path
