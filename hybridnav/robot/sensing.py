"""How the robot senses a checkpoint: u_p = (alpha, d) with direction and distance noise."""

from __future__ import annotations

import numpy as np

from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import FloatArray, Pose, SensoryInput, sensed_point


def sense_checkpoint(
    pose: Pose, checkpoint_xy_m: FloatArray, robot: RobotSpec, draws: FloatArray
) -> SensoryInput:
    """The checkpoint as the robot senses it (§2.2): true (alpha, d) plus Gaussian noise.

    ``draws`` are two pre-drawn standard normals, so the caller's Generator fixes the noise.
    """
    noise = robot.noise_scale()
    alpha, d = sensed_point(
        pose.x_m,
        pose.y_m,
        pose.heading_rad,
        float(checkpoint_xy_m[0]),
        float(checkpoint_xy_m[1]),
        noise * robot.checkpoint_direction_noise_rad,
        noise * robot.checkpoint_distance_noise_rel,
        float(draws[0]),
        float(draws[1]),
    )
    return SensoryInput(alpha, d)


def sensing_draws(rng: np.random.Generator, n: int) -> FloatArray:
    """``(n, 2)`` standard normals for ``n`` sensings."""
    return rng.standard_normal((n, 2))
