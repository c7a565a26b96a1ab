"""The rules of a navigation run, in one place (dm_control's ``Task`` beside its ``Physics``).

What the architecture of Fig. 1 does between its modules is written here once: which
checkpoint is active and how the robot senses it (§2.2), when a checkpoint and the goal count
as reached, when a timed world change happens (a solid it adds waits until the robot is out of
its way), when the planner is asked again (at the start, after a world change that alters what
it knows, when progress stalls), how contacts count, and how a run ends.  The event-driven
:class:`~hybridnav.runtime.scheduler.Runtime` and the gymnasium environment
(:mod:`hybridnav.envs.navigation`) both drive a :class:`RunRules` and restate none of it; the
§3.1 protocol's compiled training loop (:mod:`hybridnav.trials._kernel`) is the one compiled
copy, held to these rules bit for bit by the parity tests.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from hybridnav.errors import HybridNavError, check_number
from hybridnav.protocols import ObstacleAvoider, Planner, ReversingAvoider, SensedMap
from hybridnav.robot.sensing import sense_checkpoint
from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import (
    Checkpoints,
    FloatArray,
    Observation,
    Pose,
    SensoryInput,
    Stall,
    WheelSpeeds,
)
from hybridnav.world.geometry import obstacle_gap_m, polygon_gap_m
from hybridnav.world.model import World, WorldChange

REACHED = "reached"
TIMEOUT = "timeout"
UNREACHABLE = "unreachable"
COLLIDED = "collided"
OUTCOMES = (REACHED, TIMEOUT, UNREACHABLE, COLLIDED)

PLAN_START = "start"
PLAN_WORLD_CHANGE = "world_change"
PLAN_NO_PROGRESS = "no_progress"
PLAN_SENSED = "sensed"
PLAN_RECOVERY = "recovery"


@dataclass(frozen=True, slots=True)
class RuntimeSettings:
    """Module periods and the rules of a run.

    Attributes:
        reach_period_ms: target-reaching servo tick (paper: 1024 ms).
        avoid_period_ms: obstacle-avoidance tick (paper: 128 ms).
        checkpoint_tolerance_m: an intermediate checkpoint counts as reached within this
            (the paper's navigation: 0.02 m; 0.03 m reached 99 % of the generated suite's
            runs against 98 %, the EKM no longer circling back to a checkpoint it missed).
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
        change_clearance_m: a timed change that adds a solid (a doorway closing, an obstacle
            appearing) waits while its solid lies within this of the robot's body, and is
            tried again at every obstacle-avoidance tick (:meth:`RunRules.take_changes`).
        stall_ms: the robot is stalled when it has stayed within ``stall_distance_m`` of one
            spot for this long on its way to a checkpoint (0: never); the recovery slot
            decides what happens then.
        stall_distance_m: see ``stall_ms``.
    """

    reach_period_ms: int = 1024
    avoid_period_ms: int = 128
    checkpoint_tolerance_m: float = 0.03
    goal_tolerance_m: float = 0.005
    stop_speed_mps: float = 0.001
    learn: bool = False
    checkpoint_step_cap: int = 0
    no_progress_ms: int = 15360
    progress_m: float = 0.01
    stop_on_contact: bool = False
    change_clearance_m: float = 0.005
    stall_ms: int = 3072
    stall_distance_m: float = 0.02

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
        check_number("runtime.change_clearance_m", self.change_clearance_m, ge=0)
        check_number("runtime.stall_ms", self.stall_ms, ge=0, integer=True)
        check_number("runtime.stall_distance_m", self.stall_distance_m, gt=0)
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

    ``reason`` is ``start``, ``world_change`` (an announced change altered the known world),
    ``no_progress`` (the robot stopped closing in on its checkpoint), ``sensed`` (the sensed
    map found a doorway closed) or ``recovery`` (a recovery behaviour asked).  An empty
    plan means the planner found the goal unreachable.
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


@dataclass(slots=True)
class StallWatch:
    """Says when the robot has stayed within ``distance_m`` of one spot for ``limit_ms``.

    Staying put covers both stalls seen: c_p and c_o cancelling (the robot stands still) and
    the two modules taking turns (it rocks on the spot).  ``count`` is the stalls since the
    robot last passed a checkpoint.
    """

    limit_ms: int
    distance_m: float
    since_ms: int = 0
    anchor: Pose | None = None
    count: int = 0

    def restart(self) -> None:
        """Anchor afresh at the next check (after a recovery)."""
        self.anchor = None

    def stalled(self, pose: Pose, now_ms: int) -> bool:
        """Whether the robot, at ``pose``, has stayed near the anchor for ``limit_ms``."""
        if not self.limit_ms:
            return False
        anchor = self.anchor
        if (
            anchor is None
            or math.hypot(pose.x_m - anchor.x_m, pose.y_m - anchor.y_m) >= self.distance_m
        ):
            self.anchor, self.since_ms = pose, now_ms
            return False
        if now_ms - self.since_ms >= self.limit_ms:
            self.anchor, self.since_ms = pose, now_ms
            return True
        return False


@dataclass(frozen=True, slots=True)
class RecoveryRecord:
    """A recovery behaviour as it ran: started at ``t_ms`` for ``duration_ms``, the
    ``count``-th stall since the last checkpoint (0: the first)."""

    t_ms: int
    behaviour: str
    duration_ms: int
    count: int

    def as_dict(self) -> dict[str, int | str]:
        """JSON-ready."""
        return {
            "t_ms": self.t_ms,
            "behaviour": self.behaviour,
            "duration_ms": self.duration_ms,
            "count": self.count,
        }


def solids_differ(before: World, after: World) -> bool:
    """Whether two states of a world differ in their static solids (a doorway open or closed,
    an obstacle present or not); of the known worlds, whether the planner must hear of it."""
    doors = [d.is_open for d in before.doorways] != [d.is_open for d in after.doorways]
    obstacles = [o.present for o in before.obstacles] != [o.present for o in after.obstacles]
    return doors or obstacles


@dataclass(frozen=True, slots=True)
class AppliedChange:
    """A timed change as it happened: scheduled at ``t_ms``, applied at ``applied_t_ms``.

    The two differ when the change added a solid that the robot stood in the way of
    (:meth:`RunRules.take_changes`).
    """

    t_ms: int
    action: str
    target: str
    applied_t_ms: int

    @property
    def delay_ms(self) -> int:
        """How long the change waited for the robot [ms] (0: applied on time)."""
        return self.applied_t_ms - self.t_ms

    @property
    def change(self) -> WorldChange:
        """The change as the world file schedules it."""
        return WorldChange(self.t_ms, self.action, self.target)  # type: ignore[arg-type]

    def as_dict(self) -> dict[str, int | str]:
        """``t_ms``, ``action``, ``target``, ``applied_t_ms`` and ``delay_ms``, JSON-ready."""
        return {
            "t_ms": self.t_ms,
            "action": self.action,
            "target": self.target,
            "applied_t_ms": self.applied_t_ms,
            "delay_ms": self.delay_ms,
        }


def added_solid_near(world: World, change: WorldChange, xy_m: FloatArray, reach_m: float) -> bool:
    """Whether ``change`` adds to ``world`` a solid that comes within ``reach_m`` of ``xy_m``.

    Closing an open doorway fills its polygon and adding an absent obstacle puts its disc or
    polygon there; opening, removing, and a change that leaves its target as it is add none.
    """
    if change.action == "close":
        for door in world.doorways:
            if door.name == change.target and door.is_open:
                return polygon_gap_m(xy_m, door.polygon_m) < reach_m
    elif change.action == "add":
        for obstacle in world.obstacles:
            if obstacle.name == change.target and not obstacle.present:
                return obstacle_gap_m(xy_m, obstacle) < reach_m
    return False


@dataclass(slots=True, eq=False)
class RunRules:
    """One run's state under the rules: the plans, the active checkpoint, contacts, the outcome.

    A driver (the runtime's event loop, or the gymnasium environment) owns the simulator
    and the modules; it tells the rules what happened (:meth:`moved`) and asks them what to
    do (:meth:`take_changes` at :meth:`next_change_ms`, :meth:`plan`, :meth:`reach_tick`,
    :meth:`sense`, :meth:`stalled`, :meth:`stopped`).

    Attributes:
        planner: asked for checkpoints on the known world.
        robot: how checkpoints are sensed; its body's radius for the world changes.
        settings: tolerances, the step cap, the progress watch, ``stop_on_contact``,
            ``change_clearance_m``.
        world: the world as it is now (timed changes applied as they happen); its
            ``changes`` are the schedule, which :meth:`take_changes` works through.
        sense_rng: the checkpoint sensing's noise (two standard normals per sensing).
        sensed_map: what the robot has sensed (None: the planner knows what it is told).
        belief: the world as the planner was told it: the known part, with the announced
            changes applied as they happened.
        plans: every plan, in order; the last is in force.
        checkpoint_index: the active checkpoint's index in the plan in force.
        checkpoint_ticks: reach ticks spent on the active checkpoint.
        checkpoints_reached: checkpoints passed so far, the goal included.
        goal_reached: whether the goal has been sensed within its tolerance.
        contacts: contacts so far (a contact lasting several observations counts once).
        path_length_m: distance travelled, summed over the observations.
        outcome: ``unreachable`` (an empty plan) or ``collided`` (``stop_on_contact``) once
            the rules end the run; the driver decides ``reached`` and ``timeout``.
        changes: every timed change applied so far, in order, with when it was applied.
        scheduled: timed changes not yet due, in time order.
        waiting: changes that came due but wait for the robot to clear their solid.
        retry_ms: when the waiting changes are tried again (the next avoidance tick).
        stall_watch: says when the robot is stalled.
        stalls: stalls detected so far.
        recoveries: every recovery behaviour run, in order.
    """

    planner: Planner
    robot: RobotSpec
    settings: RuntimeSettings
    world: World
    sense_rng: np.random.Generator
    sensed_map: SensedMap | None = None
    belief: World = field(init=False)
    progress: ProgressWatch = field(init=False)
    stall_watch: StallWatch = field(init=False)
    stalls: int = 0
    recoveries: list[RecoveryRecord] = field(default_factory=list)
    plans: list[Plan] = field(default_factory=list)
    checkpoint_index: int = 0
    checkpoint_ticks: int = 0
    checkpoints_reached: int = 0
    goal_reached: bool = False
    contacts: int = 0
    in_contact: bool = False
    path_length_m: float = 0.0
    outcome: str | None = None
    changes: list[AppliedChange] = field(default_factory=list)
    scheduled: list[WorldChange] = field(init=False)
    waiting: list[WorldChange] = field(default_factory=list)
    retry_ms: int = 0

    def __post_init__(self) -> None:
        self.progress = ProgressWatch(self.settings.no_progress_ms, self.settings.progress_m)
        self.stall_watch = StallWatch(self.settings.stall_ms, self.settings.stall_distance_m)
        self.scheduled = sorted(self.world.changes, key=lambda c: c.t_ms)
        self.belief = self.world.known()
        if self.sensed_map is not None:
            self.sensed_map.reset(self.robot)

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

    def next_change_ms(self) -> int | None:
        """When the driver must next call :meth:`take_changes` (None: no change is left)."""
        if self.waiting:
            return min(self.retry_ms, self.scheduled[0].t_ms) if self.scheduled else self.retry_ms
        return self.scheduled[0].t_ms if self.scheduled else None

    def take_changes(self, pose: Pose, now_ms: int) -> tuple[list[WorldChange], bool]:
        """The timed changes that happen at ``now_ms``, applied to the rules' world; and
        whether the planner must hear of them (an announced change to what it knows).

        The rule: a change comes due at its time.  One that adds a solid (a doorway closing,
        an obstacle appearing) waits while that solid lies within ``change_clearance_m`` of
        the robot's body at ``pose``, so that nothing ever closes on the robot; it is tried
        again at the next obstacle-avoidance tick (and at any other change's time) and applied
        as soon as the robot is clear.  Opening and removing never wait.  A change that comes
        due for a doorway or obstacle whose earlier change is still waiting replaces it (a
        doorway that was to close and open again while the robot stood in it stays open).
        Each applied change is recorded in :attr:`changes` with its delay; the driver applies
        the changes returned to its simulator backend, in order.
        """
        while self.scheduled and self.scheduled[0].t_ms <= now_ms:
            due = self.scheduled.pop(0)
            key = _change_key(due)
            self.waiting = [c for c in self.waiting if _change_key(c) != key]
            self.waiting.append(due)
        if not self.waiting:
            return [], False
        before = self.belief
        reach_m = self.robot.radius_m + self.settings.change_clearance_m
        applied, waiting = [], []
        for change in self.waiting:
            if added_solid_near(self.world, change, pose.xy_m, reach_m):
                waiting.append(change)
                continue
            self.world = self.world.apply(change)
            if change.announced:
                self.belief = self.belief.apply(change)
            self.changes.append(AppliedChange(change.t_ms, change.action, change.target, now_ms))
            applied.append(change)
        self.waiting = waiting
        period = self.settings.avoid_period_ms
        self.retry_ms = (now_ms // period + 1) * period
        return applied, self.belief is not before and solids_differ(before, self.belief)

    def plan(self, pose: Pose, now_ms: int, reason: str) -> Checkpoints:
        """Ask the planner from ``pose``; a changed plan starts at its first checkpoint.

        It plans on :meth:`planning_world`, and on :attr:`belief` alone if that finds no way.
        An empty plan (no way to the goal) ends the run as ``unreachable``.
        """
        planned = self.planner.plan(self.planning_world(now_ms), pose, self.world.goal_m)
        checkpoints = np.asarray(planned, dtype=np.float64).reshape(-1, 2)
        if not len(checkpoints) and self.sensed_map is not None:
            # what was sensed is a hint, never a wall: marks can shut the robot in (a
            # stalled spot, a moving thing seen in a doorway); the goal is unreachable only
            # if the world as told says so
            planned = self.planner.plan(self.belief, pose, self.world.goal_m)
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

    def planning_world(self, now_ms: int) -> World:
        """What the planner plans on: :attr:`belief`, with what the robot has sensed."""
        if self.sensed_map is None:
            return self.belief
        return self.sensed_map.known_world(self.belief, now_ms)

    def observe(self, pose: Pose, ir: FloatArray, now_ms: int) -> bool:
        """Show the sensed map the IR readings at ``pose``; whether the planner must be asked
        again now (a doorway on no announced change found closed)."""
        if self.sensed_map is None or self.goal_reached:
            return False
        return self.sensed_map.observe(self.belief, pose, ir, now_ms)

    def stall(self, pose: Pose, u_p: SensoryInput, ir: FloatArray, now_ms: int) -> Stall | None:
        """A :class:`~hybridnav.signals.Stall` if the robot, steering to the checkpoint at
        ``u_p``, has stayed put for ``stall_ms`` (not at the goal's doorstep: there the last
        few millimetres are small moves)."""
        if u_p.d_m <= 2.0 * self.settings.goal_tolerance_m:
            return None
        watch = self.stall_watch
        if not watch.stalled(pose, now_ms):
            return None
        self.stalls += 1
        watch.count += 1
        return Stall(now_ms, pose, u_p, ir, watch.count - 1)

    def recovering(self, stall: Stall, behaviour: str, duration_ms: int) -> None:
        """A recovery behaviour starts for ``stall``: record it; the watch starts afresh."""
        self.recoveries.append(RecoveryRecord(stall.t_ms, behaviour, duration_ms, stall.count))
        self.stall_watch.restart()

    def mark_stalled_spot(self, stall: Stall, reach_m: float) -> None:
        """Mark on the sensed map the spot ``reach_m`` ahead of where the robot stalled,
        toward its checkpoint: what held it up, whether or not its IR saw anything new."""
        if self.sensed_map is None:
            return
        toward = stall.pose.heading_rad + stall.u_p.alpha_rad
        ahead = stall.pose.xy_m + reach_m * np.array([math.cos(toward), math.sin(toward)])
        self.sensed_map.mark(ahead.reshape(1, 2), stall.t_ms)

    def sense(self, pose: Pose, now_ms: int) -> ActiveCheckpoint:
        """Sense the active checkpoint from ``pose``, passing those reached (the goal test)."""
        active = sense_active_checkpoint(
            self.checkpoints, self.checkpoint_index, pose, self.robot, self.settings, self.sense_rng
        )
        self.checkpoints_reached += active.passed
        if active.passed:
            self.checkpoint_ticks = 0
            self.progress.restart(now_ms)
            self.stall_watch.count = 0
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


def _change_key(change: WorldChange) -> tuple[bool, str]:
    """What a change acts on: a doorway (close, open) or an obstacle (add, remove), by name."""
    return change.action in ("close", "open"), change.target


def avoidance(avoider: ObstacleAvoider) -> Callable[[FloatArray, WheelSpeeds], WheelSpeeds]:
    """c_o from the IR readings and the current c_p: the avoider's reversing response (a
    :class:`~hybridnav.protocols.ReversingAvoider`) while c_p drives backwards, else its
    own.  Resolved once per run: the event loop asks it every avoidance tick."""
    forward = avoider.command
    if not isinstance(avoider, ReversingAvoider):
        return lambda u_o, c_p: forward(u_o)
    backward = avoider.command_reversing

    def command(u_o: FloatArray, c_p: WheelSpeeds) -> WheelSpeeds:
        return backward(u_o) if c_p.left_mps + c_p.right_mps < 0.0 else forward(u_o)

    return command
