"""Plugin registries: built-ins register by decorator, third parties through entry points.

A config selects a plugin by ``name``; every other key of that config node is one of the
plugin's parameters (:func:`plugin_parameters`): a keyword parameter of its constructor, or a
field of the settings dataclass a plugin names as ``settings_type`` (the constructor then
takes that dataclass as ``settings``, so each default is written once, in the dataclass).
Nothing here ever imports an arbitrary callable named in a config: a name is looked up among
registered plugins and the entry points of the slot's group, and only the selected entry
point is loaded.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import inspect
from collections.abc import Callable, Mapping
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any, TypeVar

from hybridnav.errors import HybridNavError, closest

T = TypeVar("T")


class Registry:
    """Plugins of one slot (e.g. ``reacher``), found by name.

    Args:
        slot: the config key the slot lives at, used in error messages.
        group: the entry-point group third-party packages declare plugins in.
        builtin_modules: modules whose import registers the built-in plugins; imported on
            first lookup so that ``hnav --help`` never pays for them.
    """

    def __init__(self, slot: str, group: str, builtin_modules: tuple[str, ...]) -> None:
        self.slot = slot
        self.group = group
        self._builtin_modules = builtin_modules
        self._factories: dict[str, Callable[..., Any]] = {}
        self._builtins_loaded = False

    def register(self, name: str) -> Callable[[T], T]:
        """Class decorator registering a built-in plugin under ``name``."""

        def decorate(factory: T) -> T:
            self._factories[name] = factory  # type: ignore[assignment]
            return factory

        return decorate

    def _load_builtins(self) -> None:
        if not self._builtins_loaded:
            self._builtins_loaded = True
            for module in self._builtin_modules:
                importlib.import_module(module)

    def _entry_points(self) -> dict[str, Any]:
        return {ep.name: ep for ep in entry_points(group=self.group)}

    def names(self) -> list[str]:
        """Every plugin name available in this slot, built-in and third-party."""
        self._load_builtins()
        return sorted(set(self._factories) | set(self._entry_points()))

    def factory(self, name: str) -> Callable[..., Any]:
        """The constructor registered as ``name``; loads only that entry point."""
        self._load_builtins()
        if name in self._factories:
            return self._factories[name]
        eps = self._entry_points()
        if name in eps:
            self._factories[name] = eps[name].load()
            return self._factories[name]
        available = ", ".join(self.names())
        raise HybridNavError(
            f"{self.slot}.name: unknown {self.slot} '{name}'{closest(name, self.names())}; "
            f"available: {available}"
        )

    def create(self, cfg: Mapping[str, Any], where: str | None = None) -> Any:
        """Build the plugin ``cfg['name']`` with the other keys of ``cfg`` as keyword arguments.

        Args:
            cfg: a plain mapping (a resolved config node) with a ``name`` key.
            where: the config path shown in errors; defaults to the slot.
        """
        where = where or self.slot
        params = dict(cfg)
        if "name" not in params:
            raise HybridNavError(f"{where}.name: missing; choose one of {', '.join(self.names())}")
        name = params.pop("name")
        factory = self.factory(str(name))
        accepted = constructor_parameters(factory)
        for key in params:
            if key not in accepted:
                raise HybridNavError(
                    f"{where}.{key}: not a parameter of {self.slot} '{name}'"
                    f"{closest(key, accepted)}; accepted: {', '.join(accepted) or 'none'}"
                )
        settings_type = getattr(factory, "settings_type", None)
        try:
            if settings_type is not None:
                own = {f.name for f in dataclasses.fields(settings_type)}
                settings = settings_type(**{k: params.pop(k) for k in list(params) if k in own})
                return factory(settings=settings, **params)
            return factory(**params)
        except (TypeError, ValueError) as err:
            raise HybridNavError(f"{where}: {err}") from err


def plugin_parameters(factory: Callable[..., Any]) -> dict[str, Any]:
    """A plugin's config keys besides ``name``, each with its default (``inspect.Parameter.empty``
    where it has none): the constructor's keyword parameters, with ``settings`` replaced by the
    fields of the plugin's ``settings_type`` dataclass when it names one."""
    found: dict[str, Any] = {}
    settings_type = getattr(factory, "settings_type", None)
    for p in inspect.signature(factory).parameters.values():
        if p.kind not in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) or p.name == "self":
            continue
        if p.name == "settings" and settings_type is not None:
            for f in dataclasses.fields(settings_type):
                if f.init:
                    found[f.name] = f.default if f.default is not dataclasses.MISSING else p.empty
            continue
        found[p.name] = p.default
    return found


def constructor_parameters(factory: Callable[..., Any]) -> list[str]:
    """The keys a plugin's config takes besides ``name`` (see :func:`plugin_parameters`)."""
    return list(plugin_parameters(factory))


sims = Registry("sim", "hybridnav.sims", ("hybridnav.sim.kinematic", "hybridnav.sim.bullet"))
planners = Registry(
    "planner",
    "hybridnav.planners",
    (
        "hybridnav.plan.waypoints",
        "hybridnav.plan.cells",
        "hybridnav.plan.grid",
        "hybridnav.plan.direct",
    ),
)
reachers = Registry(
    "reacher", "hybridnav.reachers", ("hybridnav.control.classic", "hybridnav.control.ekm")
)
avoiders = Registry(
    "avoider", "hybridnav.avoiders", ("hybridnav.control.avoid", "hybridnav.control.braitenberg")
)
fusions = Registry("fusion", "hybridnav.fusions", ("hybridnav.control.fusion",))
sensed_maps = Registry("sensed_map", "hybridnav.sensed_maps", ("hybridnav.plan.sensed",))
recoveries = Registry("recovery", "hybridnav.recoveries", ("hybridnav.control.recovery",))

SLOTS: dict[str, Registry] = {
    r.slot: r for r in (sims, planners, reachers, avoiders, fusions, sensed_maps, recoveries)
}

CONF_GROUP = "hybridnav.conf"
"""Entry-point group naming packages whose ``conf/`` folder joins the config search path."""


def conf_dirs() -> dict[str, Path]:
    """The ``conf/`` folders of third-party packages, by entry-point name, in search order.

    A package declares ``example = "hnav_example_plugin"`` in the ``hybridnav.conf`` group;
    its ``conf/`` folder (``conf/planner/NAME.yaml`` ...) is searched after hybridnav's own,
    entry points in name order.  Only metadata and the package's location are read: the
    package is not imported (a dotted name imports its parents).  An entry point whose
    package or ``conf/`` folder is missing is left out.
    """
    found: dict[str, Path] = {}
    for ep in sorted(entry_points(group=CONF_GROUP), key=lambda e: e.name):
        try:
            spec = importlib.util.find_spec(ep.module)
        except (ImportError, ValueError):
            continue
        for location in (spec and spec.submodule_search_locations) or ():
            folder = Path(location) / "conf"
            if folder.is_dir():
                found.setdefault(ep.name, folder)
    return found
