"""The small interfaces where plugins meet (structural: nothing inherits them).

A plugin's constructor takes only its own parameters (its YAML keys); the world, the robot
and random generators arrive through methods.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:
    import numpy as np

    from hybridnav.robot.spec import RobotSpec
    from hybridnav.signals import (
        Checkpoints,
        FloatArray,
        Observation,
        Pose,
        RecoveryAction,
        SensoryInput,
        Stall,
        WheelSpeeds,
    )
    from hybridnav.world.model import World, WorldChange


@runtime_checkable
class Planner(Protocol):
    """The deliberative module: a short sequence of checkpoints ending at the goal (§2.1)."""

    def plan(self, world: World, start: Pose, goal_xy_m: FloatArray) -> Checkpoints:
        """Checkpoints ``(K, 2)`` [m] from ``start`` to the goal, planned on ``world`` (known part)."""
        ...


@runtime_checkable
class TargetReacher(Protocol):
    """Target reaching: sensory input u_p to a motor command c_p (§2.2)."""

    def command(self, u_p: SensoryInput) -> WheelSpeeds:
        """c_p for the checkpoint seen at u_p."""
        ...


@runtime_checkable
class SelfOrganising(Protocol):
    """A target reacher that learns online from the move it made (§2.3, Eqs. 6-8)."""

    def self_organise(self, v: SensoryInput, c_p: WheelSpeeds) -> None:
        """Learn that command ``c_p`` produced displacement ``v``."""
        ...


@runtime_checkable
class ObstacleAvoider(Protocol):
    """Obstacle avoidance: IR readings u_o to a motor command c_o (§2.4, Eq. 9)."""

    def command(self, u_o: FloatArray) -> WheelSpeeds:
        """c_o for the ``(n_ir,)`` IR readings u_o."""
        ...


@runtime_checkable
class ReversingAvoider(Protocol):
    """An avoider with a second response for when target reaching drives the robot backwards:
    the runtime asks it instead of :meth:`ObstacleAvoider.command` while c_p reverses."""

    def command_reversing(self, u_o: FloatArray) -> WheelSpeeds:
        """c_o for the ``(n_ir,)`` IR readings u_o, the robot being driven backwards."""
        ...


@runtime_checkable
class SensedMap(Protocol):
    """What the robot has sensed, entering the planner's known world as it is discovered.

    The runtime resets it at the start of a run, shows it the IR readings at every obstacle-
    avoidance tick, and plans on :meth:`known_world` instead of the world file's known part.
    """

    def reset(self, robot: RobotSpec) -> None:
        """Forget everything: a new run with ``robot`` (its sensors' layout and range)."""
        ...

    def observe(self, belief: World, pose: Pose, ir: FloatArray, now_ms: int) -> bool:
        """Take in the readings ``ir`` at ``pose``; whether they change the way to the goal
        beyond what ``belief`` (the planner's world) holds, so that the planner must be asked
        now (a doorway found closed).  Anything else found waits for the next replan."""
        ...

    def mark(self, points_m: FloatArray, now_ms: int) -> None:
        """Mark ``(N, 2)`` points solid (a stalled spot), as if sensed at ``now_ms``."""
        ...

    def known_world(self, belief: World, now_ms: int) -> World:
        """``belief`` with what is sensed added: obstacles found, doorways found closed."""
        ...


@runtime_checkable
class Recovery(Protocol):
    """What to do when the robot stalls (no progress for a few seconds): a behaviour, or
    None to leave the reactive layer as it is (the paper)."""

    def recover(self, stall: Stall) -> RecoveryAction | None:
        """The behaviour for ``stall`` (``stall.count`` earlier ones failed), or None."""
        ...


@runtime_checkable
class Fusion(Protocol):
    """Command fusion of c_p and c_o into the motor command c (§2.5, Eq. 10)."""

    def fuse(self, c_p: WheelSpeeds, c_o: WheelSpeeds) -> WheelSpeeds:
        """The command c sent to the wheels."""
        ...


@runtime_checkable
class SimBackend(Protocol):
    """A simulator of one robot in one world, advanced in integer milliseconds."""

    substep_ms: int

    def reset(
        self, world: World, robot: RobotSpec, start: Pose, rng: np.random.Generator
    ) -> Observation:
        """Place the robot at ``start`` in ``world`` at t = 0 and observe."""
        ...

    def advance(self, duration_ms: int, command: WheelSpeeds) -> Observation:
        """Hold ``command`` for ``duration_ms`` (a multiple of ``substep_ms``) and observe."""
        ...

    def apply(self, change: WorldChange) -> None:
        """Apply a timed world change (a doorway closing, an obstacle appearing) now."""
        ...

    def close(self) -> None:
        """Release resources; calling it twice is harmless."""
        ...
