"""Every option of every slot in conf/ composes and builds, and matches its constructor."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from hybridnav.app.build import (
    build_experiment,
    build_robot,
    build_settings,
    build_slot,
    node,
)
from hybridnav.errors import HybridNavError
from hybridnav.plugins import SLOTS, Registry, constructor_parameters
from hybridnav.protocols import Fusion, ObstacleAvoider, Planner, SimBackend, TargetReacher
from hybridnav.resources import data_dir

CONF = data_dir("conf")
PROTOCOLS = {
    "sim": SimBackend,
    "planner": Planner,
    "reacher": TargetReacher,
    "avoider": ObstacleAvoider,
    "fusion": Fusion,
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
