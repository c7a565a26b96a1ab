"""BraitenbergAvoider: obstacle avoidance by a Braitenberg Type-3C vehicle, c_o = Z u_o (Eq. 9).

By default Z is built from the sensor layout as §2.4 describes it: a forward-facing sensor on
one side links to the motor on the *opposite* side with a large negative weight and to its own
side's motor with a small positive one, so an obstacle front-left drives the right wheel
backward and turns the robot right; rear sensors link to both motors with small positive
weights.  A full ``2 x n_ir`` matrix can be given instead.

That vehicle looks forward; a robot driven backwards (the EKM's ``reversal: mirror``) meets
obstacles with its rear, and the forward Z then turns the rear *into* an obstacle beside it.
``when_reversing: rear_vehicle`` answers with the same vehicle facing backwards instead
(:func:`layout_matrix` with ``facing_back``), so the two rear sensors brake and steer as the front ones do.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hybridnav.errors import HybridNavError, check_number
from hybridnav.plugins import avoiders
from hybridnav.robot import khepera
from hybridnav.signals import FloatArray, WheelSpeeds


def frontness(heading_deg: FloatArray) -> FloatArray:
    """How squarely each sensor looks ahead: 1 straight ahead, 0.25 sideways, 0 behind.

    The floor of 0.25 keeps the side sensors (85 deg on a Khepera) able to steer the robot off
    a wall it runs along, as the Webots Khepera weights do (their side weights are about a
    third of the front ones).
    """
    c = np.cos(np.radians(heading_deg))
    return np.where(c > 0.0, 0.25 + 0.75 * c, 0.0)


def layout_matrix(
    headings_deg: Sequence[float],
    positions_m: Sequence[Sequence[float]],
    inhibition_mps: float,
    excitation_mps: float,
    rear_mps: float,
    facing_back: bool = False,
) -> FloatArray:
    """Z ``(2, n_ir)`` [m/s per unit reading] from the sensor layout (§2.4, Fig. 3).

    Row 0 drives the left wheel, row 1 the right.  A sensor's side is the sign of its
    heading, or of its lateral position for a sensor looking straight ahead.

    ``facing_back``: the same vehicle facing backwards.  Seen from the rear the sensors look
    180 deg further round and sit mirrored front to back and left to right, and the virtual
    vehicle's left wheel is the real right one, turning the other way: an obstacle behind on
    the left drives the real right wheel forward and swings the rear away from it.
    """
    if facing_back:
        turned = [((h + 360.0) % 360.0) - 180.0 for h in headings_deg]
        mirrored = [(-p[0], -p[1]) for p in positions_m]
        z = layout_matrix(turned, mirrored, inhibition_mps, excitation_mps, rear_mps)
        return -z[::-1].copy()
    headings = np.asarray(headings_deg, dtype=np.float64)
    lateral = np.array([p[1] for p in positions_m], dtype=np.float64)
    side = np.sign(np.where(np.abs(headings) > 1e-9, np.sin(np.radians(headings)), lateral))
    front = frontness(headings)
    z = np.zeros((2, len(headings)))
    is_front = front > 0.0
    left_side = is_front & (side > 0)
    right_side = is_front & (side < 0)
    # an obstacle on the left brakes (reverses) the right wheel and speeds the left one
    z[1, left_side] = -inhibition_mps * front[left_side]
    z[0, left_side] = excitation_mps * front[left_side]
    z[0, right_side] = -inhibition_mps * front[right_side]
    z[1, right_side] = excitation_mps * front[right_side]
    z[:, ~is_front] = rear_mps
    return z


WHEN_REVERSING = ("same", "rear_vehicle")


def avoidance_command(
    z: FloatArray, readings: Sequence[float], scale: float, offset: float, forward_bias_mps: float
) -> WheelSpeeds:
    """c_o = Z u_o (Eq. 9) plus an optional forward bias on both wheels.

    u_o is each reading times ``scale`` minus ``offset``, cut at 0: with ``scale = 1 / (max
    (1 - threshold))`` and ``offset = threshold / (1 - threshold)`` a sensor counts only once
    its reading passes ``threshold`` of full scale (0.4 on a 5 cm linear sensor: within 3 cm)
    and reaches 1 at contact.
    """
    left = right = forward_bias_mps
    # a scalar loop over 8 sensors beats numpy's per-call cost; this runs every 128 ms tick
    for k, reading in enumerate(readings):
        u = reading * scale - offset
        if u > 0.0:
            left += z[0, k] * u
            right += z[1, k] * u
    return WheelSpeeds(float(left), float(right))


@avoiders.register("braitenberg")
class BraitenbergAvoider:
    """Obstacle avoidance of §2.4: c_o = Z u_o over the IR readings.

    Args:
        sensor_headings_deg, sensor_positions_m, max_reading: the robot's IR layout and full
            scale (the conf file takes them from ``robot``).
        inhibition_mps: the large negative weight of a straight-ahead sensor on the opposite
            motor (scaled down for sensors looking further sideways).
        excitation_mps: the small positive weight of a front sensor on its own side's motor.
        rear_mps: the small positive weight of a rear sensor on both motors.
        threshold: fraction of full scale below which a reading is ignored (sets the
            effective range).
        forward_bias_mps: added to both wheels; 0 (the paper) lets the robot stop at the goal.
        when_reversing: ``rear_vehicle`` answers with the vehicle facing backwards while
            target reaching reverses; ``same`` (the paper) keeps Z.
        matrix: a full Z ``[[left...], [right...]]`` (one column per sensor) in place of the
            layout-built one (then ``when_reversing`` must be ``same``).
    """

    def __init__(
        self,
        sensor_headings_deg: Sequence[float] = khepera.IR_HEADINGS_DEG,
        sensor_positions_m: Sequence[Sequence[float]] = khepera.IR_POSITIONS_M,
        max_reading: float = 1023.0,
        inhibition_mps: float = 1.5,
        excitation_mps: float = 0.15,
        rear_mps: float = 0.05,
        threshold: float = 0.4,
        forward_bias_mps: float = 0.0,
        when_reversing: str = "rear_vehicle",
        matrix: Sequence[Sequence[float]] | None = None,
    ) -> None:
        n_ir = len(sensor_headings_deg)
        if len(sensor_positions_m) != n_ir:
            raise HybridNavError(
                "avoider.sensor_positions_m: needs one [x, y] per entry of sensor_headings_deg"
            )
        self.max_reading = check_number("avoider.max_reading", max_reading, gt=0)
        self.threshold = check_number("avoider.threshold", threshold, ge=0, le=0.99)
        self.forward_bias_mps = check_number("avoider.forward_bias_mps", forward_bias_mps)
        for name, value in (
            ("inhibition_mps", inhibition_mps),
            ("excitation_mps", excitation_mps),
            ("rear_mps", rear_mps),
        ):
            check_number(f"avoider.{name}", value, ge=0)
        if when_reversing not in WHEN_REVERSING:
            raise HybridNavError(
                f"avoider.when_reversing: must be one of {', '.join(WHEN_REVERSING)}, "
                f"got {when_reversing!r}"
            )
        layout = (sensor_headings_deg, sensor_positions_m, inhibition_mps, excitation_mps, rear_mps)
        if matrix is None:
            self.control_matrix = layout_matrix(*layout)
        else:
            z = np.asarray(matrix, dtype=np.float64)
            if z.shape != (2, n_ir) or not np.all(np.isfinite(z)):
                raise HybridNavError(
                    f"avoider.matrix: must be 2 rows (left, right) of {n_ir} finite numbers, "
                    f"got shape {z.shape}"
                )
            if when_reversing != "same":
                raise HybridNavError(
                    "avoider.when_reversing: a given matrix has no rear-facing twin; "
                    "set avoider.when_reversing=same"
                )
            self.control_matrix = z
        self.reversing_matrix = (
            layout_matrix(*layout, facing_back=True)
            if when_reversing == "rear_vehicle"
            else self.control_matrix
        )
        self._scale = 1.0 / (self.max_reading * (1.0 - self.threshold))
        self._offset = self.threshold / (1.0 - self.threshold)

    def command(self, u_o: FloatArray) -> WheelSpeeds:
        """c_o for the ``(n_ir,)`` raw IR readings."""
        return avoidance_command(
            self.control_matrix, u_o.tolist(), self._scale, self._offset, self.forward_bias_mps
        )

    def command_reversing(self, u_o: FloatArray) -> WheelSpeeds:
        """c_o for the readings while target reaching drives the robot backwards."""
        return avoidance_command(
            self.reversing_matrix, u_o.tolist(), self._scale, self._offset, self.forward_bias_mps
        )
