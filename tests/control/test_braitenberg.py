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
    c = BraitenbergAvoider(matrix=z, threshold=0.0, when_reversing="same").command(
        readings(ds0=1023.0)
    )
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


def test_reversing_the_rear_vehicle_brakes_and_swings_the_rear_away() -> None:
    """Driven backwards (when_reversing: rear_vehicle) the rear sensors act as front ones:
    an obstacle behind on the left (ds7) turns the robot left, swinging its rear right, and
    pushes it forward; the forward Z's answer stays for driving forward."""
    avoider = BraitenbergAvoider()
    rear_left, rear_right = readings(ds7=900.0), readings(ds6=900.0)
    for u, turn in ((rear_left, 1.0), (rear_right, -1.0)):
        c = avoider.command_reversing(u)
        assert (c.right_mps - c.left_mps) * turn > 0
        assert c.left_mps + c.right_mps > 0
        # forward, the same reading gives the small push of a rear sensor, no turn
        assert turn_rate(avoider, u) == 0.0
    # the rear-facing vehicle is the forward one seen from behind, wheels swapped and negated
    straight_ahead = avoider.command(readings(ds2=900.0, ds3=900.0))
    straight_behind = avoider.command_reversing(readings(ds6=900.0, ds7=900.0))
    assert straight_behind.left_mps + straight_behind.right_mps > 0
    assert straight_ahead.left_mps + straight_ahead.right_mps < 0


def test_when_reversing_same_keeps_z_and_a_given_matrix_needs_it() -> None:
    same = BraitenbergAvoider(when_reversing="same")
    u = readings(ds1=700.0, ds7=900.0)
    assert same.command_reversing(u) == same.command(u)
    z = [[0.0] * 8, [0.0] * 8]
    with pytest.raises(HybridNavError, match="when_reversing"):
        BraitenbergAvoider(matrix=z)
    BraitenbergAvoider(matrix=z, when_reversing="same")
    with pytest.raises(HybridNavError, match=r"avoider\.when_reversing: must be one of"):
        BraitenbergAvoider(when_reversing="backwards")
