"""From a composed config to objects, through the plugin registries (no ``_target_``).

A trained model is loaded here, at the application's edge, and nowhere deeper: a model
reference (a path, a run folder or a kept model's name) is resolved by :func:`model_path`, and
the reacher that runs it is built by :func:`build_reacher`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, ListConfig, open_dict

from hybridnav.app.config import models_dir, node
from hybridnav.errors import HybridNavError, reject_unknown_keys
from hybridnav.io.ekm_file import ModelFile, read_model
from hybridnav.io.models import resolve_model
from hybridnav.plugins import SLOTS, reachers
from hybridnav.robot.spec import RobotSpec
from hybridnav.runtime.rules import RuntimeSettings
from hybridnav.runtime.scheduler import Runtime
from hybridnav.signals import Pose
from hybridnav.world.files import load_world, resolve_world, with_start_goal
from hybridnav.world.model import World


def model_path(cfg: DictConfig, key: str = "model") -> Path:
    """The ``ekm.h5`` that ``cfg[key]`` names: a path, a run folder, or a kept model's name."""
    return resolve_model(cfg[key], models_dir(cfg), key)


def model_file(cfg: DictConfig, key: str = "model") -> ModelFile:
    """The model file ``cfg[key]`` names, read and checked."""
    return read_model(model_path(cfg, key))


def build_slot(cfg: DictConfig, slot: str) -> Any:
    """Build the plugin chosen for ``slot`` (``sim``, ``planner``, ``avoider``, ...)."""
    return SLOTS[slot].create(node(cfg, slot), where=slot)


def build_reacher(cfg: DictConfig) -> Any:
    """The target reacher: the trained map ``model=`` names, else the ``reacher`` plugin.

    A model runs with its own settings, through the reacher plugin's ``from_model``, but for
    the ones the plugin drives any map with (its ``command_settings``), which come from the
    ``reacher`` config; a reacher that takes no trained map refuses one.
    """
    params = node(cfg, "reacher")
    check_model_trial(cfg, "model")
    if not cfg.get("model"):
        return reachers.create(params, where="reacher")
    factory = reachers.factory(str(params.get("name")))
    if not hasattr(factory, "from_model"):
        raise HybridNavError(
            f"model: reacher={params.get('name')} runs no trained map; choose reacher=ekm "
            "to run it, or leave model= out"
        )
    model = model_file(cfg).trial_model(cfg.get("model_trial"))
    return factory.from_model(model.driven_with(command_settings(factory, params)))


def command_settings(factory: Any, params: Any) -> dict[str, Any]:
    """The reacher config's values of the settings ``factory`` drives a trained map with."""
    return {k: params[k] for k in getattr(factory, "command_settings", ()) if k in params}


def check_model_trial(cfg: DictConfig, key: str) -> None:
    """``model_trial=`` picks a trial of the model ``key`` names: without one, nothing reads it."""
    if cfg.get("model_trial") is not None and not cfg.get(key):
        raise HybridNavError(
            f"model_trial: not used without {key}= (it picks a trial of that file)"
        )


def as_run(cfg: DictConfig, key: str = "model") -> DictConfig:
    """The config as it ran, for the record: a trained map's own settings in place of the
    ``reacher`` node's (which they overrode), the model's path resolved, its trial chosen.

    ``key`` names the model (``model`` for ``hnav run``, ``init_model`` for ``hnav train``);
    without one the config is returned as it is.
    """
    if not cfg.get(key):
        return cfg
    models = model_file(cfg, key)
    trial = models.trial_index(cfg.get("model_trial"))
    record = cfg.copy()
    with open_dict(record):
        params = node(cfg, "reacher")
        driven = command_settings(reachers.factory(str(params.get("name"))), params)
        record.reacher = {
            "name": str(cfg.reacher.name),
            **replace(models.settings, **driven).as_dict(),
        }
        record[key] = str(models.path)
        record.model_trial = trial
    return record


def check_reacher_model(cfg: DictConfig) -> None:
    """A navigation run with the EKM needs a trained map, unless it is learning online."""
    reacher = cfg.get("reacher") or {}
    if reacher.get("name") == "ekm" and not cfg.get("model") and not cfg.runtime.get("learn"):
        raise HybridNavError(
            "model: reacher=ekm needs a trained map: pass model=PATH (an ekm.h5 from "
            "hnav train, or a kept model's name), or run with reacher=classic"
        )


def build_robot(cfg: DictConfig) -> RobotSpec:
    """The robot spec from ``cfg.robot``."""
    return RobotSpec.from_mapping(node(cfg, "robot"))


def build_settings(cfg: DictConfig) -> RuntimeSettings:
    """Module periods and the rules of a run from ``cfg.runtime``."""
    params = node(cfg, "runtime")
    reject_unknown_keys(params, [f.name for f in fields(RuntimeSettings)], "runtime")
    return RuntimeSettings(**params)


def build_world(cfg: DictConfig) -> World:
    """The world named (or pointed to) by ``cfg.world``, with ``start=``/``goal_m=`` if set."""
    world = load_world(resolve_world(str(cfg.world)))
    start, goal = cfg.get("start"), cfg.get("goal_m")
    return with_start_goal(
        world,
        None if start is None else _start_pose(start),
        None if goal is None else _point("goal_m", goal, 2),
    )


def _point(key: str, value: Any, *sizes: int) -> np.ndarray:
    raw = list(value) if isinstance(value, list | tuple | ListConfig) else [value]
    shape = " or ".join({2: "[x_m, y_m]", 3: "[x_m, y_m, heading_rad]"}[n] for n in sizes)
    numbers = all(isinstance(v, int | float) and not isinstance(v, bool) for v in raw)
    if len(raw) not in sizes or not numbers or not np.all(np.isfinite(raw)):
        raise HybridNavError(f"{key}: expected {shape}, got {value!r}")
    return np.asarray(raw, dtype=np.float64)


def _start_pose(value: Any) -> Pose:
    xy_heading = _point("start", value, 2, 3)
    heading = float(xy_heading[2]) if len(xy_heading) == 3 else 0.0
    return Pose(float(xy_heading[0]), float(xy_heading[1]), heading)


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
    reacher = build_reacher(cfg)
    sim = build_slot(cfg, "sim")
    settings = build_settings(cfg)
    settings.check(sim.substep_ms, world)
    runtime = Runtime(
        sim=sim,
        planner=build_slot(cfg, "planner"),
        reacher=reacher,
        avoider=build_slot(cfg, "avoider"),
        fusion=build_slot(cfg, "fusion"),
        robot=robot,
        settings=settings,
        sensed_map=build_slot(cfg, "sensed_map") if "sensed_map" in cfg else None,
        recovery=build_slot(cfg, "recovery") if "recovery" in cfg else None,
    )
    return Experiment(world=world, robot=robot, runtime=runtime)
