"""Checks both planners' tests share: a plan's validity and where it crosses the walls."""

from __future__ import annotations

import itertools
import math

import numpy as np

from hybridnav.signals import FloatArray
from hybridnav.world.files import list_worlds, load_world, resolve_world
from hybridnav.world.geometry import clearance, inside_solid, solid_geometry
from hybridnav.world.model import World, WorldChange

RADIUS_M = 0.025
WORLDS = list_worlds()
WEST_GAP, LOWER_GAP, UPPER_GAP = (0.29, 0.41), (0.07, 0.19), (0.33, 0.45)


def three_rooms(*closed: str) -> World:
    world = load_world(resolve_world("three_rooms"))
    for door in closed:
        world = world.apply(WorldChange(0, "close", door))
    return world.known()


def assert_valid_plan(world: World, start_xy: FloatArray, plan: FloatArray) -> None:
    """Checkpoints fit the robot, each leg keeps the radius (2 mm samples), last is the goal."""
    assert plan.dtype == np.float64
    assert plan.ndim == 2
    assert plan.shape[1] == 2
    assert len(plan) >= 1
    assert np.array_equal(plan[-1], world.goal_m)
    geometry = solid_geometry(world)
    b = world.bounds
    bounds = np.array([b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m])
    legs = np.vstack([start_xy, plan])
    for a, c in itertools.pairwise(legs):
        n = max(2, math.ceil(np.linalg.norm(c - a) / 0.002) + 1)
        samples = a + np.linspace(0.0, 1.0, n)[:, None] * (c - a)
        assert not inside_solid(samples, geometry, bounds).any(), (a, c)
        assert clearance(samples, geometry).min() >= RADIUS_M - 1e-9, (a, c)


def crossings_y(start_xy: FloatArray, plan: FloatArray, x_m: float) -> list[float]:
    """Where the path start -> checkpoints crosses the vertical line x = ``x_m``."""
    legs = np.vstack([start_xy, plan])
    ys = []
    for a, c in itertools.pairwise(legs):
        if (a[0] - x_m) * (c[0] - x_m) <= 0.0 and a[0] != c[0]:
            ys.append(float(a[1] + (x_m - a[0]) / (c[0] - a[0]) * (c[1] - a[1])))
    return ys


def within(ys: list[float], gap: tuple[float, float]) -> bool:
    return bool(ys) and all(gap[0] < y < gap[1] for y in ys)
