"""Gymnasium environments: the paper's worlds as RL tasks (the ``gymnasium`` extra).

Importing this package registers the ids below with gymnasium, so either of these works::

    import gymnasium as gym
    import hybridnav.envs  # noqa: F401  (registers hybridnav/...)
    env = gym.make("hybridnav/ThreeRooms-v1")
    env = gym.make("hybridnav.envs:hybridnav/ThreeRooms-v1")  # gymnasium imports it itself

The package stays light: gymnasium's registry and hybridnav's errors only; the env, numba and
Hydra load when an env is made.  :func:`register_envs` is also the ``gymnasium.envs`` entry
point declared in pyproject.toml, which gymnasium before 1.0 called at import.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from hybridnav.errors import HybridNavError

if TYPE_CHECKING:
    from hybridnav.envs.batched import BatchedReachingEnv
    from hybridnav.envs.navigation import NavigationEnv
    from hybridnav.envs.policy import HybridPolicy, ekm_policy, hybrid_policy
    from hybridnav.envs.reaching import ReachingEnv

__all__ = [
    "ENVS",
    "BatchedReachingEnv",
    "HybridPolicy",
    "NavigationEnv",
    "ReachingEnv",
    "ekm_policy",
    "hybrid_policy",
    "register_envs",
]

NAVIGATION = "hybridnav.envs.navigation:NavigationEnv"
REACHING = "hybridnav.envs.reaching:ReachingEnv"
ENVS: dict[str, tuple[str, dict[str, Any]]] = {
    "hybridnav/ThreeRooms-v1": (NAVIGATION, {"world": "three_rooms"}),
    "hybridnav/ThreeRoomsStaticObstacle-v1": (
        NAVIGATION,
        {"world": "three_rooms_static_obstacle"},
    ),
    "hybridnav/ThreeRoomsMovingObstacle-v1": (
        NAVIGATION,
        {"world": "three_rooms_moving_obstacle"},
    ),
    "hybridnav/ThreeRoomsChanging-v1": (NAVIGATION, {"world": "three_rooms_changing"}),
    "hybridnav/ThreeRoomsRandom-v1": (
        NAVIGATION,
        {"world": "three_rooms", "random_start_goal": True},
    ),
    "hybridnav/OpenField-v1": (NAVIGATION, {"world": "open_field"}),
    "hybridnav/Reaching-v1": (REACHING, {"world": "open_field"}),
}
"""Each id's class and default kwargs: a shipped world (Figs. 7-9 and the §3.1 field); any
kwarg of the class can be given to ``gymnasium.make`` on top.  v1: actions in [-1, 1] and the
world-independent observation of :mod:`hybridnav.envs.spaces` (v0 had wheel speeds in m/s and
a d bound from the world's size)."""

_LAZY = {
    "BatchedReachingEnv": "hybridnav.envs.batched",
    "NavigationEnv": "hybridnav.envs.navigation",
    "ReachingEnv": "hybridnav.envs.reaching",
    "HybridPolicy": "hybridnav.envs.policy",
    "hybrid_policy": "hybridnav.envs.policy",
    "ekm_policy": "hybridnav.envs.policy",
}


def register_envs() -> None:
    """Register every id of :data:`ENVS` with gymnasium; ids already registered are kept."""
    try:
        from gymnasium.envs.registration import register, registry
    except ModuleNotFoundError as err:
        raise HybridNavError(
            'hybridnav.envs needs gymnasium: pip install "hybridnav[gymnasium]"'
        ) from err
    for env_id, (entry_point, kwargs) in ENVS.items():
        if env_id not in registry:  # a second call (the entry point, then an import) is a no-op
            register(id=env_id, entry_point=entry_point, kwargs=kwargs)


def __getattr__(name: str) -> Any:
    """The env and the policies, imported on first use (they pull in numpy, numba, Hydra)."""
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


register_envs()
