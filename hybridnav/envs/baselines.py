"""Classic baselines as policies on the env's observations: the oracle reacher and DWA.

Both read only what an RL policy reads (the observation, decoded by the env's layout), so a
leaderboard compares controllers on equal information:

- :class:`OracleReach` is the §3.1 oracle: it knows the robot model exactly and picks, by
  search, the command whose noise-free predicted end point after one reach period is nearest
  the target.  It is the reference ``hnav eval`` reports T(epsilon) against.
- :class:`DwaPolicy` is a dynamic-window local planner (Fox, Burgard & Thrun 1997;
  :mod:`hybridnav.control.dwa`) steering for the checkpoint among the points the IR readings
  place, with no Braitenberg avoider: it avoids by itself.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from hybridnav.control.dwa import DwaSettings, DynamicWindow
from hybridnav.envs.base import RobotEnv
from hybridnav.envs.spaces import wheels_to_action
from hybridnav.errors import HybridNavError
from hybridnav.plan.sensed import ir_points


def _robot_env(env: Any) -> RobotEnv:
    inner = getattr(env, "unwrapped", env)
    if not isinstance(inner, RobotEnv):
        raise HybridNavError(f"env: must be a hybridnav environment, got {type(inner).__name__}")
    return inner


class OracleReach:
    """obs -> action: the exact-model oracle's command for the sensed target.

    Args:
        env: the env it drives (its robot, backend substep and reach period).
        grid: commands per axis of each of the three searches (``protocol.oracle_grid``).
        forward: leave out commands that reverse (the forward-only oracle).
    """

    def __init__(self, env: Any, grid: int = 15, forward: bool = False) -> None:
        from hybridnav.sim.kinematic import packed_robot
        from hybridnav.trials.protocol import oracle_command

        inner = _robot_env(env)
        self.layout = inner.layout
        self._robot = packed_robot(inner.robot, "slide")
        self._reach_ms = inner.settings.reach_period_ms
        self._predict_ms = 4 * inner.sim.substep_ms  # as the protocol's oracle predicts
        self._grid = grid
        self._forward = forward
        self._command = oracle_command

    def __call__(self, observation: npt.NDArray[Any]) -> npt.NDArray[np.float32]:
        s = self.layout.decode(observation)
        alpha, d = float(s["alpha_rad"]), float(s["distance_m"])
        left, right = self._command(
            s["wheels_mps"],
            d * math.cos(alpha),
            d * math.sin(alpha),
            self._robot,
            self._reach_ms,
            self._predict_ms,
            self._grid,
            self._forward,
        )
        return wheels_to_action([left, right], self.layout.max_wheel_speed_mps)


class DwaPolicy:
    """obs -> action: the dynamic-window planner toward the checkpoint, among the IR points.

    Args:
        env: the env it drives.
        settings: the planner's settings; default: :class:`DwaSettings` with the period set to
            the env's step.
    """

    def __init__(self, env: Any, settings: DwaSettings | None = None) -> None:
        inner = _robot_env(env)
        robot = inner.robot
        if settings is None:
            period_s = inner.step_ms / 1000.0
            settings = DwaSettings(
                period_s=period_s, horizon_s=max(DwaSettings().horizon_s, period_s)
            )
        self.planner = DynamicWindow(robot, settings)
        self.layout = inner.layout
        self._origins = robot.ir_origins_body_m
        self._directions = robot.ir_directions_body
        self._range_m = robot.ir_range_m
        self._max_reading = robot.ir_max_reading

    def reset(self) -> None:
        """Nothing is carried between steps."""

    def __call__(self, observation: npt.NDArray[Any]) -> npt.NDArray[np.float32]:
        s = self.layout.decode(observation)
        ir = np.asarray(s["ir"], dtype=np.float64)
        seen = ir > 0.0
        points = ir_points(
            self._origins[seen], self._directions[seen], ir[seen], self._range_m, self._max_reading
        )
        alpha, d = float(s["alpha_rad"]), float(s["distance_m"])
        goal = np.array([d * math.cos(alpha), d * math.sin(alpha)])
        command = self.planner.command(goal, points, s["wheels_mps"])
        return wheels_to_action(command.as_array(), self.layout.max_wheel_speed_mps)
