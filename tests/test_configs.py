"""Every option of every slot in conf/ composes and builds, and matches its constructor."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from hybridnav.app.build import build_experiment, build_robot, build_settings, build_slot
from hybridnav.app.config import node
from hybridnav.errors import HybridNavError
from hybridnav.plugins import SLOTS, Registry, constructor_parameters
from hybridnav.protocols import (
    Fusion,
    ObstacleAvoider,
    Planner,
    Recovery,
    SensedMap,
    SimBackend,
    TargetReacher,
)
from hybridnav.resources import data_dir

CONF = data_dir("conf")
PROTOCOLS = {
    "sim": SimBackend,
    "planner": Planner,
    "reacher": TargetReacher,
    "avoider": ObstacleAvoider,
    "fusion": Fusion,
    "sensed_map": SensedMap,
    "recovery": Recovery,
}
OPTIONS = [(slot, p.stem) for slot in SLOTS for p in sorted((CONF / slot).glob("*.yaml"))]


def test_every_slot_has_options() -> None:
    assert set(PROTOCOLS) == set(SLOTS)
    for slot in SLOTS:
        assert any(s == slot for s, _ in OPTIONS), f"conf/{slot}/ has no option"


@pytest.mark.parametrize(("slot", "option"), OPTIONS, ids=[f"{s}={o}" for s, o in OPTIONS])
def test_every_option_builds(compose_cfg, slot: str, option: str) -> None:
    cfg = compose_cfg("run", f"{slot}={option}", "debug=smoke")
    if node(cfg, slot)["name"] == "pybullet":
        pytest.importorskip("pybullet")
    plugin = build_slot(cfg, slot)
    assert isinstance(plugin, PROTOCOLS[slot])
    getattr(plugin, "close", lambda: None)()


@pytest.mark.parametrize(("slot", "option"), OPTIONS, ids=[f"{s}={o}" for s, o in OPTIONS])
def test_yaml_keys_are_the_constructor_parameters(compose_cfg, slot: str, option: str) -> None:
    data = yaml.safe_load((CONF / slot / f"{option}.yaml").read_text())
    assert "_target_" not in data
    # an option may extend another through its defaults list: compare what composes
    composed = node(compose_cfg("run", f"{slot}={option}"), slot)
    factory = SLOTS[slot].factory(composed["name"])
    assert set(composed) - {"name"} == set(constructor_parameters(factory))


def test_no_target_anywhere_in_conf() -> None:
    for path in Path(CONF).rglob("*.yaml"):
        assert "_target_" not in path.read_text(), path


def test_robot_and_runtime_presets_build(compose_cfg) -> None:
    cfg = compose_cfg("run")
    robot = build_robot(cfg)
    assert robot.radius_m == pytest.approx(0.025)
    assert robot.n_ir == 8
    settings = build_settings(cfg)
    assert (settings.reach_period_ms, settings.avoid_period_ms) == (1024, 128)
    exp = build_experiment(cfg)
    assert exp.world.name == "three_rooms"


def test_unknown_plugin_lists_the_available_ones() -> None:
    with pytest.raises(
        HybridNavError,
        match=r"unknown reacher 'clasic' \(did you mean 'classic'\?\).*available: classic",
    ):
        SLOTS["reacher"].create({"name": "clasic"})


def test_unknown_parameter_names_the_nearest() -> None:
    with pytest.raises(
        HybridNavError, match=r"reacher.heading_gian: not a parameter.*did you mean 'heading_gain'"
    ):
        SLOTS["reacher"].create({"name": "classic", "heading_gian": 1.0})


def test_bad_parameter_value_is_a_user_error(compose_cfg) -> None:
    cfg = compose_cfg("run", "fusion.beta=1.5")
    with pytest.raises(HybridNavError, match=r"fusion.beta: must be <= 1.0"):
        build_slot(cfg, "fusion")


def test_period_not_multiple_of_substep(compose_cfg) -> None:
    cfg = compose_cfg("run", "runtime.avoid_period_ms=100")
    with pytest.raises(
        HybridNavError, match=r"runtime.avoid_period_ms=100 is not a multiple of sim.substep_ms=8"
    ):
        build_experiment(cfg)


class _FakeEntryPoint:
    def __init__(self, name: str, target: object) -> None:
        self.name = name
        self.loaded = False
        self._target = target

    def load(self) -> object:
        self.loaded = True
        return self._target


class _ThirdPartyPlanner:
    def __init__(self, spacing_m: float = 0.1) -> None:
        self.spacing_m = spacing_m

    def plan(self, world, start, goal_xy_m):
        return goal_xy_m.reshape(1, 2)


def test_third_party_plugins_load_by_name_only_when_selected(monkeypatch) -> None:
    selected = _FakeEntryPoint("rrt", _ThirdPartyPlanner)
    other = _FakeEntryPoint("other", object)
    monkeypatch.setattr(
        "hybridnav.plugins.entry_points",
        lambda group: [selected, other] if group == "hybridnav.planners" else [],
    )
    registry = Registry("planner", "hybridnav.planners", ("hybridnav.plan.waypoints",))
    assert "rrt" in registry.names()
    planner = registry.create({"name": "rrt", "spacing_m": 0.2})
    assert isinstance(planner, Planner)
    assert planner.spacing_m == 0.2
    assert selected.loaded
    assert not other.loaded


# -- each default in one place -----------------------------------------------------------------


def _plain(value: object) -> object:
    """Lists and tuples alike, so YAML sequences compare with dataclass tuples."""
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _defaults(slot: str, name: str) -> dict[str, object]:
    """The source of an option's defaults: its plugin's parameters, or the settings dataclass."""
    from dataclasses import MISSING, fields

    from hybridnav.plugins import plugin_parameters
    from hybridnav.robot.spec import RobotSpec
    from hybridnav.runtime.rules import RuntimeSettings
    from hybridnav.trials.protocol import ProtocolSettings

    plain = {"robot": RobotSpec, "runtime": RuntimeSettings, "protocol": ProtocolSettings}
    if slot in plain:
        return {
            f.name: f.default for f in fields(plain[slot]) if f.init and f.default is not MISSING
        }
    return plugin_parameters(SLOTS[slot].factory(name))


DEFAULTED = [
    (slot, p.stem)
    for slot in (*SLOTS, "robot", "runtime", "protocol")
    for p in sorted((CONF / slot).glob("*.yaml"))
]


@pytest.mark.parametrize(("slot", "option"), DEFAULTED, ids=[f"{s}={o}" for s, o in DEFAULTED])
def test_an_option_restates_only_its_source_defaults_and_a_preset_only_what_differs(
    compose_cfg, slot: str, option: str
) -> None:
    """A base option's every value is its source's default (the dataclass or the plugin's
    signature: the one place it is written); a preset (an option with a defaults list) states
    only the keys it changes."""
    data = yaml.safe_load((CONF / slot / f"{option}.yaml").read_text())
    verb = "train" if slot == "protocol" else "run"
    composed = node(compose_cfg(verb, f"{slot}={option}"), slot)
    if "defaults" in data:
        (parent,) = [d for d in data["defaults"] if d != "_self_"]
        base = node(compose_cfg(verb, f"{slot}={parent}"), slot)
        for key in set(data) - {"defaults", "name"}:
            assert _plain(composed[key]) != _plain(base[key]), f"{slot}/{option}.yaml: {key}"
        return
    defaults = _defaults(slot, str(composed.get("name", "")))
    for key, value in composed.items():
        if key == "name":
            continue
        assert key in defaults, f"{slot}/{option}.yaml: {key} has no default in its source"
        assert _plain(value) == _plain(defaults[key]), f"{slot}/{option}.yaml: {key}"


def test_the_trials_periods_are_the_runtimes_defaults(compose_cfg) -> None:
    from dataclasses import fields

    from hybridnav.runtime.rules import RuntimeSettings

    periods = node(compose_cfg("train"), "runtime")
    defaults = {f.name: f.default for f in fields(RuntimeSettings)}
    assert periods == {k: defaults[k] for k in ("reach_period_ms", "avoid_period_ms")}


@pytest.mark.parametrize("path", sorted((CONF / "experiment").glob("*.yaml")), ids=lambda p: p.stem)
def test_a_scenario_states_only_its_world_and_reacher(path: Path) -> None:
    data = yaml.safe_load(path.read_text())
    assert set(data) == {"defaults", "world"}
    assert data["defaults"] == [{"override /reacher": "ekm"}]
