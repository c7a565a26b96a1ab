"""World geometry and the world model, against values worked out by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybridnav.signals import Pose
from hybridnav.world.geometry import (
    box_polygon,
    clearance,
    inside_solid,
    point_in_polygon,
    point_segment_distance,
    polygon_self_intersects,
    ray_circle_distance,
    ray_segment_distance,
    signed_area,
    solid_geometry,
    thick_segment_polygon,
)
from hybridnav.world.model import (
    Bounds,
    CircularPath,
    Doorway,
    MovingObstacle,
    Obstacle,
    Wall,
    World,
    WorldChange,
)

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
# a U open at the top: arms x in [0, 1] and [2, 3], base y in [0, 1], notch x in (1, 2), y > 1
U_SHAPE = np.array(
    [[0.0, 0.0], [3.0, 0.0], [3.0, 3.0], [2.0, 3.0], [2.0, 1.0], [1.0, 1.0], [1.0, 3.0], [0.0, 3.0]]
)
BOW_TIE = np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]])
T, F = True, False


def small_world() -> World:
    """2 m x 1 m: a disc of 0.2 m at (1, 0.5), a door at x = 1.5, a box wall in the corner."""
    return World(
        name="small",
        bounds=Bounds(0.0, 0.0, 2.0, 1.0),
        start=Pose(0.5, 0.5, 0.0),
        goal_m=np.array([1.8, 0.5]),
        walls=(Wall(box_polygon(np.array([1.9, 0.9]), np.array([0.2, 0.2]))),),
        doorways=(
            Doorway(
                name="door",
                polygon_m=thick_segment_polygon(np.array([1.5, 0.0]), np.array([1.5, 1.0]), 0.02),
                center_m=np.array([1.5, 0.5]),
                width_m=1.0,
            ),
        ),
        obstacles=(
            Obstacle(name="disc", shape="circle", center_m=np.array([1.0, 0.5]), radius_m=0.2),
            Obstacle(
                name="hidden",
                shape="polygon",
                center_m=np.array([0.5, 0.5]),
                polygon_m=box_polygon(np.array([0.25, 0.25]), np.array([0.1, 0.1])),
                known=True,
                present=False,
            ),
        ),
        moving_obstacles=(
            MovingObstacle(name="m1", radius_m=0.02, path=CircularPath((0.5, 0.5), 0.1, 1.0)),
            MovingObstacle(
                name="m2", radius_m=0.02, path=CircularPath((0.5, 0.5), 0.2, 1.0), known=True
            ),
        ),
        changes=(WorldChange(1000, "close", "door"),),
    )


# ---------------------------------------------------------------- distances


def test_point_segment_distance() -> None:
    segments = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 2.0], [1.0, 1.0, 1.0, 1.0]])
    points = np.array([[0.0, 1.0], [2.0, 0.0], [-1.0, 0.0], [0.5, 0.0], [4.0, 5.0]])
    expected = [
        [1.0, 0.0, 1.0],  # above the first segment's start, on the second
        [1.0, 2.0, math.sqrt(2.0)],  # past the first's end
        [1.0, 1.0, math.sqrt(5.0)],  # before the first's start
        [0.0, 0.5, math.sqrt(1.25)],  # on the first
        [math.hypot(3, 5), math.hypot(4, 3), 5.0],  # the degenerate one is a point
    ]
    np.testing.assert_allclose(point_segment_distance(points, segments), expected)


def test_ray_segment_distance() -> None:
    segments = np.array([[2.0, -1.0, 2.0, 1.0], [2.0, 0.0, 2.0, 1.0], [1.0, 0.5, 1.0, 2.0]])
    origins = np.zeros((4, 2))
    s = 1.0 / math.sqrt(2.0)
    directions = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [s, s]])
    expected = [
        [
            2.0,
            2.0,
            math.inf,
        ],  # straight on; the second is hit at its end; the third is missed below
        [math.inf, math.inf, math.inf],  # parallel to all of them
        [math.inf, math.inf, math.inf],  # they are behind
        [math.inf, math.inf, math.sqrt(2.0)],  # passes x = 2 above both; x = 1 at y = 1
    ]
    np.testing.assert_allclose(ray_segment_distance(origins, directions, segments), expected)


def test_ray_circle_distance() -> None:
    circles = np.array([[3.0, 0.0, 1.0], [3.0, 2.0, 1.0], [3.0, 1.0, 1.0], [0.0, 0.0, 0.5]])
    origins = np.array([[0.0, 0.0], [0.0, 0.0], [3.0, 0.0]])
    directions = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])
    expected = [
        [2.0, math.inf, 3.0, 0.0],  # hit at x = 2; miss; tangent at (3, 0); origin inside
        [math.inf, math.inf, math.inf, 0.0],  # circles behind are missed
        [0.0, 1.0, 0.0, math.inf],  # inside the first; up to y = 1; on the third's edge
    ]
    np.testing.assert_allclose(ray_circle_distance(origins, directions, circles), expected)


# ---------------------------------------------------------------- polygons


@pytest.mark.parametrize("reverse", [False, True], ids=["anticlockwise", "clockwise"])
def test_point_in_polygon(reverse: bool) -> None:
    square = SQUARE[::-1] if reverse else SQUARE
    u_shape = U_SHAPE[::-1] if reverse else U_SHAPE
    points = np.array([[0.5, 0.5], [1.5, 0.5], [-0.1, 0.5], [0.5, 1.1]])
    assert point_in_polygon(points, square).tolist() == [True, False, False, False]
    points = np.array([[0.5, 2.0], [1.5, 2.0], [2.5, 2.0], [1.5, 0.5], [1.5, 3.5], [3.5, 0.5]])
    assert point_in_polygon(points, u_shape).tolist() == [True, False, True, True, False, False]


def test_polygon_self_intersects() -> None:
    assert polygon_self_intersects(BOW_TIE)
    assert not polygon_self_intersects(SQUARE)
    assert not polygon_self_intersects(U_SHAPE)
    assert not polygon_self_intersects(SQUARE[:3])


def test_signed_area() -> None:
    assert signed_area(SQUARE) == pytest.approx(1.0)
    assert signed_area(SQUARE[::-1]) == pytest.approx(-1.0)
    assert signed_area(U_SHAPE) == pytest.approx(9.0 - 2.0)
    assert signed_area(BOW_TIE) == pytest.approx(0.0)


def test_box_polygon_rotated_90_degrees() -> None:
    box = box_polygon(np.array([1.0, 2.0]), np.array([4.0, 2.0]), math.pi / 2)
    # corners (-2, -1), (2, -1), (2, 1), (-2, 1) turned to (1, -2), (1, 2), (-1, 2), (-1, -2)
    np.testing.assert_allclose(box, [[2.0, 0.0], [2.0, 4.0], [0.0, 4.0], [0.0, 0.0]], atol=1e-12)
    assert signed_area(box) == pytest.approx(8.0)


def test_thick_segment_polygon_vertical() -> None:
    wall = thick_segment_polygon(np.array([0.0, 0.0]), np.array([0.0, 1.0]), 0.1)
    expected = [[0.05, 0.0], [0.05, 1.0], [-0.05, 1.0], [-0.05, 0.0]]
    np.testing.assert_allclose(wall, expected, atol=1e-12)


def test_thick_segment_polygon_ends_are_flat_and_width_is_thickness() -> None:
    a, b = np.array([1.0, 1.0]), np.array([4.0, 5.0])
    wall = thick_segment_polygon(a, b, 0.2)
    c0, c1, c2, c3 = wall
    np.testing.assert_allclose((c3 + c0) / 2, a, atol=1e-12)
    np.testing.assert_allclose((c1 + c2) / 2, b, atol=1e-12)
    along = (b - a) / 5.0
    for end in (c1 - c2, c0 - c3):
        assert np.linalg.norm(end) == pytest.approx(0.2)
        assert np.dot(end, along) == pytest.approx(0.0, abs=1e-12)
    assert np.linalg.norm(c1 - c0) == pytest.approx(5.0)
    assert signed_area(wall) == pytest.approx(5.0 * 0.2)


# ---------------------------------------------------------------- solids of a world


def test_clearance() -> None:
    geometry = solid_geometry(small_world())
    points = np.array([[0.5, 0.5], [1.0, 0.5], [0.1, 0.5], [1.0, 0.05]])
    # to the disc: 0.5 - 0.2; inside it: -0.2; to the left edge: 0.1; to the bottom edge: 0.05
    np.testing.assert_allclose(clearance(points, geometry), [0.3, -0.2, 0.1, 0.05])


def test_solid_geometry_and_inside_solid_follow_the_world_state() -> None:
    world = small_world()
    bounds = np.array([0.0, 0.0, 2.0, 1.0])
    points = np.array([[1.5, 0.5], [0.25, 0.25], [1.0, 0.5], [1.9, 0.9], [2.1, 0.5], [0.5, 0.5]])
    geometry = solid_geometry(world)
    assert len(geometry.segments) == 4 + 4  # bounds and the box wall; the door is open
    assert inside_solid(points, geometry, bounds).tolist() == [F, F, T, T, T, F]
    changed = world.apply(WorldChange(0, "close", "door")).apply(WorldChange(0, "add", "hidden"))
    geometry = solid_geometry(changed)
    assert len(geometry.segments) == 4 + 4 + 4 + 4
    assert inside_solid(points, geometry, bounds).tolist() == [T, T, T, T, T, F]


# ---------------------------------------------------------------- the world model


def test_apply_close_open_add_remove() -> None:
    world = small_world()
    closed = world.apply(WorldChange(1000, "close", "door"))
    assert not closed.doorway("door").is_open
    assert world.doorway("door").is_open  # the original is untouched
    assert closed.apply(WorldChange(2000, "open", "door")).doorway("door").is_open
    removed = world.apply(WorldChange(0, "remove", "disc"))
    assert [o.present for o in removed.obstacles] == [False, False]
    added = removed.apply(WorldChange(0, "add", "hidden"))
    assert [o.present for o in added.obstacles] == [False, True]
    assert [o.present for o in world.obstacles] == [True, False]


def test_known_drops_unknown_obstacles_and_changes() -> None:
    known = small_world().known()
    assert [o.name for o in known.obstacles] == ["hidden"]
    assert [o.name for o in known.moving_obstacles] == ["m2"]
    assert known.changes == ()
    assert len(known.walls) == 1
    assert len(known.doorways) == 1


def test_doorway_lookup() -> None:
    with pytest.raises(KeyError):
        small_world().doorway("nope")


def test_circular_path_quarter_period() -> None:
    ccw = CircularPath((1.0, 2.0), 0.5, math.pi / 2)
    cw = CircularPath((1.0, 2.0), 0.5, math.pi / 2, anticlockwise=False)
    assert ccw.period_s == pytest.approx(4.0)
    np.testing.assert_allclose(ccw.position_m(0), [1.5, 2.0])
    np.testing.assert_allclose(ccw.position_m(1000), [1.0, 2.5], atol=1e-12)
    np.testing.assert_allclose(cw.position_m(1000), [1.0, 1.5], atol=1e-12)
    np.testing.assert_allclose(
        ccw.position_m(np.array([0.0, 1000.0, 2000.0])),
        [[1.5, 2.0], [1.0, 2.5], [0.5, 2.0]],
        atol=1e-12,
    )
    phased = CircularPath((0.0, 0.0), 1.0, 1.0, phase_rad=math.pi / 2)
    np.testing.assert_allclose(phased.position_m(0), [0.0, 1.0], atol=1e-12)
