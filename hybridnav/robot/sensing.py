"""How the robot senses a checkpoint: u_p = (alpha, d) with direction and distance noise."""

from __future__ import annotations

import math

import numpy as np

from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import FloatArray, Pose, SensoryInput


def sensed_point(
    x_m: float,
    y_m: float,
    heading_rad: float,
    point_x_m: float,
    point_y_m: float,
    direction_noise_rad: float,
    distance_noise_rel: float,
    draw_direction: float,
    draw_distance: float,
) -> tuple[float, float]:
    """(alpha [rad], d [m]) of a point seen from a pose, with scaled Gaussian noise.

    Scalar, so the compiled trial loop (:mod:`hybridnav.experiment._trial_kernel`) compiles
    this very function; with zero noise it is the exact egocentric (alpha, d).
    """
    dx = point_x_m - x_m
    dy = point_y_m - y_m
    alpha = math.atan2(dy, dx) - heading_rad + direction_noise_rad * draw_direction
    # sqrt, not hypot: CPython's hypot and the compiled one round differently
    d = math.sqrt(dx * dx + dy * dy) * (1.0 + distance_noise_rel * draw_distance)
    return (alpha + math.pi) % (2.0 * math.pi) - math.pi, max(d, 0.0)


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
