"""NoAvoider: an obstacle-avoidance module that never objects (c_o = 0)."""

from __future__ import annotations

from hybridnav.plugins import avoiders
from hybridnav.signals import STOP, FloatArray, WheelSpeeds


@avoiders.register("none")
class NoAvoider:
    """c_o = 0 whatever the IR readings: target reaching alone (with ``fusion.beta: 1``)."""

    def command(self, u_o: FloatArray) -> WheelSpeeds:
        """Always ``STOP``."""
        del u_o
        return STOP
