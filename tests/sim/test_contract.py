"""Every simulator option honours the SimBackend contract; broken backends are caught."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from hybridnav.app.config import node
from hybridnav.plugins import sims
from hybridnav.protocols import SimBackend
from hybridnav.resources import data_dir
from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import Observation, Pose, WheelSpeeds
from hybridnav.sim.contract import check_backend, contract_world
from hybridnav.sim.kinematic import KinematicBackend
from hybridnav.world.files import load_world, resolve_world
from hybridnav.world.model import World, WorldChange

SIM_OPTIONS = sorted(p.stem for p in (data_dir("conf") / "sim").glob("*.yaml"))
VARIANTS: dict[str, list[dict[str, Any]]] = {
    "kinematic": [{}, {"engine": "numpy"}, {"contact": "stop"}],
}
"""Extra settings each ``conf/sim`` option is also checked with (every option: as shipped)."""
CASES = [(option, variant) for option in SIM_OPTIONS for variant in VARIANTS.get(option, [{}])]
IDS = [o + "".join(f"-{v}" for v in variant.values()) for o, variant in CASES]


@pytest.fixture
def sim_factory(compose_cfg) -> Callable[[str, dict[str, Any]], Callable[[], SimBackend]]:
    """A factory of fresh backends for ``conf/sim/<option>.yaml`` with ``variant`` on top."""

    def make(option: str, variant: dict[str, Any]) -> Callable[[], SimBackend]:
        params = {**node(compose_cfg("run", f"sim={option}"), "sim"), **variant}
        if params["name"] == "pybullet":
            pytest.importorskip("pybullet")
        return lambda: sims.create(params)

    return make


@pytest.mark.parametrize(("option", "variant"), CASES, ids=IDS)
def test_backend_honours_contract(sim_factory, option: str, variant: dict[str, Any]) -> None:
    check_backend(sim_factory(option, variant))


@pytest.mark.parametrize(("option", "variant"), CASES, ids=IDS)
def test_backend_honours_contract_in_three_rooms(
    sim_factory, option: str, variant: dict[str, Any]
) -> None:
    check_backend(sim_factory(option, variant), load_world(resolve_world("three_rooms")))


@pytest.mark.parametrize(("option", "variant"), CASES, ids=IDS)
def test_factory_backend_is_a_sim_backend(
    sim_factory, option: str, variant: dict[str, Any]
) -> None:
    sim = sim_factory(option, variant)()
    assert isinstance(sim, SimBackend)
    sim.close()


def test_contract_world_start_is_clear() -> None:
    world = contract_world()
    obs = KinematicBackend().reset(world, RobotSpec(), world.start, np.random.default_rng(0))
    assert obs.pose == world.start
    assert not np.any(obs.ir > 0.0)


# -- the contract catches broken backends -----------------------------------------------------


class _Wrapper:
    """A KinematicBackend that a subclass breaks in one way."""

    def __init__(self) -> None:
        self.inner = KinematicBackend(engine="numba")
        self.substep_ms = self.inner.substep_ms

    def reset(
        self, world: World, robot: RobotSpec, start: Pose, rng: np.random.Generator
    ) -> Observation:
        return self.inner.reset(world, robot, start, rng)

    def advance(self, duration_ms: int, command: WheelSpeeds) -> Observation:
        return self.inner.advance(duration_ms, command)

    def apply(self, change: WorldChange) -> None:
        self.inner.apply(change)

    def close(self) -> None:
        self.inner.close()


class _OddSubstep(_Wrapper):
    def __init__(self) -> None:
        super().__init__()
        self.substep_ms = 7


class _WritableIr(_Wrapper):
    def reset(
        self, world: World, robot: RobotSpec, start: Pose, rng: np.random.Generator
    ) -> Observation:
        obs = super().reset(world, robot, start, rng)
        ir = obs.ir.copy()
        return Observation(obs.t_ms, obs.pose, obs.wheels, ir, obs.contact)


class _ZeroAdvanceSteps(_Wrapper):
    def advance(self, duration_ms: int, command: WheelSpeeds) -> Observation:
        return super().advance(duration_ms or self.substep_ms, command)


class _ZeroAdvanceDraws(_Wrapper):
    """advance(0) returns the same observation but takes a noise row."""

    def advance(self, duration_ms: int, command: WheelSpeeds) -> Observation:
        if duration_ms == 0:
            self.inner._noise.take()
        return super().advance(duration_ms, command)


class _AcceptsAnyDuration(_Wrapper):
    def advance(self, duration_ms: int, command: WheelSpeeds) -> Observation:
        rounded = max(duration_ms // self.substep_ms, 0) * self.substep_ms
        return super().advance(rounded, command)


class _IgnoresSeed(_Wrapper):
    def reset(
        self, world: World, robot: RobotSpec, start: Pose, rng: np.random.Generator
    ) -> Observation:
        del rng
        return super().reset(world, robot, start, np.random.default_rng(0))


class _Unseeded(_Wrapper):
    def reset(
        self, world: World, robot: RobotSpec, start: Pose, rng: np.random.Generator
    ) -> Observation:
        del rng
        return super().reset(world, robot, start, np.random.default_rng())


class _IgnoresChanges(_Wrapper):
    def apply(self, change: WorldChange) -> None:
        del change


class _CloseOnce(_Wrapper):
    closed = False

    def close(self) -> None:
        if self.closed:
            raise RuntimeError("already closed")
        self.closed = True


class _StartsElsewhere(_Wrapper):
    def reset(
        self, world: World, robot: RobotSpec, start: Pose, rng: np.random.Generator
    ) -> Observation:
        moved = Pose(start.x_m + 0.01, start.y_m, start.heading_rad)
        return super().reset(world, robot, moved, rng)


@pytest.mark.parametrize(
    ("broken", "message"),
    [
        (_OddSubstep, "substep_ms=7 must divide 128"),
        (_WritableIr, "read-only"),
        (_ZeroAdvanceSteps, "advance(0, STOP) after reset must return an equal observation"),
        (_ZeroAdvanceDraws, "advance(0, STOP) must change nothing"),
        (_AcceptsAnyDuration, "must raise HybridNavError"),
        (_IgnoresSeed, "different seeds"),
        (_Unseeded, "equal seeds"),
        (_IgnoresChanges, "closed doorway must be solid"),
        (_CloseOnce, None),
        (_StartsElsewhere, "is not the start"),
    ],
)
def test_contract_rejects_broken_backend(broken: type[_Wrapper], message: str | None) -> None:
    if message is None:
        with pytest.raises(RuntimeError, match="already closed"):
            check_backend(broken)
        return
    with pytest.raises(AssertionError, match="SimBackend contract") as err:
        check_backend(broken)
    assert message in str(err.value)
