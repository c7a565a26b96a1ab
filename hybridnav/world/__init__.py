"""Worlds: walls, doorways, static and moving obstacles, timed changes (see docs/worlds.md)."""

from hybridnav.world.files import list_worlds, load_world, resolve_world, world_from_dict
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

__all__ = [
    "Bounds",
    "CircularPath",
    "Doorway",
    "MovingObstacle",
    "Obstacle",
    "Wall",
    "World",
    "WorldChange",
    "list_worlds",
    "load_world",
    "resolve_world",
    "world_from_dict",
]
