"""Each contact names what it was with, in the world as it was then."""

from __future__ import annotations

import numpy as np

from hybridnav.runtime.metrics import contact_surfaces
from hybridnav.world.files import load_world, resolve_world

R = 0.025


def test_each_contact_names_the_surface_nearest_where_it_began() -> None:
    world = load_world(resolve_world("three_rooms_moving_obstacle"))
    rover = world.moving_obstacles[0]
    at_rover = rover.path.position_m(4000.0) + np.array([rover.radius_m + R, 0.0])
    xy = np.array(
        [
            [0.3, 0.3],  # free
            [1.0 - 0.005 - R, 0.06],  # against the wall below the lower doorway: its jamb
            [1.0 - 0.005 - R, 0.06],  # the same contact, still touching
            [0.3, 0.3],
            at_rover,  # against the circling robot at 4 s
            [0.3, R],  # against the outer wall
        ]
    )
    t_ms = np.array([0, 1000, 1128, 2000, 4000, 5000])
    contact = np.array([False, True, True, False, True, True])
    assert contact_surfaces(world, t_ms, xy, contact) == (
        "walls[2], a jamb of doorway 'lower'",
        "the moving obstacle 'rover'",
    )
    contact[-2] = False  # the outer wall's contact begins at the last event
    assert contact_surfaces(world, t_ms, xy, contact)[-1] == "the outer wall"


def test_a_closed_doorway_is_named_once_it_is_closed() -> None:
    world = load_world(resolve_world("three_rooms_changing"))
    change = world.changes[0]
    door = world.doorway(change.target)
    xy = np.array([door.center_m - np.array([0.005 + R, 0.0])] * 2)
    before, after = change.t_ms - 128, change.t_ms + 128
    touched = contact_surfaces(world, np.array([before, after]), xy, np.array([False, True]))
    assert touched == (f"the closed doorway {door.name!r}",)


def test_reversing_figures_count_the_time_and_the_contacts_begun_backwards() -> None:
    from hybridnav.runtime.metrics import reversing_figures

    t_ms = np.array([0, 128, 256, 384, 512])
    c = np.array([[0.1, 0.1], [-0.1, -0.05], [-0.1, -0.1], [0.1, 0.0], [0.1, 0.1]])
    contact = np.array([0, 1, 1, 1, 0], dtype=float)  # one contact, begun while reversing
    assert reversing_figures(t_ms, c, contact) == (0.256, 1)
    forward_contact = np.array([0, 0, 0, 1, 1], dtype=float)
    assert reversing_figures(t_ms, c, forward_contact) == (0.256, 0)
