"""The §3.1 indices beyond Eqs. 11-12: T by leg length, and where a map's neurons sit."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from hybridnav.control.ekm import EkmModel, EkmSettings
from hybridnav.trials.assessment import (
    ReachingMetrics,
    TargetOutcomes,
    map_shape,
    mirror_images,
    time_to_target_on_legs,
)


def _outcomes(legs_m: list[float], first_steps: list[float]) -> TargetOutcomes:
    n = len(legs_m)
    out = TargetOutcomes.empty(n, 1)
    out.legs_m[:] = legs_m
    out.first_steps[:, 0] = first_steps
    out.final_m[:] = 0.001
    out.closest_m[:] = 0.0
    out.ticks[:] = 10
    out.capped[:] = 0.0
    return out


def test_time_to_target_on_a_band_of_legs_uses_only_those_legs() -> None:
    # steps per metre: 10 on the short legs, 40 on the long one, the unreached leg left out
    result = _outcomes([0.15, 0.12, 0.45, 0.18], [1.5, 1.2, 18.0, math.inf])
    assert time_to_target_on_legs([result], 0.1, 0.2) == pytest.approx((10.0,))
    assert time_to_target_on_legs([result], 0.4, 0.5) == pytest.approx((40.0,))
    assert math.isnan(time_to_target_on_legs([result], 0.2, 0.3)[0])
    # the pooled T is the mean over every reached target, as before
    assert ReachingMetrics.of([result]).time_to_target_steps_per_m == pytest.approx((20.0,))


def _model(reversal: str, weights: list[tuple[float, float]]) -> EkmModel:
    settings = replace(EkmSettings(), reversal=reversal)
    model = EkmModel.initial(settings, np.random.default_rng(0))
    w = np.array(weights)
    return replace(model, sensory_weights=w, lattice=model.lattice[: len(w)])


def test_mirror_images_are_the_front_neurons_reflected_behind_and_only_for_the_mirror() -> None:
    weights = [(0.1, 0.08), (-0.2, 0.06), (0.0, 0.01), (2.0, 0.05)]
    images = mirror_images(_model("mirror", weights))
    # (pi - alpha, d) of the front neurons at least mirror_min_distance_m (0.02 m) away
    np.testing.assert_allclose(images, [(math.pi - 0.1, 0.08), (-(math.pi - 0.2), 0.06)])
    assert mirror_images(_model("none", weights)).shape == (0, 2)


def test_map_shape_counts_neurons_behind_the_robot_with_and_without_images() -> None:
    weights = [(0.1, 0.08), (3.0, 0.07), (-3.0, 0.02), (1.0, 0.16)]
    mirrored = map_shape([_model("mirror", weights)])
    assert mirrored.behind == 1  # (3.0, 0.07); (-3.0, 0.02) is too close
    assert mirrored.behind_with_mirror_images == 2  # and the image of (0.1, 0.08)
    assert sum(mirrored.neurons_per_sector) == 4
    assert mirrored.neurons_per_sector[-1] == 1
    assert mirrored.neurons_per_sector[0] == 1
    assert mirrored.max_distance_m == 0.16
    plain = map_shape([_model("none", weights)])
    assert plain.behind == plain.behind_with_mirror_images == 1
