"""Check Hydra overrides before Hydra runs, so a typo gets one line and exit code 2.

Hydra reports a bad override over several lines with exit code 1.  We compose the config
once with the first value of each sweep (cheap: no job runs) and turn what goes wrong into
a :class:`~hybridnav.errors.HybridNavError` naming the override and the nearest valid key.

It also puts third-party ``conf/`` folders (the ``hybridnav.conf`` entry points, see
:func:`hybridnav.plugins.conf_dirs`) on Hydra's search path: :func:`use_plugin_confs`.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from hydra.core.config_search_path import ConfigSearchPath
from hydra.plugins.search_path_plugin import SearchPathPlugin

from hybridnav.control.ekm_params import COMMAND_SETTINGS
from hybridnav.errors import HybridNavError, closest
from hybridnav.plugins import conf_dirs
from hybridnav.resources import data_dir

_PASS_THROUGH = {"-m", "--multirun"}


def first_of_sweeps(args: list[str]) -> list[str] | None:
    """The overrides with each sweep cut to its first value; None when only Hydra can tell."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    if any(a.startswith("-") and a not in _PASS_THROUGH for a in args):
        return None  # --cfg, --help, --info ...: Hydra's own behaviour
    plain = [a for a in args if a not in _PASS_THROUGH]
    try:
        overrides = OverridesParser.create().parse_overrides(plain)
    except HydraException as err:
        raise HybridNavError(f"override: {str(err).splitlines()[0]}") from err
    probe = []
    for o in overrides:
        if not o.is_sweep_override():
            probe.append(str(o.input_line))
            continue
        try:
            first = next(iter(o.sweep_string_iterator()))
        except HydraException:
            continue  # glob() sweeps need the config loader: leave them to Hydra
        probe.append(f"{o.get_key_element()}={first}")
    return probe


def _keys(cfg: Any, prefix: str = "") -> list[str]:
    from omegaconf import DictConfig

    keys = []
    for key in cfg:
        full = f"{prefix}{key}"
        keys.append(full)
        value = cfg._get_node(key)
        if isinstance(value, DictConfig):
            keys.extend(_keys(value, f"{full}."))
    return keys


class PluginConfSearchPath(SearchPathPlugin):
    """Appends the plugins' ``conf/`` folders to the search path of hybridnav's configs.

    Only when the primary config folder is hybridnav's own, so other Hydra apps in the same
    process are left alone.  Appended after it: on a clash the built-in option wins.
    """

    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        """Append ``file://<package>/conf`` for each ``hybridnav.conf`` entry point."""
        ours = data_dir("conf").resolve()
        main = [e.path for e in search_path.get_path() if e.provider == "main"]
        if not any(p and Path(p.removeprefix("file://")).resolve() == ours for p in main):
            return
        for name, folder in conf_dirs().items():
            search_path.append(provider=f"hybridnav.conf:{name}", path=f"file://{folder}")


def use_plugin_confs() -> None:
    """Register :class:`PluginConfSearchPath` with Hydra (idempotent); call before composing."""
    from hydra.core.plugins import Plugins

    Plugins.instance().register(PluginConfSearchPath)


def conf_folders() -> list[tuple[str, Path]]:
    """Every ``conf/`` folder on the search path by owner: hybridnav's first, then plugins'."""
    return [("hybridnav", data_dir("conf")), *conf_dirs().items()]


def _warn_shadowed(probe: list[str]) -> None:
    """One line on stderr when a selected option exists in several conf folders."""
    folders = conf_folders()
    if len(folders) == 1:
        return
    for override in probe:
        key, _, value = override.partition("=")
        rel = f"{key.lstrip('+')}/{value}.yaml"
        holders = [name for name, folder in folders if (folder / rel).is_file()]
        if "." not in key and len(holders) > 1:
            used, *hidden = (h if h == "hybridnav" else f"plugin '{h}'" for h in holders)
            print(
                f"hnav: warning: {key.lstrip('+')}={value}: using the {rel} of {used}; "
                f"the one of {', '.join(hidden)} is hidden (rename it)",
                file=sys.stderr,
            )


_LAUNCHER_EXTRAS = {
    "ray": "ray",
    "ray_aws": "ray",
    "submitit_slurm": "slurm",
    "submitit_local": "slurm",
}


def _launcher_hint(override: str) -> str:
    """How to install a launcher that is one of hybridnav's optional extras."""
    key, _, value = override.partition("=")
    extra = _LAUNCHER_EXTRAS.get(value) if key.lstrip("+~") == "hydra/launcher" else None
    return f' (hydra/launcher={value} needs pip install "hybridnav[{extra}]")' if extra else ""


GROUPS = ("sim", "robot", "runtime", "planner", "reacher", "avoider", "fusion", "protocol")
"""The config groups (a folder of conf/ each) verbs compose."""
VERB_GROUPS = {
    "run": ("sim", "robot", "runtime", "planner", "reacher", "avoider", "fusion"),
    "plan": ("robot", "planner"),
    "train": ("sim", "robot", "runtime", "reacher", "protocol"),
    "eval": ("sim", "robot", "runtime", "protocol"),
}
"""What each Hydra verb composes: the §3.1 protocol has no planner, avoider or fusion (it
drives c = c_p), and ``hnav eval`` runs the model file's own map."""
UNUSED: dict[str, dict[str, str]] = {
    "train": {
        "reacher.init_seed": "hnav train draws each trial's initial map from seed=",
        "reacher.name": "the §3.1 protocol trains the ekm reacher (reacher=ekm or ekm_direct)",
    },
}
"""Keys a verb composes but never reads, and why: an override of one is refused."""
_PERIODS = ("runtime.reach_period_ms", "runtime.avoid_period_ms")
_WITH_MODEL = (
    "a trained map runs (and trains on) with the settings it was trained with, but for "
    "the ones hnav run drives any map with (" + ", ".join(COMMAND_SETTINGS) + ")"
)


@contextmanager
def own_hydra() -> Iterator[None]:
    """Compose with our conf/ even inside a Hydra app (or a notebook's ``initialize``).

    Hydra allows one global instance; an RL script that is itself a Hydra app already holds
    it, so it is set aside while we compose and handed back afterwards.
    """
    from hydra.core.global_hydra import GlobalHydra

    outer = GlobalHydra.instance().hydra
    GlobalHydra.instance().clear()
    try:
        yield
    finally:
        GlobalHydra.instance().hydra = outer


def _may_add(key: str) -> bool:
    """Whether ``+key=...`` can mean something: a group option, Hydra's, or a plugin's key.

    A plugin checks its own parameters (an unknown one is its one-line error); any other new
    key would be read by nothing.
    """
    top = key.split(".")[0]
    if "/" in key or top == "hydra" or top in GROUPS:
        return True
    if top == "controllers" and key.count(".") == 2:
        return True  # hnav compare's row: its controller plugin checks its own parameters
    return "." not in key and any((folder / key).is_dir() for _, folder in conf_folders())


def _compose_plain(verb: str) -> Any:
    from hydra import compose, initialize_config_dir

    with own_hydra(), initialize_config_dir(config_dir=str(data_dir("conf")), version_base="1.3"):
        return compose(verb, overrides=[])


def refuse_unused(verb: str, args: Sequence[str]) -> None:
    """Refuse an override the verb would compose (or append) and then not use, in one line.

    A key the verb does not compose at all is Hydra's error (:func:`check_overrides`); refused
    here: a group the verb does not compose (``hnav train avoider=...``, also with ``+``), a
    key of :data:`UNUSED`, a runtime rule beside the periods in ``hnav train`` and ``hnav
    eval``, and the reacher's settings beside a trained map (whose own settings apply).
    """
    assigned = [a.split("=", 1)[0] for a in args if "=" in a and not a.startswith("-")]
    keys = [a.lstrip("+~") for a in assigned]
    used = VERB_GROUPS.get(verb)
    model_key = {"run": "model", "train": "init_model"}.get(verb)
    for added in (a.lstrip("+") for a in assigned if a.startswith("+")):
        if not _may_add(added):
            slot = next((g for g in used or GROUPS if g != "robot"), "sim")
            raise HybridNavError(
                f"override +{added}: hnav {verb} reads no key {added}"
                f"{closest(added, _keys(_compose_plain(verb)))}; a new key (+{slot}.KEY=...) is "
                "only for a plugin's parameter that its conf file leaves out"
            )
    for key in keys:
        group = key.split(".")[0].split("/")[0]
        if used is not None and group in GROUPS and group not in used:
            raise HybridNavError(
                f"override {key}: hnav {verb} uses no {group} (it composes {', '.join(used)})"
            )
        why = UNUSED.get(verb, {}).get(key)
        if why is not None:
            raise HybridNavError(f"override {key}: not used by hnav {verb}: {why}")
        if verb in ("train", "eval") and key.startswith("runtime.") and key not in _PERIODS:
            raise HybridNavError(
                f"override {key}: not used by hnav {verb}: the §3.1 protocol takes the "
                "module periods from runtime: and its own rules from protocol:"
            )
        if (
            model_key in keys
            and key.startswith("reacher.")
            and key != "reacher.name"
            and not (verb == "run" and key.removeprefix("reacher.") in COMMAND_SETTINGS)
        ):
            raise HybridNavError(f"override {key}: not used with {model_key}=: {_WITH_MODEL}")


def check_overrides(verb: str, args: list[str]) -> Any:
    """Compose ``verb``'s config with ``args``; raise HybridNavError on the first bad one.

    Returns the config composed (each sweep at its first value, Hydra's own node included),
    or None when only Hydra can tell (``--cfg``, ``--help``...).
    """
    from hydra import compose, initialize_config_dir
    from hydra.errors import ConfigCompositionException, HydraException, MissingConfigException

    use_plugin_confs()
    probe = first_of_sweeps(args)
    if probe is None:
        return None
    _warn_shadowed(probe)
    refuse_unused(verb, probe)
    with initialize_config_dir(config_dir=str(data_dir("conf")), version_base="1.3"):
        try:
            return compose(verb, overrides=probe, return_hydra_config=True)
        except MissingConfigException as err:
            group = next((o for o in probe if o.split("=")[0].lstrip("+~") in str(err)), "")
            options = ", ".join(err.options or [])
            raise HybridNavError(
                f"override {group or verb}: no such config option; available: {options}"
                f"{_launcher_hint(group)}"
            ) from err
        except ConfigCompositionException as err:
            message = str(err).splitlines()[0]
            parts = message.split("'")
            if message.startswith("Could not override") and len(parts) >= 3:
                bad = parts[1]
                known = _keys(_compose_plain(verb))
                group = bad.split(".")[0]
                hint = (
                    f"; a parameter of the {group} plugin that its conf file leaves out goes in "
                    f"with +{bad}=..."
                    if group in GROUPS and "." in bad
                    else ""
                )
                raise HybridNavError(
                    f"override {bad}: no such config key{closest(bad, known)}{hint}"
                ) from err
            raise HybridNavError(f"override: {' '.join(str(err).split())}") from err
        except HydraException as err:
            raise HybridNavError(f"override: {' '.join(str(err).split())}") from err
