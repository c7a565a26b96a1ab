"""A verb accepts only what it uses: an override it would compose and ignore is one line."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from hybridnav.app.config import compose
from hybridnav.app.overrides import VERB_GROUPS
from hybridnav.errors import HybridNavError
from hybridnav.io.ekm_file import read_model


@pytest.mark.parametrize(
    ("verb", "override", "message"),
    [
        ("train", "avoider=braitenberg", "override avoider: hnav train uses no avoider"),
        ("train", "+avoider=braitenberg", "override avoider: hnav train uses no avoider"),
        ("train", "fusion.beta=0.3", "override fusion.beta: hnav train uses no fusion"),
        ("train", "planner=grid", "override planner: hnav train uses no planner"),
        ("eval", "reacher=ekm", "override reacher: hnav eval uses no reacher"),
        ("plan", "sim=pybullet", "override sim: hnav plan uses no sim"),
        ("train", "reacher.init_seed=3", "override reacher.init_seed: not used by hnav train"),
        ("train", "+runtime.goal_tolerance_m=0.1", "override runtime.goal_tolerance_m: not used"),
        ("eval", "+runtime.learn=true", "override runtime.learn: not used by hnav eval"),
    ],
)
def test_an_unused_override_is_refused_naming_it(verb: str, override: str, message: str) -> None:
    args = [override, "model=unused.h5"] if verb == "eval" else [override]
    with pytest.raises(HybridNavError, match=f"^{message}"):
        compose(verb, args)


def test_reacher_settings_beside_a_model_are_refused() -> None:
    with pytest.raises(HybridNavError, match=r"^override reacher.gamma_d: not used with model="):
        compose("run", ["model=ekm15", "reacher.gamma_d=500"])
    compose("run", ["reacher.gamma_d=500", "reacher=ekm"])  # an untrained map takes them


def test_the_periods_are_what_training_takes_from_runtime() -> None:
    cfg = compose("train", ["runtime.avoid_period_ms=256"])
    assert dict(cfg.runtime) == {"reach_period_ms": 1024, "avoid_period_ms": 256}


def test_each_verb_composes_exactly_its_groups() -> None:
    groups = {"sim", "robot", "runtime", "planner", "reacher", "avoider", "fusion", "protocol"}
    for verb, used in VERB_GROUPS.items():
        args = ["model=unused.h5"] if verb == "eval" else []
        cfg = compose(verb, args)
        assert {g for g in groups if g in cfg} == set(used), verb


def test_a_model_file_records_what_ran(ci_model: Path) -> None:
    recorded = yaml.safe_load(read_model(ci_model).attrs["config_yaml"])
    assert not {"planner", "avoider", "fusion"} & set(recorded)
    assert set(recorded["runtime"]) == {"reach_period_ms", "avoid_period_ms"}


def test_reacher_settings_beside_an_init_model_are_refused() -> None:
    with pytest.raises(
        HybridNavError, match=r"^override reacher.eta_final: not used with init_model="
    ):
        compose("train", ["init_model=ekm15", "reacher.eta_final=0.1"])
