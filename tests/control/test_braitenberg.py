"""Braitenberg Type-3C avoidance (§2.4, Eq. 9): it turns away from what it senses."""

from __future__ import annotations

import numpy as np
import pytest

from hybridnav.control.braitenberg import BraitenbergAvoider, layout_matrix
from hybridnav.errors import HybridNavError
from hybridnav.robot.spec import RobotSpec

ROBOT = RobotSpec()


def readings(**by_sensor: float) -> np.ndarray:
    """IR readings (raw, full scale 1023) with the named sensors ds0..ds7 set."""
    r = np.zeros(ROBOT.n_ir)
    for name, value in by_sensor.items():
        r[int(name[2:])] = value
    return r


def turn_rate(avoider: BraitenbergAvoider, u: np.ndarray) -> float:
    """Positive: turns left (right wheel faster)."""
    c = avoider.command(u)
    return c.right_mps - c.left_mps


def test_obstacle_front_left_turns_right_and_front_right_turns_left() -> None:
    avoider = BraitenbergAvoider()
    # ds0..ds2 look left of ahead on the Khepera, ds3..ds5 right of it
    for left_sensor, right_sensor in (("ds1", "ds4"), ("ds2", "ds3"), ("ds0", "ds5")):
        assert turn_rate(avoider, readings(**{left_sensor: 900.0})) < 0, left_sensor
        assert turn_rate(avoider, readings(**{right_sensor: 900.0})) > 0, right_sensor


def test_front_left_obstacle_reverses_the_right_wheel() -> None:
    c = BraitenbergAvoider().command(readings(ds1=1023.0, ds2=1023.0))
    assert c.right_mps < 0 < c.left_mps
    assert abs(c.right_mps) > abs(c.left_mps)  # the large negative weight dominates


def test_nothing_ahead_leaves_c_o_zero_and_weak_readings_below_threshold_ignored() -> None:
    avoider = BraitenbergAvoider(threshold=0.4)
    c = avoider.command(readings())
    assert (c.left_mps, c.right_mps) == (0.0, 0.0)
    faint = avoider.command(readings(ds2=0.39 * 1023, ds3=0.39 * 1023))
    assert (faint.left_mps, faint.right_mps) == (0.0, 0.0)


def test_command_grows_with_proximity() -> None:
    avoider = BraitenbergAvoider()
    near = -turn_rate(avoider, readings(ds1=1000.0))
    far = -turn_rate(avoider, readings(ds1=600.0))
    assert near > far > 0


def test_rear_sensors_push_forward() -> None:
    c = BraitenbergAvoider().command(readings(ds6=1023.0, ds7=1023.0))
    assert c.left_mps > 0
    assert c.right_mps > 0
    assert c.left_mps == pytest.approx(c.right_mps)


def test_layout_matrix_is_mirror_symmetric_for_the_khepera() -> None:
    z = layout_matrix(ROBOT.ir_headings_deg, ROBOT.ir_positions_m, 0.6, 0.15, 0.05)
    assert z.shape == (2, 8)
    # sensor k on the left mirrors sensor 5 - k on the right, with the wheels swapped
    np.testing.assert_allclose(z[0, :6], z[1, 5::-1])
    assert (z[1, :3] < 0).all()
    assert (z[0, :3] > 0).all()
    assert z[:, 2].min() < z[:, 1].min() < z[:, 0].min()  # straight ahead weighs most


def test_forward_bias_adds_to_both_wheels() -> None:
    c = BraitenbergAvoider(forward_bias_mps=0.05).command(readings())
    assert (c.left_mps, c.right_mps) == (0.05, 0.05)


def test_full_matrix_from_config() -> None:
    z = [[1.0] * 8, [-1.0] * 8]
    c = BraitenbergAvoider(matrix=z, threshold=0.0).command(readings(ds0=1023.0))
    assert c.left_mps == pytest.approx(1.0)
    assert c.right_mps == pytest.approx(-1.0)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"matrix": [[1.0] * 7, [1.0] * 7]}, "avoider.matrix"),
        ({"threshold": 1.0}, "avoider.threshold"),
        ({"inhibition_mps": -1.0}, "avoider.inhibition_mps"),
        ({"sensor_positions_m": [[0.0, 0.0]]}, "avoider.sensor_positions_m"),
    ],
)
def test_bad_parameters_name_their_field(kwargs: dict, field: str) -> None:
    with pytest.raises(HybridNavError, match=field):
        BraitenbergAvoider(**kwargs)
