"""The observation and action every hybridnav environment shares, whatever the world.

A policy trained in one world loads in another: nothing in the spaces depends on the world's
size.  The observation is, in this order (float32, every entry in [-1, 1]):

- ``ir`` (``n_ir``): the IR readings u_o divided by ``robot.ir_max_reading`` (0: nothing in
  range, 1: contact);
- ``alpha`` (1 or 2): the active checkpoint's direction α as sensed, either α / π
  (``alpha_encoding="angle"``) or (sin α, cos α) (``"sincos"``, no jump behind the robot);
- ``distance`` (1): the checkpoint's sensed distance d squashed as d / (d + ``distance_scale_m``):
  0 at the checkpoint, 1/2 at the scale, below 1 however far (no clipping, no world bound);
- ``wheels`` (2): the wheel speeds the encoders measure, divided by c*.

The action is (v_l, v_r) / c* in [-1, 1] (c* = ``robot.max_wheel_speed_mps``, 0.16 m/s for the
Khepera): the scale RL libraries assume.  :class:`ObservationLayout` encodes and decodes, so the
paper's controllers read back the very u_o and u_p the observation carries.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from hybridnav.errors import HybridNavError, check_number
from hybridnav.robot.spec import RobotSpec

AlphaEncoding = Literal["angle", "sincos"]
ALPHA_ENCODINGS = ("angle", "sincos")
ObsArray = npt.NDArray[np.float32]


@dataclass(frozen=True, slots=True)
class ObservationLayout:
    """Where each signal sits in the observation, and how it is scaled.

    Attributes:
        n_ir: IR sensors.
        ir_max_reading: the reading at contact (the IR scale).
        max_wheel_speed_mps: c*, the wheel-speed and action scale.
        alpha_encoding: ``angle`` (α / π) or ``sincos`` (sin α, cos α).
        distance_scale_m: the distance at which the squashed d is 1/2.
    """

    n_ir: int
    ir_max_reading: float
    max_wheel_speed_mps: float
    alpha_encoding: AlphaEncoding = "angle"
    distance_scale_m: float = 0.5

    def __post_init__(self) -> None:
        if self.alpha_encoding not in ALPHA_ENCODINGS:
            raise HybridNavError(
                f"alpha_encoding: must be 'angle' or 'sincos', got {self.alpha_encoding!r}"
            )
        check_number("distance_scale_m", self.distance_scale_m, gt=0)

    @classmethod
    def of(
        cls,
        robot: RobotSpec,
        alpha_encoding: AlphaEncoding = "angle",
        distance_scale_m: float = 0.5,
    ) -> ObservationLayout:
        """The layout for ``robot``'s sensors and wheels."""
        return cls(
            n_ir=robot.n_ir,
            ir_max_reading=robot.ir_max_reading,
            max_wheel_speed_mps=robot.max_wheel_speed_mps,
            alpha_encoding=alpha_encoding,
            distance_scale_m=distance_scale_m,
        )

    @property
    def slices(self) -> dict[str, slice]:
        """Each signal's place: ``ir``, ``alpha``, ``distance``, ``wheels``."""
        n_alpha = 1 if self.alpha_encoding == "angle" else 2
        a = self.n_ir
        return {
            "ir": slice(0, a),
            "alpha": slice(a, a + n_alpha),
            "distance": slice(a + n_alpha, a + n_alpha + 1),
            "wheels": slice(a + n_alpha + 1, a + n_alpha + 3),
        }

    @property
    def size(self) -> int:
        """The observation's length."""
        return int(self.slices["wheels"].stop)

    def bounds(self) -> tuple[ObsArray, ObsArray]:
        """The observation space's low and high."""
        low = np.full(self.size, -1.0, dtype=np.float32)
        low[self.slices["ir"]] = 0.0
        low[self.slices["distance"]] = 0.0
        return low, np.ones(self.size, dtype=np.float32)

    def encode(
        self,
        ir: npt.ArrayLike,
        alpha_rad: npt.ArrayLike,
        distance_m: npt.ArrayLike,
        wheels_mps: npt.ArrayLike,
    ) -> ObsArray:
        """The observation(s): ``ir`` ``(..., n_ir)`` raw readings, ``alpha_rad`` and
        ``distance_m`` ``(...)``, ``wheels_mps`` ``(..., 2)``; leading axes are kept."""
        ir_a = np.asarray(ir, dtype=np.float64)
        alpha = np.asarray(alpha_rad, dtype=np.float64)[..., None]
        d = np.maximum(np.asarray(distance_m, dtype=np.float64), 0.0)[..., None]
        if self.alpha_encoding == "angle":
            # sensing noise can carry alpha past pi; wrap rather than clip so behind stays behind
            a = (np.mod(alpha + math.pi, 2 * math.pi) - math.pi) / math.pi
        else:
            a = np.concatenate([np.sin(alpha), np.cos(alpha)], axis=-1)
        parts = [
            np.clip(ir_a / self.ir_max_reading, 0.0, 1.0),
            a,
            d / (d + self.distance_scale_m),
            np.clip(np.asarray(wheels_mps, dtype=np.float64) / self.max_wheel_speed_mps, -1, 1),
        ]
        out = np.concatenate(parts, axis=-1)
        return np.clip(out, -1.0, 1.0).astype(np.float32)

    def decode(self, observation: npt.ArrayLike) -> dict[str, Any]:
        """The raw signals back: ``ir`` readings, ``alpha_rad``, ``distance_m``, ``wheels_mps``."""
        obs = np.asarray(observation, dtype=np.float64)
        s = self.slices
        a = obs[..., s["alpha"]]
        if self.alpha_encoding == "angle":
            alpha = a[..., 0] * math.pi
        else:
            alpha = np.arctan2(a[..., 0], a[..., 1])
        x = np.clip(obs[..., s["distance"]][..., 0], 0.0, 1.0 - 1e-7)
        return {
            "ir": obs[..., s["ir"]] * self.ir_max_reading,
            "alpha_rad": alpha,
            "distance_m": self.distance_scale_m * x / (1.0 - x),
            "wheels_mps": obs[..., s["wheels"]] * self.max_wheel_speed_mps,
        }


def action_to_wheels(action: npt.ArrayLike, max_wheel_speed_mps: float) -> npt.NDArray[Any]:
    """Wheel speeds [m/s] from actions in [-1, 1] (values outside are clipped)."""
    return np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0) * max_wheel_speed_mps


def wheels_to_action(wheels_mps: npt.ArrayLike, max_wheel_speed_mps: float) -> ObsArray:
    """The action in [-1, 1] that commands ``wheels_mps`` (clipped at ± c*)."""
    a = np.asarray(wheels_mps, dtype=np.float64) / max_wheel_speed_mps
    return np.clip(a, -1.0, 1.0).astype(np.float32)
