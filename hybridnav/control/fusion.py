"""WeightedFusion: c = beta c_p + (1 - beta) c_o (Eq. 10)."""

from __future__ import annotations

from hybridnav.errors import check_number
from hybridnav.plugins import fusions
from hybridnav.signals import WheelSpeeds


def fuse_weighted(c_p: WheelSpeeds, c_o: WheelSpeeds, beta: float) -> WheelSpeeds:
    """c = beta c_p + (1 - beta) c_o, Eq. 10."""
    return WheelSpeeds(
        beta * c_p.left_mps + (1.0 - beta) * c_o.left_mps,
        beta * c_p.right_mps + (1.0 - beta) * c_o.right_mps,
    )


@fusions.register("weighted")
class WeightedFusion:
    """Command fusion of §2.5 with a constant beta in [0, 1]."""

    def __init__(self, beta: float = 0.7) -> None:
        self.beta = check_number("fusion.beta", beta, ge=0.0, le=1.0)

    def fuse(self, c_p: WheelSpeeds, c_o: WheelSpeeds) -> WheelSpeeds:
        """The motor command c."""
        return fuse_weighted(c_p, c_o, self.beta)
