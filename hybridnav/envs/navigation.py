"""NavigationEnv: one world of the paper as a gymnasium task, the policy in the reacher's place.

The planner, the simulator backend and the runtime's rules are the ones ``hnav run`` builds
(:func:`~hybridnav.envs.config.compose_run_config`): the planner gives checkpoints at reset,
after every world change that alters what it knows, and when the robot stops closing in on its
checkpoint; a checkpoint is passed within ``runtime.checkpoint_tolerance_m`` and the goal
within ``runtime.goal_tolerance_m``, judged on the sensed u_p (the runtime's own
:class:`~hybridnav.runtime.rules.RunRules` that ``hnav run`` follows).  The policy sees what the
paper's two reactive modules see, u_o and u_p, and sends the motor command c (Fig. 1).

Spaces (float32):

- observation ``(n_ir + 2,)``: the IR readings u_o divided by ``robot.ir_max_reading`` (0:
  nothing within range, 1: contact), then the active checkpoint's alpha [rad] in [-pi, pi]
  and d [m] in [0, 1.1 x the world's diagonal], both as sensed (with the robot's noise);
- action ``(2,)``: the wheel speeds (v_l, v_r) [m/s] within +- c* (``robot.max_wheel_speed_mps``),
  held for ``step_ms``; values outside are clipped.

Reward per step: ``progress_reward_per_m`` x the shortening of the remaining path (the
distance to the active checkpoint plus the plan beyond it; noise-free), minus
``contact_penalty`` if the robot touched a surface during the step, plus ``goal_bonus`` when
the goal is reached.  Termination: the goal reached (``reached``), the planner finding no way
after a world change (``unreachable``), or a contact with ``runtime.stop_on_contact``
(``collided``).  Truncation: simulated time reaching ``horizon_ms`` (``timeout``).

The world's timed changes happen by the runtime's rule too (a doorway that would close on the
robot waits until it is clear, :meth:`~hybridnav.runtime.rules.RunRules.take_changes`); the
info's ``world_changes`` lists those applied so far, each with its scheduled and applied time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from os import PathLike
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from hybridnav.app.build import build_experiment
from hybridnav.errors import HybridNavError, check_number
from hybridnav.robot.sensing import sense_checkpoint
from hybridnav.runtime.rules import (
    PLAN_NO_PROGRESS,
    PLAN_START,
    PLAN_WORLD_CHANGE,
    REACHED,
    TIMEOUT,
    UNREACHABLE,
    RunRules,
)
from hybridnav.signals import Checkpoints, Observation, Pose, SensoryInput, WheelSpeeds
from hybridnav.world.files import resolve_world

ObsArray = npt.NDArray[np.float32]
D_MARGIN = 1.1
"""d's bound over the world's diagonal: room for the sensed distance's relative noise."""


def remaining_path_m(pose: Pose, checkpoints: Checkpoints, index: int) -> float:
    """The path left [m]: to checkpoint ``index``, then along the plan to the goal."""
    ahead = checkpoints[index:]
    to_active = math.hypot(ahead[0, 0] - pose.x_m, ahead[0, 1] - pose.y_m)
    return to_active + float(np.sum(np.hypot(*np.diff(ahead, axis=0).T)))


@dataclass(slots=True)
class _Episode:
    """What changes during an episode (the env's other attributes are fixed at construction)."""

    obs: Observation
    rules: RunRules
    u_p: SensoryInput
    outcome: str | None = None

    @property
    def index(self) -> int:
        """The active checkpoint's index in :attr:`checkpoints`."""
        return 0 if self.rules.outcome == UNREACHABLE else self.rules.checkpoint_index

    @property
    def checkpoints(self) -> Checkpoints:
        """The points the observation steers by: the plan in force, or the goal if none."""
        if self.rules.outcome == UNREACHABLE:
            return self.rules.world.goal_m.reshape(1, 2)
        return self.rules.checkpoints


class NavigationEnv(gym.Env[ObsArray, ObsArray]):
    """Goal-directed navigation through one world: a policy maps (u_o, u_p) to wheel speeds.

    See the module docstring for the spaces, the reward and the episode's end.

    Args:
        world: a shipped world's name (``three_rooms``) or a world file's path; default: the
            config's (``three_rooms``).
        sim: a conf/sim option (``kinematic``, ``pybullet``, ``pybullet_fast``) or a mapping of
            sim parameters (optionally with ``name``), e.g. ``{"contact": "stop"}``.
        overrides: Hydra overrides as ``hnav run`` takes them, e.g. ``["planner=grid",
            "robot.noise=false", "experiment=fig7_static_obstacle"]``.
        step_ms: how long each action is held; default ``runtime.avoid_period_ms`` (128 ms,
            the obstacle-avoidance period); a multiple of ``sim.substep_ms``.
        horizon_ms: truncate once simulated time reaches this; default the config's
            ``horizon_ms`` (120 s).
        progress_reward_per_m: reward per metre the remaining path shortens.
        contact_penalty: subtracted for each step in which the robot touches a surface.
        goal_bonus: added at the step that reaches the goal.
        render_mode: ``None`` or ``"rgb_array"`` (the world, the plan and the robot, drawn with
            matplotlib).
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 8}  # noqa: RUF012

    def __init__(
        self,
        world: str | PathLike[str] | None = None,
        sim: str | Mapping[str, Any] | None = None,
        overrides: Sequence[str] = (),
        step_ms: int | None = None,
        horizon_ms: int | None = None,
        progress_reward_per_m: float = 10.0,
        contact_penalty: float = 0.1,
        goal_bonus: float = 10.0,
        render_mode: str | None = None,
    ) -> None:
        from hybridnav.envs.config import compose_run_config

        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise HybridNavError(f"render_mode: must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.progress_reward_per_m = check_number(
            "progress_reward_per_m", progress_reward_per_m, ge=0
        )
        self.contact_penalty = check_number("contact_penalty", contact_penalty, ge=0)
        self.goal_bonus = check_number("goal_bonus", goal_bonus, ge=0)
        self.cfg = compose_run_config(world, sim, overrides)
        try:
            resolve_world(str(self.cfg.world))
        except HybridNavError as err:
            raise HybridNavError(f"world: {err}") from err
        experiment = build_experiment(self.cfg)
        self.runtime = experiment.runtime
        self.robot = experiment.robot
        self.initial_world = experiment.world
        self.sim = self.runtime.sim
        self.settings = self.runtime.settings
        for key in ("learn", "checkpoint_step_cap"):
            if getattr(self.settings, key):
                # both are rules of the target reacher's tick, which the policy replaces
                raise HybridNavError(
                    f"runtime.{key}: the environment's policy replaces the target reacher, "
                    "whose tick this rule belongs to; leave it at its default"
                )
        self.step_ms = self._checked_step_ms(step_ms)
        self.horizon_ms = self._checked_horizon_ms(horizon_ms)

        c_star = self.robot.max_wheel_speed_mps
        self.action_space = spaces.Box(-c_star, c_star, shape=(2,), dtype=np.float32)
        b = self.initial_world.bounds
        self.max_distance_m = D_MARGIN * math.hypot(b.x_max_m - b.x_min_m, b.y_max_m - b.y_min_m)
        n_ir = self.robot.n_ir
        low = np.concatenate([np.zeros(n_ir), [-math.pi, 0.0]]).astype(np.float32)
        high = np.concatenate([np.ones(n_ir), [math.pi, self.max_distance_m]]).astype(np.float32)
        self.observation_space = spaces.Box(low, high, dtype=np.float32)
        self._episode: _Episode | None = None

    def _checked_step_ms(self, step_ms: int | None) -> int:
        if step_ms is None:
            return self.settings.avoid_period_ms
        check_number("step_ms", step_ms, gt=0, integer=True)
        if step_ms % self.sim.substep_ms:
            raise HybridNavError(
                f"step_ms={step_ms} is not a multiple of sim.substep_ms={self.sim.substep_ms}"
            )
        return step_ms

    def _checked_horizon_ms(self, horizon_ms: int | None) -> int:
        if horizon_ms is None:
            horizon_ms = self.cfg.get("horizon_ms")
            where = "config horizon_ms"
        else:
            where = "horizon_ms"
        check_number(where, horizon_ms, gt=0, integer=True)
        assert isinstance(horizon_ms, int)
        return horizon_ms

    # -- gymnasium API ----------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsArray, dict[str, Any]]:
        """Place the robot at the world's start at t = 0, plan, and sense the first checkpoint.

        ``seed`` seeds ``self.np_random``, from which the simulator's and the checkpoint
        sensing's noise generators are spawned: the same seed and actions give the same
        episode.  No options are read.

        Raises:
            HybridNavError: the planner finds no way from the start to the goal.
        """
        super().reset(seed=seed)
        sim_rng, sense_rng = self.np_random.spawn(2)
        world = self.initial_world
        obs = self.sim.reset(world, self.robot, world.start, sim_rng)
        rules = RunRules(self.runtime.planner, self.robot, self.settings, world, sense_rng)
        ep = _Episode(obs, rules, SensoryInput(0, 0))
        self._episode = ep
        # the runtime's order at one instant: world changes, then the planner
        if rules.next_change_ms() == 0:
            self._take_changes(ep)
        self._plan(ep, PLAN_START)
        if ep.outcome == UNREACHABLE:
            raise HybridNavError(
                f"world: {world.source}: planner {self.cfg.planner.name} finds no way from the "
                f"start to the goal"
            )
        self._sense(ep)
        return self._observation(ep), self._info(ep)

    def step(
        self, action: npt.NDArray[Any]
    ) -> tuple[ObsArray, SupportsFloat, bool, bool, dict[str, Any]]:
        """Hold the wheel speeds ``action`` [m/s] for ``step_ms``, then sense."""
        ep = self._episode
        if ep is None:
            raise RuntimeError("step() before reset()")
        if ep.outcome is not None:
            raise RuntimeError(f"step() after the episode ended ({ep.outcome}); call reset()")
        command = self._command(action)
        pose_before = ep.obs.pose
        checkpoints_before = ep.checkpoints
        index_before = ep.index
        contact = self._advance(ep, command)
        if not np.array_equal(ep.checkpoints, checkpoints_before):
            index_before = 0  # a new plan starts from the robot: measure progress along it
        reward = -self.contact_penalty if contact else 0.0
        if ep.outcome is None:
            before_m = remaining_path_m(pose_before, ep.checkpoints, index_before)
            goal = self._sense(ep)
            after_m = remaining_path_m(ep.obs.pose, ep.checkpoints, ep.index)
            reward += self.progress_reward_per_m * (before_m - after_m)
            if goal:
                reward += self.goal_bonus
            elif ep.rules.stalled(ep.u_p.d_m, ep.obs.t_ms):
                # the runtime's no-progress replan; the observation shows the new plan
                self._plan(ep, PLAN_NO_PROGRESS)
                if ep.outcome is None:
                    self._sense(ep)
        terminated = ep.outcome is not None
        truncated = not terminated and ep.obs.t_ms >= self.horizon_ms
        if truncated:
            ep.outcome = TIMEOUT
        return self._observation(ep), float(reward), terminated, truncated, self._info(ep)

    def render(self) -> npt.NDArray[np.uint8] | None:
        """An RGB frame ``(H, W, 3)`` of the world, the plan and the robot (``rgb_array``)."""
        if self.render_mode is None:
            return None
        if self._episode is None:
            raise RuntimeError("render() before reset()")
        from hybridnav.envs.render import draw_frame

        ep = self._episode
        return draw_frame(
            ep.rules.world, ep.obs.pose, ep.checkpoints[ep.index :], self.robot.radius_m
        )

    def close(self) -> None:
        """Release the simulator backend (pybullet's client); calling it twice is harmless."""
        self.sim.close()  # every backend's close() is idempotent (sim.contract checks it)

    # -- the runtime's rules ----------------------------------------------------------------

    def _command(self, action: Any) -> WheelSpeeds:
        c = np.asarray(action, dtype=np.float64).reshape(-1)
        if c.shape != (2,) or not np.all(np.isfinite(c)):
            raise HybridNavError(
                f"action: must be two finite wheel speeds (v_l, v_r) [m/s], got {action!r}"
            )
        c_star = self.robot.max_wheel_speed_mps
        return WheelSpeeds.from_array(np.clip(c, -c_star, c_star))

    def _advance(self, ep: _Episode, command: WheelSpeeds) -> bool:
        """Hold ``command`` for one step, taking world changes when the rules say; any contact."""
        end_ms = ep.obs.t_ms + self.step_ms
        contact = False
        while ep.obs.t_ms < end_ms and ep.outcome is None:
            change_ms = ep.rules.next_change_ms()
            until_ms = end_ms if change_ms is None else min(change_ms, end_ms)
            before = ep.obs.pose
            ep.obs = self.sim.advance(until_ms - ep.obs.t_ms, command)
            contact |= ep.obs.contact
            ep.rules.moved(before, ep.obs)
            ep.outcome = ep.rules.outcome
            # as in the runtime, a change that alters the known world is planned around at
            # once, from where the robot is when it happens
            due = change_ms is not None and change_ms <= ep.obs.t_ms
            if due and self._take_changes(ep) and ep.outcome is None:
                self._plan(ep, PLAN_WORLD_CHANGE)
        return contact

    def _take_changes(self, ep: _Episode) -> bool:
        """The changes the rules apply now, applied to the backend; whether to replan."""
        applied, replan = ep.rules.take_changes(ep.obs.pose, ep.obs.t_ms)
        for change in applied:
            self.sim.apply(change)
        return replan

    def _plan(self, ep: _Episode, reason: str) -> None:
        ep.rules.plan(ep.obs.pose, ep.obs.t_ms, reason)
        ep.outcome = ep.rules.outcome
        if ep.outcome == UNREACHABLE:
            # no way to the goal: steer the observation at the goal itself and end the episode
            ep.u_p = sense_checkpoint(
                ep.obs.pose, ep.checkpoints[0], self.robot, ep.rules.sense_rng.standard_normal(2)
            )

    def _sense(self, ep: _Episode) -> bool:
        """Sense the active checkpoint, passing those reached; whether the goal is reached.

        The episode ends at the goal: the policy, not the runtime, stops the wheels.
        """
        active = ep.rules.sense(ep.obs.pose, ep.obs.t_ms)
        ep.u_p = active.u_p
        if active.goal_reached:
            ep.outcome = REACHED
        return active.goal_reached

    # -- what the policy and the user see ---------------------------------------------------

    def _observation(self, ep: _Episode) -> ObsArray:
        ir = np.clip(np.asarray(ep.obs.ir) / self.robot.ir_max_reading, 0.0, 1.0)
        u_p = [
            np.clip(ep.u_p.alpha_rad, -math.pi, math.pi),
            np.clip(ep.u_p.d_m, 0.0, self.max_distance_m),
        ]
        # the float32 bounds round pi outward and the values inward: always within the space
        return np.concatenate([ir, u_p]).astype(np.float32)

    def _info(self, ep: _Episode) -> dict[str, Any]:
        pose = ep.obs.pose
        return {
            "t_ms": ep.obs.t_ms,
            "outcome": ep.outcome,
            "is_success": ep.outcome == REACHED,
            "pose": np.array([pose.x_m, pose.y_m, pose.heading_rad]),
            "checkpoint_index": ep.index,
            "checkpoints_m": ep.checkpoints.copy(),
            "checkpoints_reached": ep.rules.checkpoints_reached,
            "contacts": ep.rules.contacts,
            "replans": ep.rules.replans,
            "world_changes": [c.as_dict() for c in ep.rules.changes],
        }
