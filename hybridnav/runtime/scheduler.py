"""Runtime: the paper's asynchronous modules on one event queue (§2.1, §2.5).

Target reaching ticks every ``reach_period_ms`` (1024 ms in the paper), obstacle avoidance
every ``avoid_period_ms`` (128 ms), the planner at start-up and after every world change.
Whenever a module emits a command, fusion updates the one motor command the backend holds
until the next event.  Time is integer milliseconds throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hybridnav.errors import HybridNavError, check_number
from hybridnav.protocols import (
    Fusion,
    ObstacleAvoider,
    Planner,
    SelfOrganising,
    SimBackend,
    TargetReacher,
)
from hybridnav.robot.sensing import sense_checkpoint
from hybridnav.robot.spec import RobotSpec
from hybridnav.runtime.events import EventKind, EventQueue
from hybridnav.runtime.recorder import EventBlock, Recorder
from hybridnav.signals import (
    STOP,
    Checkpoints,
    Observation,
    Pose,
    SensoryInput,
    WheelSpeeds,
    egocentric,
)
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
    """Module periods and the trial rules.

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
    no_progress_ms: int = 0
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


@dataclass(frozen=True, slots=True, eq=False)
class RunResult:
    """How a run ended, and what it recorded.

    Attributes:
        outcome: ``reached`` (stopped at the goal), ``timeout``, ``unreachable`` (the planner
            found no way; the robot was stopped) or ``collided`` (with ``stop_on_contact``).
        duration_ms: simulated time at the end.
        final_pose: the robot's pose at the end.
        checkpoints_reached: checkpoints passed, the goal included.
        contacts: number of times the robot came into contact with a surface.
        path_length_m: distance travelled (sum over recorded events).
        plans: every plan, in order.
        events: the event rows, when the recorder kept them in memory.
    """

    outcome: str
    duration_ms: int
    final_pose: Pose
    checkpoints_reached: int
    contacts: int
    path_length_m: float
    plans: tuple[Plan, ...]
    events: EventBlock | None = None

    @property
    def replans(self) -> int:
        """Plans made after the first (at world changes and when progress stalled)."""
        return max(len(self.plans) - 1, 0)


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
class _State:
    obs: Observation
    world: World
    progress: ProgressWatch
    c_p: WheelSpeeds = STOP
    c_o: WheelSpeeds = STOP
    motor: WheelSpeeds = STOP
    plans: list[Plan] = field(default_factory=list)
    checkpoint_index: int = 0
    checkpoint_ticks: int = 0
    checkpoints_reached: int = 0
    goal_reached: bool = False
    last_reach_pose: Pose | None = None
    contacts: int = 0
    in_contact: bool = False
    path_length_m: float = 0.0
    outcome: str | None = None


class Runtime:
    """Runs the hybrid architecture of Fig. 1 on a simulator backend.

    Args:
        sim: the simulator backend.
        planner: produces checkpoints (deliberative module).
        reacher: produces c_p from the active checkpoint (target reaching).
        avoider: produces c_o from the IR readings (obstacle avoidance).
        fusion: combines c_p and c_o into the motor command c (Eq. 10).
        robot: the robot simulated and sensed.
        settings: periods and trial rules.
    """

    def __init__(
        self,
        sim: SimBackend,
        planner: Planner,
        reacher: TargetReacher,
        avoider: ObstacleAvoider,
        fusion: Fusion,
        robot: RobotSpec,
        settings: RuntimeSettings | None = None,
    ) -> None:
        self.sim = sim
        self.planner = planner
        self.reacher = reacher
        self.avoider = avoider
        self.fusion = fusion
        self.robot = robot
        self.settings = settings or RuntimeSettings()
        self.settings.check(sim.substep_ms)
        self._learns = self.settings.learn and isinstance(reacher, SelfOrganising)

    def run(
        self,
        world: World,
        rng: np.random.Generator,
        horizon_ms: int,
        recorder: Recorder | None = None,
        start: Pose | None = None,
    ) -> RunResult:
        """Drive from ``start`` (default: the world's) to the world's goal, or until ``horizon_ms``.

        ``rng`` seeds the simulator's and the checkpoint sensing's noise.
        """
        self.settings.check(self.sim.substep_ms, world)
        sim_rng, sense_rng = rng.spawn(2)
        self._sense_rng = sense_rng
        keep = recorder is None
        recorder = recorder or Recorder(self.robot.n_ir)
        obs = self.sim.reset(world, self.robot, start or world.start, sim_rng)
        progress = ProgressWatch(self.settings.no_progress_ms, self.settings.progress_m)
        s = _State(obs=obs, world=world, progress=progress)
        queue = EventQueue()
        for change in world.changes:
            queue.push(change.t_ms, EventKind.WORLD, change)
        queue.push(0, EventKind.PLANNER, PLAN_START)
        queue.push(0, EventKind.REACH)
        queue.push(0, EventKind.AVOID)
        now_ms = 0
        outcome = TIMEOUT
        while queue:
            event = queue.pop()
            if event.t_ms >= horizon_ms:
                break
            if event.t_ms > now_ms:
                self._advance(s, event.t_ms - now_ms)
                now_ms = event.t_ms
            if s.outcome is None:
                self._handle(s, event.kind, event.payload, queue, now_ms)
            self._record(s, recorder, event.kind)
            if s.outcome is not None:
                outcome = s.outcome
                break
            if s.goal_reached and max(abs(s.obs.wheels.left_mps), abs(s.obs.wheels.right_mps)) < (
                self.settings.stop_speed_mps
            ):
                outcome = REACHED
                break
        if outcome == TIMEOUT and horizon_ms > now_ms:
            self._advance(s, horizon_ms - now_ms)
            now_ms = horizon_ms
        recorder.flush()
        return RunResult(
            outcome=outcome,
            duration_ms=now_ms,
            final_pose=s.obs.pose,
            checkpoints_reached=s.checkpoints_reached,
            contacts=s.contacts,
            path_length_m=s.path_length_m,
            plans=tuple(s.plans),
            events=recorder.events() if keep else None,
        )

    # -- event handling -----------------------------------------------------------------------

    def _advance(self, s: _State, duration_ms: int) -> None:
        before = s.obs.pose
        s.obs = self.sim.advance(duration_ms, s.motor)
        s.path_length_m += math.hypot(s.obs.pose.x_m - before.x_m, s.obs.pose.y_m - before.y_m)
        if s.obs.contact and not s.in_contact:
            s.contacts += 1
            if self.settings.stop_on_contact:
                s.outcome = COLLIDED
        s.in_contact = s.obs.contact

    def _handle(
        self, s: _State, kind: int, payload: object, queue: EventQueue, now_ms: int
    ) -> None:
        if kind == EventKind.AVOID:
            s.c_o = self.avoider.command(s.obs.ir)
            s.motor = self.fusion.fuse(s.c_p, s.c_o)
            queue.push(now_ms + self.settings.avoid_period_ms, EventKind.AVOID)
        elif kind == EventKind.REACH:
            self._reach(s, queue, now_ms)
            s.motor = self.fusion.fuse(s.c_p, s.c_o)
            queue.push(now_ms + self.settings.reach_period_ms, EventKind.REACH)
        elif kind == EventKind.PLANNER:
            self._plan(s, str(payload), now_ms)
        else:
            assert isinstance(payload, WorldChange)
            self.sim.apply(payload)
            known_before = s.world.known()
            s.world = s.world.apply(payload)
            if known_solids_differ(known_before, s.world.known()):
                queue.push(now_ms, EventKind.PLANNER, PLAN_WORLD_CHANGE)

    def _plan(self, s: _State, reason: str, now_ms: int) -> None:
        planned = self.planner.plan(s.world.known(), s.obs.pose, s.world.goal_m)
        checkpoints = np.asarray(planned, dtype=np.float64).reshape(-1, 2)
        unchanged = bool(s.plans) and np.array_equal(s.plans[-1].checkpoints_m, checkpoints)
        s.plans.append(Plan(now_ms, checkpoints, reason))
        if not len(checkpoints):
            # no way to the goal: stop where we are and say so
            s.c_p = s.c_o = s.motor = STOP
            s.outcome = UNREACHABLE
        elif not unchanged:
            # a new plan starts from the current pose: its first checkpoint is next, and the
            # target reacher takes it at its next tick
            s.checkpoint_index = 0
            s.checkpoint_ticks = 0
            s.progress.restart(now_ms)

    def _reach(self, s: _State, queue: EventQueue, now_ms: int) -> None:
        """The target-reaching tick: learn from the last move, pick the checkpoint, emit c_p."""
        pose = s.obs.pose
        if self._learns and s.last_reach_pose is not None and not s.goal_reached:
            v = egocentric(s.last_reach_pose, pose.xy_m)
            self.reacher.self_organise(v, s.c_p)  # type: ignore[attr-defined]
        s.last_reach_pose = pose
        if s.goal_reached or not s.plans:
            s.c_p = STOP
            return
        checkpoints = s.plans[-1].checkpoints_m
        cap = self.settings.checkpoint_step_cap
        if cap and s.checkpoint_ticks >= cap and s.checkpoint_index < len(checkpoints) - 1:
            # give up this checkpoint for the next (the §3.1 protocol's random targets)
            s.checkpoint_index += 1
            s.checkpoint_ticks = 0
        active = sense_active_checkpoint(
            checkpoints, s.checkpoint_index, pose, self.robot, self.settings, self._sense_rng
        )
        s.checkpoints_reached += active.passed
        if active.passed:
            s.checkpoint_ticks = 0
            s.progress.restart(now_ms)
        s.checkpoint_index = active.index
        if active.goal_reached:
            s.goal_reached = True
            s.c_p = STOP
            return
        s.c_p = self.reacher.command(active.u_p)
        s.checkpoint_ticks += 1
        if s.progress.stalled(active.u_p.d_m, now_ms):
            queue.push(now_ms, EventKind.PLANNER, PLAN_NO_PROGRESS)

    def _record(self, s: _State, recorder: Recorder, kind: int) -> None:
        o = s.obs
        recorder.record(
            (
                o.t_ms,
                kind,
                o.pose.x_m,
                o.pose.y_m,
                o.pose.heading_rad,
                o.wheels.left_mps,
                o.wheels.right_mps,
                s.c_p.left_mps,
                s.c_p.right_mps,
                s.c_o.left_mps,
                s.c_o.right_mps,
                s.motor.left_mps,
                s.motor.right_mps,
                s.checkpoint_index,
                len(s.plans) - 1,
                o.contact,
            ),
            o.ir,
        )


def known_solids_differ(before: World, after: World) -> bool:
    """Whether a change altered what the planner knows (a doorway, a known obstacle)."""
    doors = [d.is_open for d in before.doorways] != [d.is_open for d in after.doorways]
    obstacles = [o.present for o in before.obstacles] != [o.present for o in after.obstacles]
    return doors or obstacles
