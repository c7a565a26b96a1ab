"""The ``hnav run`` config an environment is built from: conf/ composed with the env's kwargs.

An environment composes the ``run`` verb's config exactly as ``hnav run`` does, so its robot,
simulator, planner, runtime rules and world are the ones a run with the same overrides uses.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from os import PathLike
from typing import Any

from omegaconf import DictConfig, open_dict

from hybridnav.errors import HybridNavError

VERB = "run"


def _sim_overrides(sim: str | Mapping[str, Any] | None) -> tuple[list[str], dict[str, Any]]:
    """``sim`` as a group override (the conf/sim option) and the parameters set on top of it."""
    if sim is None:
        return [], {}
    if isinstance(sim, str):
        return [f"sim={sim}"], {}
    if not isinstance(sim, Mapping) or not all(isinstance(k, str) for k in sim):
        raise HybridNavError(
            f"sim: must be a conf/sim option name (kinematic, pybullet, ...) or a mapping of "
            f"sim parameters, got {sim!r}"
        )
    params = dict(sim)
    name = params.pop("name", None)
    if name is not None and not isinstance(name, str):
        raise HybridNavError(f"sim.name: must be a conf/sim option name, got {name!r}")
    return ([f"sim={name}"] if name else []), params


def compose_run_config(
    world: str | PathLike[str] | None = None,
    sim: str | Mapping[str, Any] | None = None,
    overrides: Sequence[str] = (),
) -> DictConfig:
    """The ``run`` config with Hydra-style ``overrides``, then ``world`` and ``sim`` on top.

    Args:
        world: a shipped world's name or a world file's path (wins over ``world=`` in
            ``overrides``).
        sim: a conf/sim option (``"kinematic"``, ``"pybullet"``, ``"pybullet_fast"``) or a
            mapping of sim parameters, optionally with ``name`` choosing the option first.
        overrides: what ``hnav run`` takes, e.g. ``["planner=grid", "robot.noise=false"]``.

    Raises:
        HybridNavError: a bad override or argument, naming it.
    """
    from hybridnav.app.config import compose

    if isinstance(overrides, str) or not all(isinstance(o, str) for o in overrides):
        raise HybridNavError(
            f"overrides: must be a list of Hydra overrides such as ['planner=grid'], "
            f"got {overrides!r}"
        )
    if world is not None and not isinstance(world, str | PathLike):
        raise HybridNavError(f"world: must be a world name or a path, got {world!r}")
    group, sim_params = _sim_overrides(sim)
    cfg = compose(VERB, [*overrides, *group])
    # set after composing, not as override strings: a path may hold '=' or spaces, and a value
    # keeps its type; unknown sim keys are then rejected by name when the backend is built
    with open_dict(cfg):
        if world is not None:
            cfg.world = str(world)
        for key, value in sim_params.items():
            cfg.sim[key] = value
    return cfg
