"""Recovery behaviours: what each stall gets, and how long a behaviour lasts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybridnav.control.recovery import EscalatingRecovery, NoRecovery
from hybridnav.errors import HybridNavError
from hybridnav.signals import Pose, SensoryInput, Stall


def stall(alpha_rad: float, count: int) -> Stall:
    return Stall(4096, Pose(0.0, 0.0, 0.0), SensoryInput(alpha_rad, 0.2), np.zeros(8), count)


def test_a_checkpoint_behind_is_turned_toward_first_then_backed_off_from() -> None:
    recovery = EscalatingRecovery()
    first, second, third = (recovery.recover(stall(2.5, n)) for n in range(3))
    assert (first.behaviour, second.behaviour, third.behaviour) == ("turn", "back_off", "turn")
    assert first.unfused
    assert not first.replan
    assert second.replan
    assert not second.unfused


def test_a_checkpoint_ahead_is_backed_off_from_first() -> None:
    action = EscalatingRecovery().recover(stall(0.1, 0))
    assert action.behaviour == "back_off"
    assert action.command.left_mps == action.command.right_mps < 0.0


@pytest.mark.parametrize("alpha", [1.2, -2.9])
def test_a_turn_spins_toward_the_checkpoint_by_its_angle(alpha: float) -> None:
    recovery = EscalatingRecovery(wheel_base_m=0.052, speed_mps=0.08)
    action = recovery.turn(alpha)
    rate = (action.command.right_mps - action.command.left_mps) / 0.052  # rad/s, anticlockwise
    assert math.copysign(1.0, rate) == math.copysign(1.0, alpha)
    assert action.command.left_mps == -action.command.right_mps
    assert abs(rate) * action.duration_ms / 1000.0 == pytest.approx(abs(alpha), abs=0.01)


def test_a_back_off_covers_its_distance() -> None:
    action = EscalatingRecovery(speed_mps=0.08, back_off_m=0.04).back_off()
    assert -action.command.left_mps * action.duration_ms / 1000.0 == pytest.approx(0.04)


def test_none_never_steps_in() -> None:
    assert NoRecovery().recover(stall(3.0, 5)) is None


@pytest.mark.parametrize("key", ["wheel_base_m", "speed_mps", "back_off_m"])
def test_bad_parameters_name_the_field(key: str) -> None:
    with pytest.raises(HybridNavError, match=f"recovery.{key}"):
        EscalatingRecovery(**{key: 0.0})
