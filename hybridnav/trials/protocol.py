"""The paper's §3.1 protocol: its rules, its random streams and its targets.

A trial (:mod:`hybridnav.trials.engine`) trains one EKM from the origin of an obstacle-free
world on a sequence of random targets (``train_steps`` ticks of 1.024 s) and tests it with
learning off every ``test_interval_steps``: from the origin, ``test_targets`` random targets
in sequence, each until the robot stops.  Trials run in parallel processes.

Random streams: each trial's :class:`numpy.random.SeedSequence` (from the seed and the trial
number) spawns the initial map's, the training targets', the run's (simulator and sensing
noise, split as :meth:`Runtime.run` splits it), the test's and the exploration's
generators.  Tests are independent of training: the test stream is made afresh for each
test, so every test of a trial sees the same targets and the same noise ("a fixed testing
process").
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from hybridnav.errors import HybridNavError, check_number, closest, reject_unknown_keys
from hybridnav.signals import FloatArray
from hybridnav.world.model import World

STOP_RULES = ("radius", "coast")
DEFAULT_EPSILONS_M = tuple(round(0.001 * k, 3) for k in range(1, 26))


@dataclass(frozen=True, slots=True)
class ProtocolSettings:
    """Training and test rules of §3.1, with the departures as named options.

    Attributes:
        n_trials: training/testing trials (paper: 5), averaged.
        train_steps: training steps per trial (paper: 100,000 of 1.024 s).
        test_interval_steps: a test every this many steps (paper: 10,000); also at step 0.
        train_disc_radius_m: training targets are uniform over a disc of this radius
            around the origin (legs up to twice it).
        train_tolerance_m: a training target counts as reached within this; then the next.
        train_step_cap: a training target is given up after this many ticks.
        test_targets: targets per test (paper: 50), in sequence from the origin.
        test_disc_radius_m: test targets are uniform over a disc of this radius around
            the origin: the paper's "random target locations" read plainly.
        test_step_cap: a test target is given up after this many ticks (reported).
        stop_rule: when the robot stops for a test target: ``radius`` once the sensed
            distance is below ``stop_radius_m``; ``coast`` once the point where it would come
            to rest if stopped now is (it coasts under the motor lag).
        stop_radius_m: the stop rule's radius.
        stop_speed_mps: the robot has stopped once both wheels are slower than this.
        epsilons_m: the epsilons P and T are reported for (Fig. 5).
        workers: parallel trial processes; 0 = one per core; 1 runs in this process.
        oracle_grid: commands per axis of each of the oracle's three searches.
        chunk_steps: training steps per compiled call (bounds the noise drawn ahead).
    """

    n_trials: int = 5
    train_steps: int = 100_000
    test_interval_steps: int = 10_000
    train_disc_radius_m: float = 0.4
    train_tolerance_m: float = 0.002
    train_step_cap: int = 30
    test_targets: int = 50
    test_disc_radius_m: float = 0.5
    test_step_cap: int = 50
    stop_rule: str = "coast"
    stop_radius_m: float = 0.002
    stop_speed_mps: float = 0.001
    epsilons_m: tuple[float, ...] = DEFAULT_EPSILONS_M
    workers: int = 0
    oracle_grid: int = 15
    chunk_steps: int = 4096

    def __post_init__(self) -> None:
        w = "protocol"
        for name in ("n_trials", "test_targets", "test_step_cap", "oracle_grid", "chunk_steps"):
            check_number(f"{w}.{name}", getattr(self, name), ge=1, integer=True)
        for name in ("train_steps", "train_step_cap", "workers"):
            check_number(f"{w}.{name}", getattr(self, name), ge=0, integer=True)
        check_number(f"{w}.test_interval_steps", self.test_interval_steps, ge=1, integer=True)
        for name in (
            "train_disc_radius_m",
            "train_tolerance_m",
            "test_disc_radius_m",
            "stop_radius_m",
            "stop_speed_mps",
        ):
            check_number(f"{w}.{name}", getattr(self, name), gt=0)
        if self.stop_rule not in STOP_RULES:
            raise HybridNavError(
                f"{w}.stop_rule: must be one of {', '.join(STOP_RULES)}, got {self.stop_rule!r}"
                f"{closest(str(self.stop_rule), list(STOP_RULES))}"
            )
        eps = tuple(float(e) for e in self.epsilons_m)
        if not eps or any(not math.isfinite(e) or e <= 0 for e in eps) or list(eps) != sorted(eps):
            raise HybridNavError(f"{w}.epsilons_m: must be positive and increasing, got {eps}")
        object.__setattr__(self, "epsilons_m", eps)
        check_number(f"{w}.oracle_grid", self.oracle_grid, ge=3, integer=True)

    @classmethod
    def from_mapping(cls, params: dict[str, Any]) -> ProtocolSettings:
        """Build from the ``protocol`` config node, naming an unknown key."""
        reject_unknown_keys(params, [f.name for f in fields(cls)], "protocol")
        params = dict(params)
        if "epsilons_m" in params:
            params["epsilons_m"] = tuple(params["epsilons_m"])
        return cls(**params)

    def test_steps(self) -> list[int]:
        """The training steps at which a test runs: 0, every interval, and the end."""
        steps = list(range(0, self.train_steps, self.test_interval_steps))
        return [*steps, self.train_steps]

    def n_workers(self) -> int:
        """How many processes trials run in."""
        return self.workers or os.cpu_count() or 1


def stop_rule_fires(
    rule: str,
    alpha_rad: float,
    d_m: float,
    left_mps: float,
    right_mps: float,
    packed_robot: FloatArray,
    stop_radius_m: float,
) -> bool:
    """Whether the stop rule ends a target, from the sensed target (alpha, d) and the wheels.

    ``radius``: d is below ``stop_radius_m``; ``coast``: the point where the robot would come
    to rest if told 0 now (under its motor model, ``packed_robot`` as the compiled loops read
    it) is within ``stop_radius_m`` of the sensed target.
    """
    if rule != "coast":
        return d_m < stop_radius_m
    from hybridnav.trials import _kernel as kernel

    body_x, body_y = d_m * math.cos(alpha_rad), d_m * math.sin(alpha_rad)
    rest_x, rest_y = kernel._rest_point(left_mps, right_mps, packed_robot)
    return math.hypot(body_x - rest_x, body_y - rest_y) < stop_radius_m


def disc_targets(rng: np.random.Generator, n: int, radius_m: float) -> FloatArray:
    """``(n, 2)`` points uniform over a disc of ``radius_m`` around the origin [m]."""
    r = radius_m * np.sqrt(rng.uniform(size=n))
    theta = rng.uniform(-math.pi, math.pi, size=n)
    return np.stack([r * np.cos(theta), r * np.sin(theta)], axis=1)


@dataclass(frozen=True, slots=True)
class TrialStreams:
    """The seed sequences of one trial (see the module docstring)."""

    init: np.random.SeedSequence
    targets: np.random.SeedSequence
    run: np.random.SeedSequence
    test: np.random.SeedSequence
    explore: np.random.SeedSequence
    trial: int = 0
    """Which trial they are, for messages."""

    @classmethod
    def of(cls, seed: int, trial: int) -> TrialStreams:
        """Trial ``trial``'s streams under ``seed``."""
        init, targets, run, test, explore = np.random.SeedSequence([seed, trial]).spawn(5)
        return cls(init, targets, run, test, explore, trial)

    def generator(self, name: str) -> np.random.Generator:
        """A new generator on stream ``name``, the same every time.

        A SeedSequence counts the children it has spawned, and a Generator built on it
        spawns from that count: building each from a fresh copy keeps every use identical.
        """
        seq: np.random.SeedSequence = getattr(self, name)
        fresh = np.random.SeedSequence(
            seq.entropy, spawn_key=seq.spawn_key, pool_size=seq.pool_size
        )
        return np.random.default_rng(fresh)


def training_targets(streams: TrialStreams, protocol: ProtocolSettings) -> FloatArray:
    """The trial's whole sequence of random training targets (one more than steps)."""
    rng = streams.generator("targets")
    return disc_targets(rng, protocol.train_steps + 1, protocol.train_disc_radius_m)


def trial_test_inputs(
    protocol: ProtocolSettings, streams: TrialStreams
) -> tuple[FloatArray, np.random.Generator, FloatArray]:
    """A test's targets, its simulator's generator and its sensing draws (one per tick).

    Made afresh from the trial's test stream, so every test of a trial is the same test.
    """
    targets_rng, motor_rng, sense_rng = streams.generator("test").spawn(3)
    n = protocol.test_targets
    targets = disc_targets(targets_rng, n, protocol.test_disc_radius_m)
    sense = sense_rng.standard_normal((n * (protocol.test_step_cap + 1), 2))
    return targets, motor_rng, sense


class TargetSequence:
    """A planner that hands the runtime §3.1's random training targets as its checkpoints.

    With ``runtime.checkpoint_step_cap`` and ``runtime.learn`` this is the training trial
    run by the runtime itself, the reference the compiled loop is tested against.
    """

    def __init__(self, targets_m: FloatArray) -> None:
        self.targets_m = np.asarray(targets_m, dtype=np.float64).reshape(-1, 2)

    def plan(self, world: World, start: Any, goal_xy_m: FloatArray) -> FloatArray:
        """The targets, whatever the world, start and goal."""
        del world, start, goal_xy_m
        return self.targets_m


def oracle_command(
    wheels_mps: FloatArray,
    target_x_m: float,
    target_y_m: float,
    packed_robot: FloatArray,
    reach_ms: int,
    predict_substep_ms: int,
    grid: int,
    forward: bool = False,
) -> tuple[float, float]:
    """The oracle's command (v_l, v_r) [m/s] for a target in the robot's frame.

    It searches the commands whose noise-free predicted end point after ``reach_ms`` is nearest
    the target, predicted from the wheel speeds now with the robot's own motor and drive
    model (``forward``: reversing commands left out).  The reference T(epsilon) is reported
    against.
    """
    from hybridnav.trials import _kernel as kernel

    state = np.zeros(kernel.N_STATE)
    state[kernel.S_LEFT], state[kernel.S_RIGHT] = wheels_mps[0], wheels_mps[1]
    left, right = kernel.oracle_command(
        state, target_x_m, target_y_m, packed_robot, reach_ms, predict_substep_ms, grid, forward
    )
    return float(left), float(right)
