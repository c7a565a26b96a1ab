"""Composing the verbs' configs from ``conf/``, and reading the plain values every verb shares.

:func:`compose` is the one way code outside a Hydra app gets a verb's config (the gymnasium
environment, ``hnav reproduce`` and ``hnav robustness`` composing their parts, tests): the
overrides are checked first, so a typo is one line naming it, and the plugins' ``conf/``
folders are on the search path.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from hybridnav.errors import HybridNavError
from hybridnav.io.files import folder_error, make_folder
from hybridnav.resources import data_dir


def fresh_folder(path: str | Path) -> Path:
    """Make a new, empty folder at ``path``, or at ``path-2``, ``path-3``... if it exists.

    Creating the folder is the claim (``mkdir`` fails if it exists, also across processes and
    on a shared file system), so two runs started in the same second never share one.
    """
    base = Path(path)
    make_folder(base.parent, "output folder")
    for n in range(1, 10_000):
        candidate = base if n == 1 else base.with_name(f"{base.name}-{n}")
        try:
            candidate.mkdir()
        except FileExistsError:
            continue
        except OSError as err:
            raise folder_error(candidate, "output folder", err) from err
        return candidate
    raise HybridNavError(f"{base}: 9,999 output folders of that name exist already")


CLAIMING_VERBS = ("run", "train", "eval")
"""The verbs whose run (or sweep) folder is claimed before Hydra starts (``plan`` writes none)."""


def claim_output_folder(verb: str, args: Sequence[str], composed: Any) -> list[str]:
    """``args`` with ``hydra.run.dir=`` (``hydra.sweep.dir=`` with ``-m``) set to a folder
    this invocation has just made, from the pattern in ``composed`` (the config
    :func:`~hybridnav.app.overrides.check_overrides` composed, Hydra's node included).

    Hydra would make the pattern's folder itself, and two runs started in the same second
    would share it; made here by :func:`fresh_folder`, the second gets ``...-2``.  A folder
    given on the command line, and ``--cfg``/``--help``-style flags (nothing composed), are
    left to Hydra.
    """
    from hydra.core.utils import setup_globals

    args = list(args)
    key = "hydra.sweep.dir" if "-m" in args or "--multirun" in args else "hydra.run.dir"
    if verb not in CLAIMING_VERBS or composed is None or any(a.startswith(f"{key}=") for a in args):
        return args
    setup_globals()  # Hydra's ${now:...}
    pattern = OmegaConf.select(composed, key, throw_on_resolution_failure=True)
    return [*args, f"{key}={fresh_folder(str(pattern))}"]


def compose(verb: str, overrides: Sequence[str] = ()) -> DictConfig:
    """``verb``'s config (``conf/<verb>.yaml``) with Hydra-style ``overrides``.

    Raises:
        HybridNavError: a bad override, naming it.
    """
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    from hybridnav.app.overrides import (
        check_overrides,
        own_hydra,
        refuse_unused,
        use_plugin_confs,
    )

    args = list(overrides)
    use_plugin_confs()
    with own_hydra():
        try:
            with initialize_config_dir(config_dir=str(data_dir("conf")), version_base="1.3"):
                cfg = hydra_compose(verb, overrides=args)
        except Exception as err:  # Hydra raises many types: the check names the override
            check_overrides(verb, args)
            raise HybridNavError(f"overrides: {' '.join(str(err).split())}") from err
    refuse_unused(verb, args)
    return cfg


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


def resolved_yaml(cfg: DictConfig) -> str:
    """The config as the result files record it: resolved, as YAML."""
    return OmegaConf.to_yaml(cfg, resolve=True)


def output_dir(cfg: DictConfig) -> Path:
    """The run folder (Hydra's, or the one a test or notebook set in ``paths.output_dir``)."""
    try:
        out = Path(str(cfg.paths.output_dir))
    except Exception as err:  # an unresolved ${hydra:...} outside a Hydra run
        raise HybridNavError("paths.output_dir: set it when running outside hnav") from err
    return make_folder(out, "output folder")


def models_dir(cfg: DictConfig) -> Path:
    """Where named models are kept (``paths.models_dir``; ``models`` if unset)."""
    value = OmegaConf.select(cfg, "paths.models_dir", default=None)
    return Path(str(value or "models"))


def check_seed(seed: object) -> int:
    """The config's seed, which must be a non-negative integer."""
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise HybridNavError(f"seed: must be a non-negative integer, got {seed!r}")
    return seed


def seed_generators(seed: int, n: int) -> list[np.random.Generator]:
    """``n`` independent generators from one seed: the only place a seed becomes randomness."""
    check_seed(seed)
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(n)]
