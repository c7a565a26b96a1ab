"""Runtime: the paper's asynchronous modules on one event queue (§2.1, §2.5).

Target reaching ticks every ``reach_period_ms`` (1024 ms in the paper), obstacle avoidance
every ``avoid_period_ms`` (128 ms), the planner at start-up and after every world change; the
world's timed changes come when the rules say (a solid waits for the robot to clear it).
Whenever a module emits a command, fusion updates the one motor command the backend holds
until the next event.  Time is integer milliseconds throughout.  What happens between the
modules (the active checkpoint, the goal, replanning, outcomes) is :mod:`hybridnav.runtime.rules`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybridnav.protocols import (
    Fusion,
    ObstacleAvoider,
    Planner,
    Recovery,
    SelfOrganising,
    SensedMap,
    SimBackend,
    TargetReacher,
)
from hybridnav.robot.spec import RobotSpec
from hybridnav.runtime.events import EventKind, EventQueue
from hybridnav.runtime.recorder import EventBlock, Recorder
from hybridnav.runtime.rules import (
    PLAN_NO_PROGRESS,
    PLAN_RECOVERY,
    PLAN_SENSED,
    PLAN_START,
    PLAN_WORLD_CHANGE,
    REACHED,
    TIMEOUT,
    AppliedChange,
    Plan,
    RecoveryRecord,
    RunRules,
    RuntimeSettings,
    avoidance,
)
from hybridnav.signals import STOP, Observation, Pose, RecoveryAction, Stall, egocentric
from hybridnav.world.model import World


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
        changes: every timed change applied, in order, with its scheduled and applied time
            (a change still waiting for the robot at the end is not among them).
        stalls: how often the robot stalled (stayed put, ``runtime.stall_ms``).
        recoveries: the recovery behaviours run, in order.
    """

    outcome: str
    duration_ms: int
    final_pose: Pose
    checkpoints_reached: int
    contacts: int
    path_length_m: float
    plans: tuple[Plan, ...]
    events: EventBlock | None = None
    changes: tuple[AppliedChange, ...] = ()
    stalls: int = 0
    recoveries: tuple[RecoveryRecord, ...] = ()

    @property
    def replans(self) -> int:
        """Plans made after the first (at world changes and when progress stalled)."""
        return max(len(self.plans) - 1, 0)


class Runtime:
    """Runs the hybrid architecture of Fig. 1 on a simulator backend.

    Args:
        sim: the simulator backend.
        planner: produces checkpoints (deliberative module).
        reacher: produces c_p from the active checkpoint (target reaching).
        avoider: produces c_o from the IR readings (obstacle avoidance).
        fusion: combines c_p and c_o into the motor command c (Eq. 10).
        robot: the robot simulated and sensed.
        settings: periods and the rules of a run.
        sensed_map: what the IR readings reveal enters the planner's world (None: the paper's
            planner, which knows only what it is told).
        recovery: what to do when the robot stalls (None: nothing, as in the paper).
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
        sensed_map: SensedMap | None = None,
        recovery: Recovery | None = None,
    ) -> None:
        self.sim = sim
        self.sensed_map = sensed_map
        self.recovery = recovery
        self.planner = planner
        self.reacher = reacher
        self.avoider = avoider
        self.fusion = fusion
        self.robot = robot
        self.settings = settings or RuntimeSettings()
        self.settings.check(sim.substep_ms)
        self.learns = self.settings.learn and isinstance(reacher, SelfOrganising)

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
        run = self.start(world, rng, recorder, start)
        run.advance_to(horizon_ms)
        return run.result()

    def start(
        self,
        world: World,
        rng: np.random.Generator,
        recorder: Recorder | None = None,
        start: Pose | None = None,
    ) -> RuntimeRun:
        """A run at t = 0, to be advanced in as many pieces as wanted (:meth:`RuntimeRun.advance_to`).

        Advancing it to ``t1`` and then to ``t2`` gives the arrays of one run to ``t2``.
        """
        self.settings.check(self.sim.substep_ms, world)
        return RuntimeRun(self, world, rng, recorder, start or world.start)


class RuntimeRun:
    """One run of a :class:`Runtime`: its event queue, its modules' commands and its rules."""

    __slots__ = (
        "_avoid", "_avoid_ms", "_fuse", "_keep", "_observe", "_reach_ms", "_unfused_until_ms", "c_o", "c_p", "last_reach_pose", "motor",
        "now_ms", "obs", "outcome", "queue", "recorder", "rules", "runtime",
    )  # fmt: skip

    def __init__(
        self,
        runtime: Runtime,
        world: World,
        rng: np.random.Generator,
        recorder: Recorder | None,
        start: Pose,
    ) -> None:
        self.runtime = runtime
        sim_rng, sense_rng = rng.spawn(2)
        self._keep = recorder is None
        self.recorder = recorder or Recorder(runtime.robot.n_ir)
        self.obs: Observation = runtime.sim.reset(world, runtime.robot, start, sim_rng)
        self.rules = RunRules(
            runtime.planner, runtime.robot, runtime.settings, world, sense_rng, runtime.sensed_map
        )
        self.c_p = self.c_o = self.motor = STOP
        # looked up once: the event loop runs these a few million times a simulated hour
        self._fuse = runtime.fusion.fuse
        self._avoid = avoidance(runtime.avoider)
        self._avoid_ms = runtime.settings.avoid_period_ms
        self._reach_ms = runtime.settings.reach_period_ms
        self._observe = self.rules.observe if runtime.sensed_map is not None else None
        self._unfused_until_ms = 0
        """a recovery's own command drives the motors, unfused, until then"""
        self.last_reach_pose: Pose | None = None
        self.now_ms = 0
        self.outcome: str | None = None
        """``reached``, ``unreachable`` or ``collided`` once the run has ended (else None)."""
        self.queue = EventQueue()
        # one world event at a time, when the rules next have a change to take or retry
        first_change_ms = self.rules.next_change_ms()
        if first_change_ms is not None:
            self.queue.push(first_change_ms, EventKind.WORLD)
        self.queue.push(0, EventKind.PLANNER, PLAN_START)
        self.queue.push(0, EventKind.REACH)
        self.queue.push(0, EventKind.AVOID)

    def advance_to(self, until_ms: int) -> bool:
        """Run every event before ``until_ms``, then hold the command up to it; whether it ended.

        A run that ends (goal reached and stopped, unreachable, collided) stops there.
        """
        queue, rules, handle, record = self.queue, self.rules, self._handle, self._record
        advance, moved = self.runtime.sim.advance, rules.moved
        while self.outcome is None and queue:
            event = queue.pop()
            if event.t_ms >= until_ms:
                queue.restore(event)  # the next piece starts with it
                break
            if event.t_ms > self.now_ms:
                before = self.obs.pose
                self.obs = advance(event.t_ms - self.now_ms, self.motor)
                moved(before, self.obs)
                self.now_ms = event.t_ms
            if rules.outcome is None:
                handle(event.kind, event.payload)
            record(event.kind)
            if rules.outcome is not None:
                self.outcome = rules.outcome
            elif rules.goal_reached and rules.stopped(self.obs):
                self.outcome = REACHED
        if self.outcome is None and until_ms > self.now_ms:
            self._advance(until_ms - self.now_ms)
            self.now_ms = until_ms
        return self.outcome is not None

    def result(self) -> RunResult:
        """How the run ended (``timeout`` if it has not), with its events if kept in memory."""
        self.recorder.flush()
        rules = self.rules
        return RunResult(
            outcome=self.outcome or TIMEOUT,
            duration_ms=self.now_ms,
            final_pose=self.obs.pose,
            checkpoints_reached=rules.checkpoints_reached,
            contacts=rules.contacts,
            path_length_m=rules.path_length_m,
            plans=tuple(rules.plans),
            events=self.recorder.events() if self._keep else None,
            changes=tuple(rules.changes),
            stalls=rules.stalls,
            recoveries=tuple(rules.recoveries),
        )

    # -- event handling -----------------------------------------------------------------------

    def _advance(self, duration_ms: int) -> None:
        before = self.obs.pose
        self.obs = self.runtime.sim.advance(duration_ms, self.motor)
        self.rules.moved(before, self.obs)

    def _handle(self, kind: int, payload: object) -> None:
        rt, now_ms = self.runtime, self.now_ms
        if kind == EventKind.AVOID:
            obs = self.obs
            self.c_o = self._avoid(obs.ir, self.c_p)
            if now_ms >= self._unfused_until_ms:
                self.motor = self._fuse(self.c_p, self.c_o)
            self.queue.push(now_ms + self._avoid_ms, EventKind.AVOID)
            if self._observe is not None and self._observe(obs.pose, obs.ir, now_ms):
                self.queue.push(now_ms, EventKind.PLANNER, PLAN_SENSED)
        elif kind == EventKind.REACH:
            tick_ms = self._reach(now_ms)
            if now_ms >= self._unfused_until_ms:
                self.motor = self._fuse(self.c_p, self.c_o)
            self.queue.push(tick_ms, EventKind.REACH)
        elif kind == EventKind.PLANNER:
            # a new plan starts from the current pose; the reacher takes it at its next tick
            if not len(self.rules.plan(self.obs.pose, now_ms, str(payload))):
                self.c_p = self.c_o = self.motor = STOP  # no way to the goal: stop here
        else:
            applied, replan = self.rules.take_changes(self.obs.pose, now_ms)
            for change in applied:
                rt.sim.apply(change)
            if replan:
                self.queue.push(now_ms, EventKind.PLANNER, PLAN_WORLD_CHANGE)
            next_ms = self.rules.next_change_ms()
            if next_ms is not None:
                self.queue.push(next_ms, EventKind.WORLD)

    def _reach(self, now_ms: int) -> int:
        """The target-reaching tick: learn from the last move, pick the checkpoint, emit c_p
        (or start a recovery behaviour if the robot has stalled); when the next tick is."""
        rt, rules, pose = self.runtime, self.rules, self.obs.pose
        if rt.learns and self.last_reach_pose is not None and not rules.goal_reached:
            v = egocentric(self.last_reach_pose, pose.xy_m)
            rt.reacher.self_organise(v, self.c_p)  # type: ignore[attr-defined]
        self.last_reach_pose = pose
        u_p = rules.reach_tick(pose, now_ms)
        if u_p is None:
            self.c_p = STOP
            return now_ms + self._reach_ms
        stall = rules.stall(pose, u_p, self.obs.ir, now_ms)
        if stall is not None and rt.recovery is not None:
            action = rt.recovery.recover(stall)
            if action is not None:
                return self._recover(stall, action, now_ms)
        self.c_p = rt.reacher.command(u_p)
        if rules.stalled(u_p.d_m, now_ms):
            self.queue.push(now_ms, EventKind.PLANNER, PLAN_NO_PROGRESS)
        return now_ms + self._reach_ms

    def _recover(self, stall: Stall, action: RecoveryAction, now_ms: int) -> int:
        """Run a recovery behaviour: its command stands in for c_p until it ends (a whole
        number of avoidance periods), when target reaching resumes, after a replan if asked."""
        period = self._avoid_ms
        end_ms = now_ms + max(1, -(-action.duration_ms // period)) * period
        self.rules.recovering(stall, action.behaviour, end_ms - now_ms)
        self.c_p = action.command
        if action.unfused:
            self._unfused_until_ms = end_ms
        self.motor = action.command if action.unfused else self._fuse(self.c_p, self.c_o)
        self._record(EventKind.RECOVERY)
        if action.replan:
            reach_m = self.runtime.robot.radius_m + self.runtime.settings.stall_distance_m
            self.rules.mark_stalled_spot(stall, reach_m)
            self.queue.push(end_ms, EventKind.PLANNER, PLAN_RECOVERY)
        return end_ms

    def _record(self, kind: int) -> None:
        o, c_p, c_o, motor = self.obs, self.c_p, self.c_o, self.motor
        self.recorder.record(
            (
                o.t_ms,
                kind,
                o.pose.x_m,
                o.pose.y_m,
                o.pose.heading_rad,
                o.wheels.left_mps,
                o.wheels.right_mps,
                c_p.left_mps,
                c_p.right_mps,
                c_o.left_mps,
                c_o.right_mps,
                motor.left_mps,
                motor.right_mps,
                self.rules.checkpoint_index,
                len(self.rules.plans) - 1,
                o.contact,
            ),
            o.ir,
        )
