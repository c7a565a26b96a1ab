"""From a composed config to objects, through the plugin registries (no ``_target_``).

Only this module and :mod:`hybridnav.app.navigation` see a ``DictConfig``; everything they
build works without Hydra.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from hybridnav.errors import HybridNavError, reject_unknown_keys
from hybridnav.io.models import resolve_model
from hybridnav.plugins import SLOTS
from hybridnav.robot.spec import RobotSpec
from hybridnav.runtime.rules import RuntimeSettings
from hybridnav.runtime.scheduler import Runtime
from hybridnav.world.files import load_world, resolve_world
from hybridnav.world.model import World


def node(cfg: DictConfig, key: str) -> dict[str, Any]:
    """The config node at ``key`` as a plain, resolved dict (one-line error if missing)."""
    if key not in cfg or cfg[key] is None:
        raise HybridNavError(f"config: {key} is missing")
    try:
        value = OmegaConf.to_container(cfg[key], resolve=True)
    except Exception as err:  # omegaconf raises several unrelated types for bad interpolations
        raise HybridNavError(f"config: {key}: {err}") from err
    if not isinstance(value, dict):
        raise HybridNavError(f"config: {key} must be a mapping, got {value!r}")
    return {str(k): v for k, v in value.items()}


def build_slot(cfg: DictConfig, slot: str) -> Any:
    """Build the plugin chosen for ``slot`` (``sim``, ``planner``, ``reacher``, ...).

    A reacher's ``model`` may be a path or the name of a kept model (``hnav train name=``).
    """
    params = node(cfg, slot)
    if slot == "reacher" and params.get("model"):
        params["model"] = str(resolve_model(params["model"], models_dir(cfg)))
    return SLOTS[slot].create(params, where=slot)


def models_dir(cfg: DictConfig) -> Path:
    """Where named models are kept (``paths.models_dir``; ``models`` if unset)."""
    value = OmegaConf.select(cfg, "paths.models_dir", default=None)
    return Path(str(value or "models"))


def build_robot(cfg: DictConfig) -> RobotSpec:
    """The robot spec from ``cfg.robot``."""
    return RobotSpec.from_mapping(node(cfg, "robot"))


def build_settings(cfg: DictConfig) -> RuntimeSettings:
    """Module periods and trial rules from ``cfg.runtime``."""
    params = node(cfg, "runtime")
    reject_unknown_keys(params, [f.name for f in fields(RuntimeSettings)], "runtime")
    return RuntimeSettings(**params)


def build_world(cfg: DictConfig) -> World:
    """The world named (or pointed to) by ``cfg.world``."""
    return load_world(resolve_world(str(cfg.world)))


def check_seed(seed: object) -> int:
    """The config's seed, which must be a non-negative integer."""
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise HybridNavError(f"seed: must be a non-negative integer, got {seed!r}")
    return seed


def seed_generators(seed: int, n: int) -> list[np.random.Generator]:
    """``n`` independent generators from one seed: the only place a seed becomes randomness."""
    check_seed(seed)
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]


@dataclass(frozen=True, slots=True, eq=False)
class Experiment:
    """Everything one run needs, built from a config."""

    world: World
    robot: RobotSpec
    runtime: Runtime


def build_experiment(cfg: DictConfig) -> Experiment:
    """World, robot and a runtime wired from every slot of ``cfg``."""
    world = build_world(cfg)
    robot = build_robot(cfg)
    sim = build_slot(cfg, "sim")
    settings = build_settings(cfg)
    settings.check(sim.substep_ms, world)
    runtime = Runtime(
        sim=sim,
        planner=build_slot(cfg, "planner"),
        reacher=build_slot(cfg, "reacher"),
        avoider=build_slot(cfg, "avoider"),
        fusion=build_slot(cfg, "fusion"),
        robot=robot,
        settings=settings,
    )
    return Experiment(world=world, robot=robot, runtime=runtime)
