"""ReachingEnv: the paper's §3.1 target-reaching test as a gymnasium task.

The robot starts at rest at the origin of the obstacle-free field, facing +x, and is given
``targets_per_episode`` random targets in turn, uniform over a disc of ``target_disc_radius_m``
(the protocol's test disc, 0.5 m), each from where it stopped for the last.  Each step holds
the action for one target-reaching tick (1.024 s by default, the period the EKM commands at).

A target ends by the protocol's rules (:class:`~hybridnav.trials.protocol.ProtocolSettings`),
checked after every step: when its stop rule fires (``coast``: the point where the robot
would come to rest if told 0 now is within ``stop_radius_m`` of the sensed target), when the
robot has stopped by itself (told, and both wheels, slower than ``stop_speed_mps``: the policy
came to rest), or after ``step_cap`` steps (capped).  The robot then coasts with c = 0 until it is at
rest, and the distance to the target at rest is its positioning error epsilon_i (Eq. 11).  The episode
ends after its last target: terminated, or truncated if the step cap ended it.

The env keeps each target's outcomes as the protocol's test does (:meth:`ReachingEnv.outcomes`):
E, P(epsilon) and T(epsilon) come from :class:`~hybridnav.trials.assessment.ReachingMetrics`,
the functions ``hnav eval`` reports with.

Reward per step: ``progress_reward_per_m`` x the metres the distance to the target shrank,
minus ``time_penalty``; at a target's end, minus ``rest_penalty_per_m`` x epsilon_i.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from os import PathLike
from typing import Any, SupportsFloat

import numpy as np
import numpy.typing as npt

from hybridnav.envs.base import RobotEnv, as_array, reject_unknown_options
from hybridnav.envs.spaces import AlphaEncoding, ObsArray
from hybridnav.errors import HybridNavError, check_number
from hybridnav.robot.sensing import sense_checkpoint
from hybridnav.signals import STOP, FloatArray, Observation, Pose, SensoryInput
from hybridnav.trials.assessment import ApproachTracker, ReachingMetrics, TargetOutcomes
from hybridnav.trials.protocol import (
    DEFAULT_EPSILONS_M,
    STOP_RULES,
    disc_targets,
    stop_rule_fires,
)
from hybridnav.world.files import with_start_goal

RESET_OPTIONS = ("start", "targets")
REDRAWS = 100
"""Draws of random targets a reset makes before refusing a disc that leaves nothing to do."""
COAST_CHUNKS = 256
"""Avoidance periods a robot may coast to rest for (33 s: the lag decays long before)."""
ORIGIN = Pose(0.0, 0.0, 0.0)


def check_reaching_rules(
    *,
    step_cap: int,
    target_disc_radius_m: float,
    stop_rule: str,
    stop_radius_m: float,
    stop_speed_mps: float,
    success_tolerance_m: float,
    progress_reward_per_m: float,
    time_penalty: float,
    rest_penalty_per_m: float,
    epsilons_m: Sequence[float],
) -> FloatArray:
    """Check the reaching task's rules and reward (one message per field); the epsilons."""
    check_number("step_cap", step_cap, ge=1, integer=True)
    for name, value in (
        ("target_disc_radius_m", target_disc_radius_m),
        ("stop_radius_m", stop_radius_m),
        ("stop_speed_mps", stop_speed_mps),
        ("success_tolerance_m", success_tolerance_m),
    ):
        check_number(name, value, gt=0)
    for name, value in (
        ("progress_reward_per_m", progress_reward_per_m),
        ("time_penalty", time_penalty),
        ("rest_penalty_per_m", rest_penalty_per_m),
    ):
        check_number(name, value, ge=0)
    if stop_rule not in STOP_RULES:
        raise HybridNavError(
            f"stop_rule: must be one of {', '.join(STOP_RULES)}, got {stop_rule!r}"
        )
    eps = np.asarray(epsilons_m, dtype=np.float64).reshape(-1)
    if not len(eps) or np.any(~np.isfinite(eps) | (eps <= 0)) or np.any(np.diff(eps) <= 0):
        raise HybridNavError(f"epsilons_m: must be positive and increasing, got {epsilons_m!r}")
    return eps


MAX_TARGETS = 10_000
"""The most targets one episode takes (``options["targets"]``)."""


def _targets_option(value: Any) -> FloatArray:
    """``options["targets"]``: up to :data:`MAX_TARGETS` finite points ``[x, y]``, as a
    ``(k, 2)`` array, named if they are not."""
    try:
        flat = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        flat = np.empty(0)
    if not 0 < flat.size <= 2 * MAX_TARGETS or flat.size % 2 or not np.all(np.isfinite(flat)):
        raise HybridNavError(
            f"options['targets']: expected 1 to {MAX_TARGETS} finite points [x, y], got {value!r}"
        )
    return flat.reshape(-1, 2)


@dataclass(slots=True)
class _Target:
    """One target: its approach, tracked every avoidance period as the protocol's test does,
    the steps commanded toward it and the path driven."""

    xy_m: FloatArray
    leg_m: float
    approach: ApproachTracker
    ticks: int = 0
    path_m: float = 0.0


@dataclass(slots=True)
class _Episode:
    obs: Observation
    targets_m: FloatArray
    u_p: SensoryInput = field(default_factory=lambda: SensoryInput(0.0, 0.0))
    index: int = 0
    target: _Target | None = None
    done: list[tuple[float, float, FloatArray, int, bool, float, float]] = field(
        default_factory=list
    )
    over: bool = False
    capped_last: bool = False


class ReachingEnv(RobotEnv):
    """§3.1's target reaching: random targets in the open field, each until the robot stops.

    See the module docstring for the rules.

    Args:
        world: an obstacle-free world (default ``open_field``, the protocol's).
        sim: as for :class:`~hybridnav.envs.navigation.NavigationEnv`.
        overrides: as for ``NavigationEnv``.
        targets_per_episode: targets given in turn before the episode ends (the protocol's
            test: 50).
        target_disc_radius_m: targets are uniform over a disc of this radius about the origin.
        step_ms: how long each action is held; default ``runtime.reach_period_ms`` (1024 ms).
        step_cap: a target ends after this many steps (the protocol's ``test_step_cap``).
        stop_rule: the protocol's stop rule (``coast`` or ``radius``).
        stop_radius_m: the stop rule's radius.
        stop_speed_mps: the robot is at rest once told, and both wheels are, slower than this.
        epsilons_m: the epsilons P and T are reported for.
        progress_reward_per_m: reward per metre the distance to the target shrinks.
        time_penalty: subtracted at every step.
        rest_penalty_per_m: subtracted per metre of epsilon_i when a target ends.
        success_tolerance_m: an episode is a success if every target's epsilon_i is below this.
        alpha_encoding: as for ``NavigationEnv``.
        distance_scale_m: as for ``NavigationEnv``.
        render_mode: as for ``NavigationEnv``.
    """

    def __init__(
        self,
        world: str | PathLike[str] | None = "open_field",
        sim: str | Mapping[str, Any] | None = None,
        overrides: Sequence[str] = (),
        targets_per_episode: int = 1,
        target_disc_radius_m: float = 0.5,
        step_ms: int | None = None,
        step_cap: int = 50,
        stop_rule: str = "coast",
        stop_radius_m: float = 0.002,
        stop_speed_mps: float = 0.001,
        epsilons_m: Sequence[float] = DEFAULT_EPSILONS_M,
        progress_reward_per_m: float = 10.0,
        time_penalty: float = 0.05,
        rest_penalty_per_m: float = 100.0,
        success_tolerance_m: float = 0.005,
        alpha_encoding: AlphaEncoding = "angle",
        distance_scale_m: float = 0.5,
        render_mode: str | None = None,
    ) -> None:
        check_number("targets_per_episode", targets_per_episode, ge=1, integer=True)
        eps = check_reaching_rules(
            step_cap=step_cap,
            target_disc_radius_m=target_disc_radius_m,
            stop_rule=stop_rule,
            stop_radius_m=stop_radius_m,
            stop_speed_mps=stop_speed_mps,
            success_tolerance_m=success_tolerance_m,
            progress_reward_per_m=progress_reward_per_m,
            time_penalty=time_penalty,
            rest_penalty_per_m=rest_penalty_per_m,
            epsilons_m=epsilons_m,
        )
        super().__init__(world, sim, overrides, alpha_encoding, distance_scale_m, render_mode)
        if self.initial_world.moving_obstacles or self.initial_world.changes:
            raise HybridNavError(
                f"world: {self.initial_world.source}: the reaching test's world must not have "
                "moving obstacles or timed changes"
            )
        self.targets_per_episode = int(targets_per_episode)
        self.target_disc_radius_m = float(target_disc_radius_m)
        self.step_ms = self._checked_period_ms(
            "step_ms", self.settings.reach_period_ms if step_ms is None else step_ms
        )
        self.chunk_ms = self.settings.avoid_period_ms
        if self.step_ms % self.chunk_ms:
            raise HybridNavError(
                f"step_ms={self.step_ms} is not a multiple of runtime.avoid_period_ms={self.chunk_ms}"
            )
        # T(epsilon) counts reach ticks, whatever the env's step
        self.chunks_per_tick = self.settings.reach_period_ms // self.chunk_ms
        self.step_cap = int(step_cap)
        self.stop_rule = stop_rule
        self.stop_radius_m = float(stop_radius_m)
        self.stop_speed_mps = float(stop_speed_mps)
        self.epsilons_m = eps
        self.progress_reward_per_m = float(progress_reward_per_m)
        self.time_penalty = float(time_penalty)
        self.rest_penalty_per_m = float(rest_penalty_per_m)
        self.success_tolerance_m = float(success_tolerance_m)
        from hybridnav.sim.kinematic import packed_robot

        self._packed_robot = packed_robot(self.robot, "slide")
        self._sense_rng = np.random.default_rng()
        self._episode: _Episode | None = None

    # -- gymnasium API ----------------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsArray, dict[str, Any]]:
        """At rest at the origin facing +x (or ``options["start"]``), with new random targets.

        ``options["targets"]`` ``(k, 2)`` gives the episode's targets instead (e.g. the
        protocol's test targets), ``options["start"]`` ``[x, y(, heading)]`` the start pose.
        """
        super().reset(seed=seed)
        options = dict(options or {})
        reject_unknown_options(options, RESET_OPTIONS)
        given = "targets" in options
        targets = _targets_option(options["targets"]) if given else self._draw_targets()
        start = ORIGIN
        if "start" in options:
            xy = as_array(options["start"], "start", 2, 3)
            start = Pose(float(xy[0]), float(xy[1]), float(xy[2]) if len(xy) == 3 else 0.0)
        world = self.initial_world
        try:
            world = with_start_goal(world, start, None)
            for t in targets:
                with_start_goal(world, None, t)
        except HybridNavError as err:
            raise HybridNavError(f"options: {err}") from err
        sim_rng, self._sense_rng = self.np_random.spawn(2)
        obs = self.sim.reset(world, self.robot, start, sim_rng)
        for draw in range(REDRAWS + 1):
            ep = _Episode(obs, targets)
            self._episode = ep
            self._begin(ep, np.asarray(start.xy_m, dtype=np.float64))
            if not ep.over:
                return self._encode(ep.obs, ep.u_p), self._info(ep, ended=None, contact=False)
            # every target ended before a step (each within the stop radius of the start):
            # an episode must begin with something to do
            if given:
                raise HybridNavError(
                    "options['targets']: the stop rule ends every target at the start; "
                    "give one farther than stop_radius_m"
                )
            if draw < REDRAWS:
                targets = self._draw_targets()
        raise HybridNavError(
            f"target_disc_radius_m: {REDRAWS} draws of targets all ended at the start "
            "(the disc lies within the stop radius)"
        )

    def _draw_targets(self) -> FloatArray:
        return disc_targets(self.np_random, self.targets_per_episode, self.target_disc_radius_m)

    def step(
        self, action: npt.NDArray[Any]
    ) -> tuple[ObsArray, SupportsFloat, bool, bool, dict[str, Any]]:
        """Hold ``action`` x c* for ``step_ms``; end the target if the protocol's rules say."""
        ep = self._episode
        if ep is None:
            raise RuntimeError("step() before reset()")
        if ep.over or ep.target is None:
            raise RuntimeError("step() after the episode ended; call reset()")
        command = self._command(action)
        target = ep.target
        before_m = self._distance_m(ep)
        target.ticks += 1
        contact = self._hold(ep, command, self.step_ms // self.chunk_ms)
        after_m = self._distance_m(ep)
        reward = self.progress_reward_per_m * (before_m - after_m) - self.time_penalty
        self._sense(ep)
        ended = None
        wheels = ep.obs.wheels
        # at rest: told to stop, and stopped (a reversal passes through 0 without either)
        at_rest = (
            max(
                abs(wheels.left_mps),
                abs(wheels.right_mps),
                abs(command.left_mps),
                abs(command.right_mps),
            )
            < self.stop_speed_mps
        )
        stopped = at_rest or self._stop_fires(ep)
        if stopped or target.ticks >= self.step_cap:
            ended = self._end(ep, capped=not stopped)
            reward -= self.rest_penalty_per_m * ended
            self._next(ep)
        terminated = ep.over and not ep.capped_last
        truncated = ep.over and ep.capped_last
        return (
            self._encode(ep.obs, ep.u_p),
            float(reward),
            terminated,
            truncated,
            self._info(ep, ended, contact),
        )

    def render(self) -> npt.NDArray[np.uint8] | None:
        """An RGB frame ``(H, W, 3)`` of the field, the target and the robot (``rgb_array``)."""
        if self.render_mode is None:
            return None
        ep = self._episode
        if ep is None:
            raise RuntimeError("render() before reset()")
        from hybridnav.envs.render import draw_frame

        ahead = ep.targets_m[min(ep.index, len(ep.targets_m) - 1) :]
        return draw_frame(self.initial_world, ep.obs.pose, ahead, self.robot.radius_m)

    # -- the protocol's rules ---------------------------------------------------------------

    def _begin(self, ep: _Episode, previous_m: FloatArray) -> None:
        """Give target ``ep.index``; end it at once while the stop rule already holds."""
        while ep.index < len(ep.targets_m):
            xy = ep.targets_m[ep.index]
            approach = ApproachTracker(
                self._distance_m(ep, xy), self.epsilons_m, self.chunks_per_tick
            )
            ep.target = _Target(xy, float(np.hypot(*(xy - previous_m))), approach)
            self._sense(ep)
            if not self._stop_fires(ep):
                return
            self._end(ep, capped=False)
            previous_m = xy
            ep.index += 1
        ep.over = True

    def _next(self, ep: _Episode) -> None:
        assert ep.target is not None
        previous = ep.target.xy_m
        ep.index += 1
        self._begin(ep, previous)

    def _distance_m(self, ep: _Episode, xy_m: FloatArray | None = None) -> float:
        xy = ep.target.xy_m if xy_m is None and ep.target is not None else xy_m
        assert xy is not None
        pose = ep.obs.pose
        return math.hypot(float(xy[0]) - pose.x_m, float(xy[1]) - pose.y_m)

    def _sense(self, ep: _Episode) -> None:
        assert ep.target is not None
        ep.u_p = sense_checkpoint(
            ep.obs.pose, ep.target.xy_m, self.robot, self._sense_rng.standard_normal(2)
        )

    def _stop_fires(self, ep: _Episode) -> bool:
        """The protocol's stop rule on the sensed target (checked before each tick)."""
        w = ep.obs.wheels
        return stop_rule_fires(
            self.stop_rule,
            ep.u_p.alpha_rad,
            ep.u_p.d_m,
            w.left_mps,
            w.right_mps,
            self._packed_robot,
            self.stop_radius_m,
        )

    def _hold(self, ep: _Episode, command: Any, chunks: int) -> bool:
        assert ep.target is not None
        contact = False
        for _ in range(chunks):
            before = ep.obs.pose
            ep.obs = self.sim.advance(self.chunk_ms, command)
            contact |= ep.obs.contact
            after = ep.obs.pose
            ep.target.path_m += math.hypot(after.x_m - before.x_m, after.y_m - before.y_m)
            ep.target.approach.track(self._distance_m(ep))
        return contact

    def _end(self, ep: _Episode, capped: bool) -> float:
        """Coast to rest and record the target; its epsilon_i [m]."""
        target = ep.target
        assert target is not None
        for _ in range(COAST_CHUNKS):
            w = ep.obs.wheels
            if max(abs(w.left_mps), abs(w.right_mps)) < self.stop_speed_mps:
                break
            self._hold(ep, STOP, 1)
        final_m = self._distance_m(ep)
        ep.done.append(
            (
                final_m,
                target.approach.best_m,
                target.approach.first_steps.copy(),
                target.ticks,
                capped,
                target.leg_m,
                target.path_m,
            )
        )
        ep.capped_last = capped
        return final_m

    # -- what the user reads ----------------------------------------------------------------

    def outcomes(self) -> TargetOutcomes:
        """The episode's ended targets as the protocol's test records them."""
        done = self._episode.done if self._episode is not None else []
        out = TargetOutcomes.empty(len(done), len(self.epsilons_m))
        for i, (final, best, first, ticks, capped, leg, _) in enumerate(done):
            out.final_m[i], out.closest_m[i], out.first_steps[i] = final, best, first
            out.ticks[i], out.capped[i], out.legs_m[i] = ticks, float(capped), leg
        return out

    def path_lengths_m(self) -> FloatArray:
        """How far the robot drove for each ended target [m] (sampled every 128 ms)."""
        done = self._episode.done if self._episode is not None else []
        return np.array([d[6] for d in done], dtype=np.float64)

    def metrics(self) -> ReachingMetrics:
        """E, P(epsilon), T(epsilon) and the capped fraction of the episode's ended targets."""
        return ReachingMetrics.of([self.outcomes()])

    def _info(self, ep: _Episode, ended: float | None, contact: bool) -> dict[str, Any]:
        """The same keys, types and shapes at every step (vector envs stack them)."""
        target = ep.target
        pose = ep.obs.pose
        finals = [d[0] for d in ep.done]
        success = ep.over and all(f < self.success_tolerance_m for f in finals)
        return {
            "t_ms": int(ep.obs.t_ms),
            "pose": np.array([pose.x_m, pose.y_m, pose.heading_rad]),
            "target_m": np.asarray(target.xy_m if target is not None else (0.0, 0.0)).copy(),
            "target_index": int(ep.index),
            "targets_done": len(ep.done),
            "target_ended": ended is not None,
            # the last ended target's (0 before any): no NaN, so equal steps compare equal
            "positioning_error_m": float(ep.done[-1][0]) if ep.done else 0.0,
            "capped": bool(ep.done[-1][4]) if ep.done else False,
            "contact": bool(contact),
            "is_success": bool(success),
        }
