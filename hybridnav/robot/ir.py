"""IR proximity response: distance to reading, scaled by reflectance, with noise."""

from __future__ import annotations


def ir_reading(
    distance_m: float, reflectance: float, range_m: float, max_reading: float, noise_rel: float
) -> float:
    """One sensor's reading from the distance along its axis, measured from the body surface.

    ``max_reading`` at contact, falling linearly to 0 at ``range_m`` (inf: nothing in range),
    times the surface's reflectance, times ``1 + noise_rel`` (pre-drawn relative noise),
    clipped to ``[0, max_reading]``.  Scalar, so numba compiles the same source.
    """
    if not distance_m < range_m:
        return 0.0
    base = 1.0 - max(distance_m, 0.0) / range_m
    return min(max(max_reading * base * reflectance * (1.0 + noise_rel), 0.0), max_reading)
