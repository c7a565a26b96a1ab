"""NavigationEnv: one world of the paper as a gymnasium task, the policy in the reacher's place.

The planner, the simulator backend and the runtime's rules are the ones ``hnav run`` builds
(:func:`~hybridnav.envs.config.compose_run_config`): the planner gives checkpoints at reset,
after every world change that alters what it knows, and when the robot stops closing in on its
checkpoint; a checkpoint is passed within ``runtime.checkpoint_tolerance_m`` and the goal
within ``runtime.goal_tolerance_m``, judged on the sensed u_p (the runtime's own
:class:`~hybridnav.runtime.rules.RunRules` that ``hnav run`` follows).  The policy sees what the
paper's two reactive modules see, u_o and u_p, and the wheel encoders, and sends the motor
command c (Fig. 1).

Spaces (float32, the same in every world, :mod:`hybridnav.envs.spaces`): the observation is
the IR readings, the active checkpoint's α and squashed d as sensed (with the robot's noise),
and the wheel speeds, each scaled into [-1, 1]; the action is (v_l, v_r) / c*, held for
``step_ms``; values outside [-1, 1] are clipped.

Reward per step: ``progress_reward_per_m`` x the shortening of the remaining path (the
distance to the active checkpoint plus the plan beyond it; noise-free), minus
``contact_penalty`` if the robot touched a surface during the step, plus ``goal_bonus`` when
the goal is reached.  Termination: the goal reached (``reached``), the planner finding no way
after a world change (``unreachable``), or a contact with ``runtime.stop_on_contact``
(``collided``).  Truncation: simulated time reaching ``horizon_ms`` (``timeout``).

``reset(options=...)`` takes ``start`` ([x, y] or [x, y, heading]), ``goal`` ([x, y]) and
``world`` (a name, a path or a :class:`~hybridnav.world.model.World`); with
``random_start_goal`` every reset draws both from the world's free space.

The world's timed changes happen by the runtime's rule too (a doorway that would close on the
robot waits until it is clear, :meth:`~hybridnav.runtime.rules.RunRules.take_changes`); the
env's :attr:`NavigationEnv.world_changes` lists those applied so far, each with its scheduled
and applied time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from os import PathLike
from typing import Any, SupportsFloat

import numpy as np
import numpy.typing as npt

from hybridnav.envs.base import RobotEnv, as_array, reject_unknown_options
from hybridnav.envs.spaces import AlphaEncoding, ObsArray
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
from hybridnav.world.files import load_world, resolve_world, with_start_goal
from hybridnav.world.geometry import clearance, inside_solid, solid_geometry
from hybridnav.world.model import World

RESET_OPTIONS = ("start", "goal", "world")
RANDOM_ATTEMPTS = 200
"""Draws of a random start and goal before giving up on a world with no room for them."""


def remaining_path_m(pose: Pose, checkpoints: Checkpoints, index: int) -> float:
    """The path left [m]: to checkpoint ``index``, then along the plan to the goal."""
    ahead = checkpoints[index:]
    to_active = math.hypot(ahead[0, 0] - pose.x_m, ahead[0, 1] - pose.y_m)
    return to_active + float(np.sum(np.hypot(*np.diff(ahead, axis=0).T)))


def free_points(
    world: World, rng: np.random.Generator, n: int, clearance_m: float
) -> npt.NDArray[np.float64]:
    """``(k, 2)`` of ``n`` uniform draws in the bounds, those clear of every solid at t = 0 by
    ``clearance_m`` (body and margin); ``k`` may be below ``n``."""
    b = world.bounds
    points = rng.uniform((b.x_min_m, b.y_min_m), (b.x_max_m, b.y_max_m), size=(n, 2))
    geometry = solid_geometry(world)
    bounds_xy = np.array([b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m])
    inside = np.asarray(inside_solid(points, geometry, bounds_xy), dtype=bool)
    free = ~inside & (clearance(points, geometry) >= clearance_m)
    for moving in world.moving_obstacles:
        # off the whole circle it travels: the robot starts and stops where it never passes
        off_path = np.abs(np.hypot(*(points - moving.path.center_m).T) - moving.path.radius_m)
        free &= off_path >= moving.radius_m + clearance_m
    return np.asarray(points[free])


def _moved(world: World, name: str, start: Pose | None, goal_m: Any) -> World:
    """:func:`with_start_goal`, its message naming the reset option ``name``."""
    try:
        return with_start_goal(world, start, goal_m)
    except HybridNavError as err:
        raise HybridNavError(f"options[{name!r}]: {err}") from err


@dataclass(slots=True)
class _Episode:
    """What changes during an episode (the env's other attributes are fixed at construction)."""

    obs: Observation
    rules: RunRules
    u_p: SensoryInput
    outcome: str | None = None
    contact: bool = False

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


class NavigationEnv(RobotEnv):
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
        alpha_encoding: the checkpoint direction as ``angle`` (α / π) or ``sincos``.
        distance_scale_m: the checkpoint distance the observation maps to 1/2.
        random_start_goal: draw the start (and its heading) and the goal from the free space
            at every reset, at least ``min_goal_distance_m`` apart and reachable.
        min_goal_distance_m: the random goal's least distance from the random start.
        free_clearance_m: how far a random start or goal keeps from every solid.
        render_mode: ``None`` or ``"rgb_array"`` (the world, the plan and the robot, drawn with
            matplotlib).
    """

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
        alpha_encoding: AlphaEncoding = "angle",
        distance_scale_m: float = 0.5,
        random_start_goal: bool = False,
        min_goal_distance_m: float = 0.3,
        free_clearance_m: float = 0.04,
        render_mode: str | None = None,
    ) -> None:
        self.progress_reward_per_m = check_number(
            "progress_reward_per_m", progress_reward_per_m, ge=0
        )
        self.contact_penalty = check_number("contact_penalty", contact_penalty, ge=0)
        self.goal_bonus = check_number("goal_bonus", goal_bonus, ge=0)
        if not isinstance(random_start_goal, bool):
            raise HybridNavError(
                f"random_start_goal: must be true or false, got {random_start_goal!r}"
            )
        self.random_start_goal = random_start_goal
        self.min_goal_distance_m = check_number("min_goal_distance_m", min_goal_distance_m, ge=0)
        self.free_clearance_m = check_number("free_clearance_m", free_clearance_m, ge=0)
        super().__init__(world, sim, overrides, alpha_encoding, distance_scale_m, render_mode)
        for key in ("learn", "checkpoint_step_cap"):
            if getattr(self.settings, key):
                # both are rules of the target reacher's tick, which the policy replaces
                raise HybridNavError(
                    f"runtime.{key}: the environment's policy replaces the target reacher, "
                    "whose tick this rule belongs to; leave it at its default"
                )
        self.step_ms = self._checked_period_ms(
            "step_ms", self.settings.avoid_period_ms if step_ms is None else step_ms
        )
        self.horizon_ms = self._checked_horizon_ms(horizon_ms)
        self._worlds: dict[str, World] = {}
        self._episode: _Episode | None = None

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
        """Place the robot at the start at t = 0, plan, and sense the first checkpoint.

        ``seed`` seeds ``self.np_random``, from which the random start and goal and the
        simulator's and the checkpoint sensing's noise generators are drawn: the same seed,
        options and actions give the same episode.  ``options`` may set ``start``, ``goal``
        and ``world`` (see the module docstring); they hold for this episode only.

        Raises:
            HybridNavError: a bad option, naming it; the planner finds no way from the start
                to the goal.
        """
        super().reset(seed=seed)
        options = dict(options or {})
        reject_unknown_options(options, RESET_OPTIONS)
        world = self._episode_world(options)
        sim_rng, sense_rng = self.np_random.spawn(2)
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

    def _episode_world(self, options: Mapping[str, Any]) -> World:
        """This episode's world, start and goal: the options, random draws, or the config's."""
        world = self._world_option(options.get("world"))
        start = options.get("start")
        goal = options.get("goal")
        if self.random_start_goal and (start is None or goal is None):
            return self._random_start_goal(world, start, goal)
        return self._placed(world, start, goal)

    def _world_option(self, value: Any) -> World:
        if value is None:
            return self.initial_world
        if isinstance(value, World):
            return value
        if not isinstance(value, str | PathLike):
            raise HybridNavError(
                f"options['world']: must be a world name, a path or a World, got {value!r}"
            )
        key = str(value)
        if key not in self._worlds:
            try:
                world = load_world(resolve_world(key))
                self.settings.check(self.sim.substep_ms, world)
            except HybridNavError as err:
                raise HybridNavError(f"options['world']: {err}") from err
            self._worlds[key] = world
        return self._worlds[key]

    def _placed(self, world: World, start: Any, goal: Any) -> World:
        """``world`` with the start and goal given (each checked, and named if bad)."""
        if start is not None:
            xy = as_array(start, "start", 2, 3)
            pose = Pose(float(xy[0]), float(xy[1]), float(xy[2]) if len(xy) == 3 else 0.0)
            world = _moved(world, "start", pose, None)
        if goal is not None:
            world = _moved(world, "goal", None, as_array(goal, "goal", 2))
        return world

    def _random_start_goal(self, world: World, start: Any, goal: Any) -> World:
        """A start and goal drawn from the free space (the ones given are kept), reachable."""
        rng = self.np_random
        given_start = None if start is None else as_array(start, "start", 2, 3)
        given_goal = None if goal is None else as_array(goal, "goal", 2)
        for _ in range(RANDOM_ATTEMPTS):
            points = free_points(world, rng, 16, self.robot.radius_m + self.free_clearance_m)
            if len(points) < 2:
                continue
            s = points[0] if given_start is None else given_start[:2]
            far = np.hypot(*(points - s).T) >= self.min_goal_distance_m
            if given_goal is None and not far.any():
                continue
            g = points[np.argmax(far)] if given_goal is None else given_goal
            heading = float(rng.uniform(-math.pi, math.pi))
            if given_start is None or len(given_start) == 2:
                pose_xy = [*s, heading]
            else:
                pose_xy = list(given_start)
            placed = self._placed(world, pose_xy, g)
            plan = self.runtime.planner.plan(placed, placed.start, placed.goal_m)
            if len(plan):
                return placed
        raise HybridNavError(
            f"world: {world.source}: no reachable start and goal {self.min_goal_distance_m} m "
            f"apart found in {RANDOM_ATTEMPTS} draws"
        )

    def step(
        self, action: npt.NDArray[Any]
    ) -> tuple[ObsArray, SupportsFloat, bool, bool, dict[str, Any]]:
        """Hold the wheel speeds ``action`` x c* for ``step_ms``, then sense."""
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
        ep.contact = contact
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

    # -- what varies in length, outside the per-step info -----------------------------------

    @property
    def checkpoints(self) -> Checkpoints:
        """``(k, 2)`` the plan in force [m] (its length changes when the planner replans)."""
        return self._started().checkpoints.copy()

    @property
    def world(self) -> World:
        """The episode's world as it is now (its start, goal and applied changes)."""
        return self._started().rules.world

    @property
    def world_changes(self) -> list[dict[str, Any]]:
        """The timed world changes applied so far, each with its scheduled and applied time."""
        return [c.as_dict() for c in self._started().rules.changes]

    def _started(self) -> _Episode:
        if self._episode is None:
            raise RuntimeError("reset() first")
        return self._episode

    # -- the runtime's rules ----------------------------------------------------------------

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
        return self._encode(ep.obs, ep.u_p)

    def _info(self, ep: _Episode) -> dict[str, Any]:
        """The same keys, types and shapes at every step (vector envs stack them)."""
        pose = ep.obs.pose
        return {
            "t_ms": int(ep.obs.t_ms),
            "outcome": ep.outcome or "",
            "is_success": ep.outcome == REACHED,
            "pose": np.array([pose.x_m, pose.y_m, pose.heading_rad]),
            "goal_m": np.asarray(ep.rules.world.goal_m, dtype=np.float64).copy(),
            "checkpoint_m": np.asarray(ep.checkpoints[ep.index], dtype=np.float64).copy(),
            "checkpoint_index": int(ep.index),
            "n_checkpoints": len(ep.checkpoints),
            "checkpoints_reached": int(ep.rules.checkpoints_reached),
            "contact": bool(ep.contact),
            "contacts": int(ep.rules.contacts),
            "replans": int(ep.rules.replans),
            "world_changes": len(ep.rules.changes),
            "path_length_m": float(ep.rules.path_length_m),
        }
