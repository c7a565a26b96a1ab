"""The rules of a navigation run, in one place (dm_control's ``Task`` beside its ``Physics``).

What the architecture of Fig. 1 does between its modules is written here once: which
checkpoint is active and how the robot senses it (§2.2), when a checkpoint and the goal count
as reached, when the planner is asked again (at the start, after a world change that alters
what it knows, when progress stalls), how contacts count, and how a run ends.  The event-driven
:class:`~hybridnav.runtime.scheduler.Runtime` and the gymnasium environment
(:mod:`hybridnav.envs.navigation`) both drive a :class:`RunRules` and restate none of it; the
§3.1 protocol's compiled training loop (:mod:`hybridnav.trials._kernel`) is the one compiled
copy, held to these rules bit for bit by the parity tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hybridnav.errors import HybridNavError, check_number
from hybridnav.protocols import Planner
from hybridnav.robot.sensing import sense_checkpoint
from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import Checkpoints, Observation, Pose, SensoryInput
from hybridnav.world.model import World, WorldChange

REACHED = "reached"
TIMEOUT = "timeout"
UNREACHABLE = "unreachable"
COLLIDED = "collided"
OUTCOMES = (REACHED, TIMEOUT, UNREACHABLE, COLLIDED)

PLAN_START = "start"
PLAN_WORLD_CHANGE = "world_change"
PLAN_NO_PROGRESS = "no_progress"


@dataclass(frozen=True, slots=True)
class RuntimeSettings:
    """Module periods and the rules of a run.

    Attributes:
        reach_period_ms: target-reaching servo tick (paper: 1024 ms).
        avoid_period_ms: obstacle-avoidance tick (paper: 128 ms).
        checkpoint_tolerance_m: an intermediate checkpoint counts as reached within this.
        goal_tolerance_m: the goal counts as reached within this (paper: 5 mm).
        stop_speed_mps: after the goal is reached the run ends once both wheels are slower.
        learn: call ``self_organise`` on a reacher that can learn, after every move (§2.3).
        checkpoint_step_cap: give up an intermediate checkpoint after this many reach ticks
            toward it and take the next (0: never); §3.1's training presents its random
            targets this way, so an untrained map cannot stall on one.
        no_progress_ms: replan from the current pose when the robot has not come
            ``progress_m`` closer to its checkpoint for this long (0: never).
        progress_m: the approach that counts as progress.
        stop_on_contact: end the run with outcome ``collided`` at the first contact (false:
            count contacts and carry on, as the robot's bumper-less body slides off).
    """

    reach_period_ms: int = 1024
    avoid_period_ms: int = 128
    checkpoint_tolerance_m: float = 0.02
    goal_tolerance_m: float = 0.005
    stop_speed_mps: float = 0.001
    learn: bool = False
    checkpoint_step_cap: int = 0
    no_progress_ms: int = 15360
    progress_m: float = 0.01
    stop_on_contact: bool = False

    def check(self, substep_ms: int, world: World | None = None) -> None:
        """Every period and world-change time must be a positive multiple of the substep."""
        for name in ("reach_period_ms", "avoid_period_ms"):
            value = getattr(self, name)
            check_number(f"runtime.{name}", value, gt=0, integer=True)
            if value % substep_ms:
                raise HybridNavError(
                    f"runtime.{name}={value} is not a multiple of sim.substep_ms={substep_ms}"
                )
        for name in ("checkpoint_tolerance_m", "goal_tolerance_m", "stop_speed_mps"):
            check_number(f"runtime.{name}", getattr(self, name), gt=0)
        check_number("runtime.checkpoint_step_cap", self.checkpoint_step_cap, ge=0, integer=True)
        check_number("runtime.no_progress_ms", self.no_progress_ms, ge=0, integer=True)
        check_number("runtime.progress_m", self.progress_m, gt=0)
        for name in ("learn", "stop_on_contact"):
            if not isinstance(getattr(self, name), bool):
                raise HybridNavError(
                    f"runtime.{name}: must be true or false, got {getattr(self, name)!r}"
                )
        if world is None:
            return
        for i, change in enumerate(world.changes):
            if change.t_ms % substep_ms:
                raise HybridNavError(
                    f"{world.source}: changes[{i}].t_ms={change.t_ms} is not a multiple of "
                    f"sim.substep_ms={substep_ms}"
                )


@dataclass(frozen=True, slots=True, eq=False)
class Plan:
    """Checkpoints ``(K, 2)`` [m] the planner produced at ``t_ms``, and why it was asked.

    ``reason`` is ``start``, ``world_change`` (a timed change altered the known world) or
    ``no_progress`` (the robot stopped closing in on its checkpoint).  An empty plan means
    the planner found the goal unreachable.
    """

    t_ms: int
    checkpoints_m: Checkpoints
    reason: str = "start"


@dataclass(frozen=True, slots=True)
class ActiveCheckpoint:
    """The checkpoint the robot steers to, as sensed, after passing those already reached.

    Attributes:
        index: its index in the plan (the goal's once the goal is reached).
        u_p: its (alpha, d) as the robot senses it.
        passed: checkpoints passed in this sensing, the goal included.
        goal_reached: whether the goal lies within ``goal_tolerance_m``.
    """

    index: int
    u_p: SensoryInput
    passed: int
    goal_reached: bool


def sense_active_checkpoint(
    checkpoints: Checkpoints,
    index: int,
    pose: Pose,
    robot: RobotSpec,
    settings: RuntimeSettings,
    sense_rng: np.random.Generator,
) -> ActiveCheckpoint:
    """Sense checkpoint ``index`` of the plan from ``pose``, passing each one already reached.

    An intermediate checkpoint counts as reached within ``checkpoint_tolerance_m`` and the
    goal (the last one) within ``goal_tolerance_m``, both judged on the sensed distance d.
    Each sensing draws two standard normals from ``sense_rng`` (the u_p noise, §2.2).
    """
    last = len(checkpoints) - 1
    passed = 0
    while True:
        u_p = sense_checkpoint(pose, checkpoints[index], robot, sense_rng.standard_normal(2))
        is_goal = index == last
        tolerance = settings.goal_tolerance_m if is_goal else settings.checkpoint_tolerance_m
        if u_p.d_m >= tolerance:
            return ActiveCheckpoint(index, u_p, passed, goal_reached=False)
        passed += 1
        if is_goal:
            return ActiveCheckpoint(index, u_p, passed, goal_reached=True)
        index += 1


@dataclass(slots=True)
class ProgressWatch:
    """Asks for a new plan when the checkpoint has come no closer for a while.

    Progress is coming ``progress_m`` closer than the best distance so far; without it for
    ``limit_ms`` (0: never) the robot is stalled, and the watch starts over.
    """

    limit_ms: int
    progress_m: float
    best_distance_m: float = math.inf
    since_ms: int = 0

    def restart(self, now_ms: int) -> None:
        """A new checkpoint (or plan) from ``now_ms``: no distance to beat yet."""
        self.best_distance_m = math.inf
        self.since_ms = now_ms

    def stalled(self, d_m: float, now_ms: int) -> bool:
        """Whether the checkpoint, now ``d_m`` away, has come no closer for ``limit_ms``."""
        if not self.limit_ms:
            return False
        if d_m < self.best_distance_m - self.progress_m:
            self.best_distance_m = d_m
            self.since_ms = now_ms
            return False
        if now_ms - self.since_ms >= self.limit_ms:
            self.best_distance_m = d_m
            self.since_ms = now_ms
            return True
        return False


def known_solids_differ(before: World, after: World) -> bool:
    """Whether a change altered what the planner knows (a doorway, a known obstacle)."""
    doors = [d.is_open for d in before.doorways] != [d.is_open for d in after.doorways]
    obstacles = [o.present for o in before.obstacles] != [o.present for o in after.obstacles]
    return doors or obstacles


@dataclass(slots=True, eq=False)
class RunRules:
    """One run's state under the rules: the plans, the active checkpoint, contacts, the outcome.

    A driver (the runtime's event loop, or the gymnasium environment) owns the simulator
    and the modules; it tells the rules what happened (:meth:`moved`, :meth:`world_changed`)
    and asks them what to do (:meth:`plan`, :meth:`reach_tick`, :meth:`sense`,
    :meth:`stalled`, :meth:`stopped`).

    Attributes:
        planner: asked for checkpoints on the known world.
        robot: how checkpoints are sensed.
        settings: tolerances, the step cap, the progress watch, ``stop_on_contact``.
        world: the world as it is now (timed changes applied as they happen).
        sense_rng: the checkpoint sensing's noise (two standard normals per sensing).
        plans: every plan, in order; the last is in force.
        checkpoint_index: the active checkpoint's index in the plan in force.
        checkpoint_ticks: reach ticks spent on the active checkpoint.
        checkpoints_reached: checkpoints passed so far, the goal included.
        goal_reached: whether the goal has been sensed within its tolerance.
        contacts: contacts so far (a contact lasting several observations counts once).
        path_length_m: distance travelled, summed over the observations.
        outcome: ``unreachable`` (an empty plan) or ``collided`` (``stop_on_contact``) once
            the rules end the run; the driver decides ``reached`` and ``timeout``.
    """

    planner: Planner
    robot: RobotSpec
    settings: RuntimeSettings
    world: World
    sense_rng: np.random.Generator
    progress: ProgressWatch = field(init=False)
    plans: list[Plan] = field(default_factory=list)
    checkpoint_index: int = 0
    checkpoint_ticks: int = 0
    checkpoints_reached: int = 0
    goal_reached: bool = False
    contacts: int = 0
    in_contact: bool = False
    path_length_m: float = 0.0
    outcome: str | None = None

    def __post_init__(self) -> None:
        self.progress = ProgressWatch(self.settings.no_progress_ms, self.settings.progress_m)

    @property
    def checkpoints(self) -> Checkpoints:
        """The plan in force (``(0, 2)`` before the first plan or when the goal is unreachable)."""
        return self.plans[-1].checkpoints_m if self.plans else np.zeros((0, 2))

    @property
    def replans(self) -> int:
        """Plans made after the first (at world changes and when progress stalled)."""
        return max(len(self.plans) - 1, 0)

    def moved(self, before: Pose, obs: Observation) -> None:
        """Account for one advance of the simulator: distance, a new contact, its outcome."""
        after = obs.pose
        self.path_length_m += math.hypot(after.x_m - before.x_m, after.y_m - before.y_m)
        if obs.contact and not self.in_contact:
            self.contacts += 1
            if self.settings.stop_on_contact:
                self.outcome = COLLIDED
        self.in_contact = obs.contact

    def world_changed(self, change: WorldChange) -> bool:
        """Apply a timed change to the world; whether the planner must hear of it.

        The driver applies the same change to its simulator backend.
        """
        known_before = self.world.known()
        self.world = self.world.apply(change)
        return known_solids_differ(known_before, self.world.known())

    def plan(self, pose: Pose, now_ms: int, reason: str) -> Checkpoints:
        """Ask the planner from ``pose``; a changed plan starts at its first checkpoint.

        An empty plan (no way to the goal) ends the run as ``unreachable``.
        """
        planned = self.planner.plan(self.world.known(), pose, self.world.goal_m)
        checkpoints = np.asarray(planned, dtype=np.float64).reshape(-1, 2)
        unchanged = bool(self.plans) and np.array_equal(self.plans[-1].checkpoints_m, checkpoints)
        self.plans.append(Plan(now_ms, checkpoints, reason))
        if not len(checkpoints):
            self.outcome = UNREACHABLE
        elif not unchanged:
            self.checkpoint_index = 0
            self.checkpoint_ticks = 0
            self.progress.restart(now_ms)
        return checkpoints

    def sense(self, pose: Pose, now_ms: int) -> ActiveCheckpoint:
        """Sense the active checkpoint from ``pose``, passing those reached (the goal test)."""
        active = sense_active_checkpoint(
            self.checkpoints, self.checkpoint_index, pose, self.robot, self.settings, self.sense_rng
        )
        self.checkpoints_reached += active.passed
        if active.passed:
            self.checkpoint_ticks = 0
            self.progress.restart(now_ms)
        self.checkpoint_index = active.index
        if active.goal_reached:
            self.goal_reached = True
        return active

    def reach_tick(self, pose: Pose, now_ms: int) -> SensoryInput | None:
        """A target-reaching tick: the u_p to steer by, or None (stop) once at the goal.

        A checkpoint given ``checkpoint_step_cap`` ticks is given up for the next; each tick
        that steers counts toward its checkpoint's cap.
        """
        if self.goal_reached or not self.plans:
            return None
        cap = self.settings.checkpoint_step_cap
        if (
            cap
            and self.checkpoint_ticks >= cap
            and self.checkpoint_index < len(self.checkpoints) - 1
        ):
            self.checkpoint_index += 1
            self.checkpoint_ticks = 0
        active = self.sense(pose, now_ms)
        if active.goal_reached:
            return None
        self.checkpoint_ticks += 1
        return active.u_p

    def stalled(self, d_m: float, now_ms: int) -> bool:
        """Whether the active checkpoint, now ``d_m`` away, has stalled: time to replan."""
        return self.progress.stalled(d_m, now_ms)

    def stopped(self, obs: Observation) -> bool:
        """Whether the run is over at the goal: reached, and both wheels below the stop speed."""
        wheels = obs.wheels
        return self.goal_reached and (
            max(abs(wheels.left_mps), abs(wheels.right_mps)) < self.settings.stop_speed_mps
        )
