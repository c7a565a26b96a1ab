"""How the robot senses a checkpoint: u_p = (alpha, d) with direction and distance noise."""

from __future__ import annotations

import math

import numpy as np

from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import FloatArray, Pose, SensoryInput, wrap_angle


def sense_checkpoint(
    pose: Pose, checkpoint_xy_m: FloatArray, robot: RobotSpec, draws: FloatArray
) -> SensoryInput:
    """The checkpoint as the robot senses it (§2.2): true (alpha, d) plus Gaussian noise.

    ``draws`` are two pre-drawn standard normals, so the caller's Generator fixes the noise.
    """
    dx = float(checkpoint_xy_m[0]) - pose.x_m
    dy = float(checkpoint_xy_m[1]) - pose.y_m
    alpha = math.atan2(dy, dx) - pose.heading_rad
    # sqrt, not hypot: the compiled training loop must get the very same float
    d = math.sqrt(dx * dx + dy * dy)
    if robot.noise:
        alpha += robot.checkpoint_direction_noise_rad * float(draws[0])
        d *= 1.0 + robot.checkpoint_distance_noise_rel * float(draws[1])
    return SensoryInput(wrap_angle(alpha), max(d, 0.0))


def sensing_draws(rng: np.random.Generator, n: int) -> FloatArray:
    """``(n, 2)`` standard normals for ``n`` sensings."""
    return rng.standard_normal((n, 2))
