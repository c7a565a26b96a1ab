"""The paper's robot: a Khepera (K-Team), with the sensor layout of the Webots Khepera model."""

from __future__ import annotations

BODY_RADIUS_M = 0.025
"""The paper's figure (§3.1); the Webots body is 28.5 mm."""
WHEEL_BASE_M = 0.052
WHEEL_RADIUS_M = 0.0075
MAX_WHEEL_SPEED_MPS = 0.16
"""c*: the largest move in one 1.024 s target-reaching step is then about 0.16 m (§3.1)."""

IR_POSITIONS_M = (
    (0.012, 0.0245),
    (0.021, 0.0185),
    (0.027, 0.0075),
    (0.027, -0.0075),
    (0.021, -0.0185),
    (0.012, -0.0245),
    (-0.026, -0.009),
    (-0.026, 0.009),
)
"""Sensor positions ds0..ds7 in the body frame (x forward, y left) [m], from Webots."""
IR_HEADINGS_DEG = (85.0, 45.0, 0.0, 0.0, -45.0, -85.0, 180.0, 180.0)
"""Sensor axis directions ds0..ds7 in the body frame [deg], from Webots."""
