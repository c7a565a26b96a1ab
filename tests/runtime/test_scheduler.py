"""Runtime: event counts and order, fusion per emission, periods, seeds, changes, learning."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from hybridnav.control.avoid import NoAvoider
from hybridnav.control.classic import ClassicReacher
from hybridnav.control.fusion import WeightedFusion, fuse_weighted
from hybridnav.errors import HybridNavError
from hybridnav.plan.waypoints import WaypointsPlanner
from hybridnav.robot.spec import RobotSpec
from hybridnav.runtime.events import EventKind
from hybridnav.runtime.recorder import EventBlock, Recorder
from hybridnav.runtime.rules import REACHED, TIMEOUT, RuntimeSettings
from hybridnav.runtime.scheduler import Runtime
from hybridnav.signals import FloatArray, Pose, SensoryInput, WheelSpeeds, egocentric
from hybridnav.sim.kinematic import KinematicBackend
from hybridnav.world.files import load_world, resolve_world
from hybridnav.world.geometry import box_polygon, clearance, inside_solid, solid_geometry
from hybridnav.world.model import Bounds, Doorway, Wall, World, WorldChange

HORIZON_MS = 10240
FIELDS = ("t_ms", "event", "pose", "wheels", "c_p", "c_o", "c", "ir", "checkpoint_index",
          "plan_index", "contact")  # fmt: skip
BETA = 0.7


class CountingFusion:
    """WeightedFusion that counts its calls."""

    def __init__(self, beta: float = BETA) -> None:
        self.inner = WeightedFusion(beta)
        self.calls: list[tuple[WheelSpeeds, WheelSpeeds]] = []

    def fuse(self, c_p: WheelSpeeds, c_o: WheelSpeeds) -> WheelSpeeds:
        self.calls.append((c_p, c_o))
        return self.inner.fuse(c_p, c_o)


class SwerveAvoider:
    """A non-zero c_o that depends on the IR readings, so fusion has two inputs."""

    def command(self, u_o: FloatArray) -> WheelSpeeds:
        bias = 1e-5 * float(np.sum(u_o))
        return WheelSpeeds(0.02 + bias, -0.01 - bias)


class LearningReacher(ClassicReacher):
    """A ClassicReacher that records what ``self_organise`` is told."""

    def __init__(self) -> None:
        super().__init__()
        self.lessons: list[tuple[SensoryInput, WheelSpeeds]] = []

    def self_organise(self, v: SensoryInput, c_p: WheelSpeeds) -> None:
        self.lessons.append((v, c_p))


def open_world(**parts: object) -> World:
    """A 3 m x 3 m arena; the goal is 2.4 m away, further than c* covers in the horizon."""
    return World(
        name="open",
        bounds=Bounds(0.0, 0.0, 3.0, 3.0),
        start=Pose(0.3, 1.5, 0.0),
        goal_m=np.array([2.7, 1.5]),
        **parts,  # type: ignore[arg-type]
    )


def door_world(change_t_ms: int) -> World:
    """The open arena split at x = 2 by a wall with doorway ``gate``, closing at ``change_t_ms``."""
    walls = (
        Wall(box_polygon(np.array([2.0, 0.6]), np.array([0.01, 1.2]))),
        Wall(box_polygon(np.array([2.0, 2.4]), np.array([0.01, 1.2]))),
    )
    gate = Doorway(
        name="gate",
        polygon_m=box_polygon(np.array([2.0, 1.5]), np.array([0.01, 0.6])),
        center_m=np.array([2.0, 1.5]),
        width_m=0.6,
    )
    return open_world(
        walls=walls, doorways=(gate,), changes=(WorldChange(change_t_ms, "close", "gate"),)
    )


def make_runtime(
    sim: KinematicBackend | None = None,
    reacher: ClassicReacher | None = None,
    avoider: object = None,
    fusion: object = None,
    robot: RobotSpec | None = None,
    settings: RuntimeSettings | None = None,
) -> Runtime:
    return Runtime(
        sim or KinematicBackend(),
        WaypointsPlanner(),
        reacher or ClassicReacher(),
        avoider or SwerveAvoider(),  # type: ignore[arg-type]
        fusion or CountingFusion(),  # type: ignore[arg-type]
        robot or RobotSpec(),
        settings,
    )


def events_of(
    runtime: Runtime, world: World, seed: int, horizon_ms: int = HORIZON_MS
) -> EventBlock:
    result = runtime.run(world, np.random.default_rng(seed), horizon_ms)
    assert result.events is not None
    return result.events


def assert_same_events(a: EventBlock, b: EventBlock) -> None:
    assert len(a) == len(b)
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype, name
        assert np.array_equal(x, y), name


# -- events ------------------------------------------------------------------------------------


def test_reach_fires_10_times_and_avoid_80_times() -> None:
    events = events_of(make_runtime(), open_world(), seed=0)
    kinds = events.event
    assert set(np.unique(kinds)) <= {int(k) for k in EventKind}
    assert np.sum(kinds == EventKind.REACH) == 10
    assert np.sum(kinds == EventKind.AVOID) == 80
    assert np.sum(kinds == EventKind.PLANNER) == 1
    assert np.sum(kinds == EventKind.WORLD) == 0
    np.testing.assert_array_equal(events.t_ms[kinds == EventKind.REACH], np.arange(10) * 1024)
    np.testing.assert_array_equal(events.t_ms[kinds == EventKind.AVOID], np.arange(80) * 128)


def test_events_run_in_deterministic_order() -> None:
    events = events_of(make_runtime(), open_world(), seed=0)
    t, kinds = events.t_ms, events.event.astype(int)
    assert np.all(np.diff(t) >= 0)
    same_time = np.diff(t) == 0
    assert np.all(np.diff(kinds)[same_time] > 0)  # kinds ascending at equal times
    assert list(kinds[t == 0]) == [EventKind.PLANNER, EventKind.REACH, EventKind.AVOID]
    assert list(kinds[t == 1024]) == [EventKind.REACH, EventKind.AVOID]
    assert t.dtype == np.int64


def test_fusion_runs_once_per_emission_and_c_is_recorded() -> None:
    fusion = CountingFusion()
    events = events_of(make_runtime(fusion=fusion), open_world(), seed=0)
    assert len(fusion.calls) == 90  # 10 reach + 80 avoid emissions
    emitted = events.event != EventKind.PLANNER
    for (c_p, c_o), row_p, row_o in zip(
        fusion.calls, events.c_p[emitted], events.c_o[emitted], strict=True
    ):
        np.testing.assert_array_equal(row_p, c_p.as_array())
        np.testing.assert_array_equal(row_o, c_o.as_array())
    for c_p, c_o, c in zip(events.c_p, events.c_o, events.c, strict=True):
        expected = fuse_weighted(WheelSpeeds(*c_p), WheelSpeeds(*c_o), BETA)
        np.testing.assert_array_equal(c, expected.as_array())
    # both modules really contributed
    assert np.any(events.c_p != 0.0)
    assert np.any(events.c_o != 0.0)


def test_the_fused_command_is_what_the_wheels_get() -> None:
    # noise off and the accel model: the wheels settle on c exactly within one avoid period
    robot = RobotSpec(noise=False, motor_model="accel", max_accel_mps2=100.0)
    events = events_of(make_runtime(robot=robot), open_world(), seed=0)
    avoid = np.flatnonzero(events.event == EventKind.AVOID)
    np.testing.assert_allclose(events.wheels[avoid[1:]], events.c[avoid[:-1]], atol=1e-12)


def test_period_not_a_multiple_of_substep_raises() -> None:
    settings = RuntimeSettings(avoid_period_ms=100)
    with pytest.raises(HybridNavError, match=r"runtime\.avoid_period_ms") as err:
        make_runtime(settings=settings)
    assert "sim.substep_ms" in str(err.value)
    with pytest.raises(HybridNavError, match=r"runtime\.reach_period_ms"):
        make_runtime(settings=RuntimeSettings(reach_period_ms=1000), sim=KinematicBackend(16))
    make_runtime(settings=RuntimeSettings(reach_period_ms=1000, avoid_period_ms=100),
                 sim=KinematicBackend(4))  # fmt: skip


def test_world_change_off_the_substep_is_rejected() -> None:
    runtime = make_runtime()
    with pytest.raises(HybridNavError, match=r"changes\[0\]\.t_ms=1001") as err:
        runtime.run(door_world(1001), np.random.default_rng(0), HORIZON_MS)
    assert "sim.substep_ms" in str(err.value)


def test_same_seed_same_events_different_seed_different_poses() -> None:
    world = open_world()
    a = events_of(make_runtime(), world, seed=7)
    b = events_of(make_runtime(), world, seed=7)
    c = events_of(make_runtime(), world, seed=8)
    assert_same_events(a, b)
    assert len(a) == len(c)
    assert not np.array_equal(a.pose, c.pose)
    # one runtime, run twice: the second run starts over
    runtime = make_runtime()
    events_of(runtime, world, seed=1)
    assert_same_events(events_of(runtime, world, seed=7), a)


def test_world_change_triggers_a_replan_after_the_world_event() -> None:
    t_change = 2048
    sim = KinematicBackend()
    runtime = make_runtime(sim=sim)
    result = runtime.run(door_world(t_change), np.random.default_rng(0), HORIZON_MS)
    events = result.events
    assert events is not None
    kinds = events.event
    world_rows = np.flatnonzero(kinds == EventKind.WORLD)
    assert len(world_rows) == 1
    (i,) = world_rows
    assert events.t_ms[i] == t_change
    assert kinds[i + 1] == EventKind.PLANNER
    assert events.t_ms[i + 1] == t_change
    assert list(kinds[events.t_ms == t_change]) == [0, 1, 2, 3]
    assert [p.t_ms for p in result.plans] == [0, t_change]
    assert np.all(events.plan_index[: i + 1] == 0)
    assert np.all(events.plan_index[i + 1 :] == 1)
    assert not sim.world.doorway("gate").is_open
    assert np.sum(kinds == EventKind.PLANNER) == 2


def test_world_change_at_the_horizon_is_not_applied() -> None:
    sim = KinematicBackend()
    result = make_runtime(sim=sim).run(door_world(HORIZON_MS), np.random.default_rng(0), HORIZON_MS)
    assert len(result.plans) == 1
    assert sim.world.doorway("gate").is_open
    assert result.duration_ms == HORIZON_MS
    assert result.outcome == TIMEOUT


# -- end to end --------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_classic_reacher_reaches_the_goal_in_three_rooms(seed: int) -> None:
    world = load_world(resolve_world("three_rooms"))
    robot = RobotSpec()
    runtime = Runtime(
        KinematicBackend(), WaypointsPlanner(), ClassicReacher(), NoAvoider(),
        WeightedFusion(beta=1.0), robot,
    )  # fmt: skip
    result = runtime.run(world, np.random.default_rng(seed), 60_000)
    assert result.outcome == REACHED
    assert result.checkpoints_reached == 3
    gap = math.hypot(
        result.final_pose.x_m - world.goal_m[0], result.final_pose.y_m - world.goal_m[1]
    )
    assert gap < 0.01
    assert result.duration_ms < 60_000
    events = result.events
    assert events is not None
    g = solid_geometry(world)
    b = world.bounds
    xy = np.vstack([events.pose[:, :2], result.final_pose.xy_m])
    assert clearance(xy, g).min() >= robot.radius_m - 1e-6
    assert not inside_solid(xy, g, (b.x_min_m, b.y_min_m, b.x_max_m, b.y_max_m)).any()
    assert events.checkpoint_index.max() == 2
    assert result.path_length_m > 1.23  # at least the straight line through the checkpoints


# -- learning ----------------------------------------------------------------------------------


def test_self_organise_gets_the_actual_displacement() -> None:
    reacher = LearningReacher()
    runtime = make_runtime(reacher=reacher, settings=RuntimeSettings(learn=True))
    events = events_of(runtime, open_world(), seed=3)
    reach = np.flatnonzero(events.event == EventKind.REACH)
    assert len(reacher.lessons) == len(reach) - 1 == 9
    for k, (v, c_p) in enumerate(reacher.lessons):
        before, after = events.pose[reach[k]], events.pose[reach[k + 1]]
        expected = egocentric(Pose(*before), after[:2])
        assert v.alpha_rad == pytest.approx(expected.alpha_rad, abs=1e-12)
        assert v.d_m == pytest.approx(expected.d_m, abs=1e-12)
        assert v.d_m > 0.0
        # the command that produced the move: c_p of the previous reach tick
        np.testing.assert_array_equal(c_p.as_array(), events.c_p[reach[k]])


def test_self_organise_is_not_called_without_learn() -> None:
    reacher = LearningReacher()
    events_of(make_runtime(reacher=reacher, settings=RuntimeSettings(learn=False)), open_world(), 3)
    assert reacher.lessons == []
    # a reacher that cannot learn runs with learn on
    events = events_of(make_runtime(settings=RuntimeSettings(learn=True)), open_world(), 3)
    assert np.sum(events.event == EventKind.REACH) == 10


# -- recording ---------------------------------------------------------------------------------


def test_recorder_sink_gets_blocks_that_join_to_the_in_memory_events() -> None:
    block_rows = 16
    blocks: list[EventBlock] = []
    recorder = Recorder(RobotSpec().n_ir, sink=blocks.append, block_rows=block_rows)
    result = make_runtime().run(open_world(), np.random.default_rng(5), HORIZON_MS, recorder)
    assert result.events is None
    in_memory = events_of(make_runtime(), open_world(), seed=5)
    assert len(blocks) == math.ceil(len(in_memory) / block_rows)
    assert all(len(b) == block_rows for b in blocks[:-1])
    assert 0 < len(blocks[-1]) <= block_rows
    assert recorder.n_rows == len(in_memory) == 91
    assert_same_events(EventBlock.concatenate(blocks, RobotSpec().n_ir), in_memory)
    assert blocks[0].ir.shape == (block_rows, RobotSpec().n_ir)


class _ShiftingPlanner:
    """Plans [first, goal] before a change and [detour, goal] after it."""

    def __init__(self) -> None:
        self.calls = 0

    def plan(self, world: World, start: Pose, goal_xy_m: FloatArray) -> FloatArray:
        self.calls += 1
        first = (1.0, 1.5) if self.calls == 1 else (1.0, 2.5)
        return np.array([first, goal_xy_m])


def test_an_unchanged_plan_keeps_the_active_checkpoint() -> None:
    world = replace(door_world(6144), checkpoints_m=np.array([[0.5, 1.5]]))
    result = make_runtime().run(world, np.random.default_rng(0), 12288)
    events = result.events
    assert events is not None
    assert len(result.plans) == 2
    before = events.checkpoint_index[events.t_ms < 6144][-1]
    assert before == 1, "the robot should be past the first waypoint when the door closes"
    assert np.all(events.checkpoint_index[events.t_ms >= 6144] == 1)


def test_a_new_plan_restarts_at_its_first_checkpoint() -> None:
    runtime = Runtime(
        KinematicBackend(),
        _ShiftingPlanner(),
        ClassicReacher(),
        SwerveAvoider(),  # type: ignore[arg-type]
        CountingFusion(),
        RobotSpec(),  # type: ignore[arg-type]
    )
    result = runtime.run(door_world(4096), np.random.default_rng(0), 8192)
    events = result.events
    assert events is not None
    (replan,) = np.flatnonzero((events.event == EventKind.PLANNER) & (events.t_ms == 4096))
    assert events.checkpoint_index[replan] == 0
    assert events.plan_index[replan] == 1
    np.testing.assert_allclose(result.plans[1].checkpoints_m[0], [1.0, 2.5])
