"""The pybullet backend's cost and its parity with the kinematic one, as JSON lines.

One object per line (``name``, ``value``, ``unit`` and details); every speed is the median
of ``--repeats`` timed repeats after one untimed warm-up, on one core, process start-up
excluded:

* ``control_loop.<sim>.<reacher>``: the paper's control loop (a target-reaching command
  every 1024 ms, IR read and obstacle avoidance every 128 ms) as ``hnav run
  experiment=plain_three_rooms`` runs it (noise on), in simulated seconds per wall second,
  with the backend's ``reset`` (for pybullet: a new scene, bodies and all) on the clock, as
  every run pays it; ``scene_ms`` beside it is that reset alone and ``without_reset`` the
  rate without it; for ``sim=pybullet``, ``sim=pybullet_fast`` and the kinematic backend for
  reference; the classic reacher always, the EKM with ``--model``;
* ``raw_advance.<sim>``: a bare loop of ``sim.advance(128, command)``, the command changing
  every 8 calls, in open_field;
* ``ekm_training.<sim>.*``: EKM training on a pybullet preset as ``hnav train sim=<sim>``
  runs it (:class:`~hybridnav.trials.backend.BackendEngine`) for
  ``--train-steps`` steps and one §3.1 test, extrapolated (linearly: stated as such) to the
  §3.1 trial of 100,000 steps and 11 tests, next to the compiled kinematic loop's trial;
* with ``--parity``: one line per parity row (``benchmarks/parity.py``), the open-loop
  sequences and a recorded navigation run, on both pybullet presets; the Markdown table goes
  to stderr.

    python benchmarks/bench_bullet.py [--repeats 5] [--model /tmp/nav/model/ekm.h5]
        [--parity] [--quick]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from typing import Any

import numpy as np
import parity
from common import REPORT, emit, parse_args

from hybridnav.app.config import node
from hybridnav.app.robustness import scenario_configs
from hybridnav.control.ekm import EkmModel, EkmSettings
from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import WheelSpeeds
from hybridnav.trials.arena import Arena
from hybridnav.trials.backend import OnBackend, run_test_on_backend
from hybridnav.trials.compiled import train_until
from hybridnav.trials.protocol import ProtocolSettings, TrialStreams, training_targets
from hybridnav.trials.state import start_trial
from hybridnav.world.files import load_world, resolve_world

SIMS = ("pybullet", "pybullet_fast", "kinematic")
SCENARIO = "plain_three_rooms"
TRIAL_STEPS = 100_000


def control_loop(sim: str, model: str | None, repeats: int) -> None:
    """``hnav run experiment=plain_three_rooms sim=<sim>``: the run with its reset, and apart."""
    from omegaconf import OmegaConf

    from hybridnav.app.build import build_experiment
    from hybridnav.app.config import seed_generators

    reacher = "ekm" if model else "classic"
    overrides = [f"sim={sim}", f"model={model}" if model else "reacher=classic"]
    config = scenario_configs([SCENARIO], overrides)[SCENARIO]
    exp = build_experiment(OmegaConf.create(config))
    rows = []
    try:
        for seed in range(repeats + 1):  # the first is the warm-up (caches, compiled code)
            (rng,) = seed_generators(seed, 1)
            t0 = time.perf_counter()
            run = exp.runtime.start(exp.world, rng)  # resets the backend: the scene
            t1 = time.perf_counter()
            run.advance_to(int(config["horizon_ms"]))
            t2 = time.perf_counter()
            if seed:
                rows.append((run.result(), t1 - t0, t2 - t0))
    finally:
        exp.runtime.sim.close()
    outcomes: dict[str, int] = {}
    for result, _, _ in rows:
        outcomes[result.outcome] = outcomes.get(result.outcome, 0) + 1
    simulated_s = [r.duration_ms / 1000 for r, _, _ in rows]
    emit(
        f"control_loop.{sim}.{reacher}",
        statistics.median(s / wall for s, (_, _, wall) in zip(simulated_s, rows, strict=True)),
        "x real time",
        without_reset=round(
            statistics.median(
                s / (wall - scene) for s, (_, scene, wall) in zip(simulated_s, rows, strict=True)
            ),
            1,
        ),
        scene_ms=round(1000 * statistics.median(scene for _, scene, _ in rows), 2),
        median_simulated_s=statistics.median(simulated_s),
        median_wall_s=round(statistics.median(wall for _, _, wall in rows), 4),
        outcomes=outcomes,
        repeats=repeats,
    )


def raw_advance(sim: str, calls: int, repeats: int) -> None:
    """``sim.advance(128, command)`` in a bare loop; a new random command every 8 calls."""
    robot = RobotSpec()
    world = load_world(resolve_world("open_field"))
    rng = np.random.default_rng(0)
    c = robot.max_wheel_speed_mps
    blocks = [WheelSpeeds(*rng.uniform(-c, c, 2)) for _ in range(-(-calls // 8))]
    commands = [blocks[k // 8] for k in range(calls)]
    backend = parity.sim_backend(sim)
    try:
        rates = []
        for k in range(repeats + 1):
            backend.reset(world, robot, world.start, np.random.default_rng(k))
            start = time.perf_counter()
            for command in commands:
                backend.advance(128, command)
            if k:  # the first is the warm-up
                rates.append(calls * 0.128 / (time.perf_counter() - start))
    finally:
        backend.close()
    rate = statistics.median(rates)
    emit(
        f"raw_advance.{sim}",
        rate,
        "x real time",
        calls=calls,
        per_call_us=round(1e6 * 0.128 / rate, 1),
        substep_ms=backend.substep_ms,
        repeats=repeats,
    )


def backend_training(sim: str, steps: int) -> None:
    """What ``hnav train sim=<sim>`` runs per trial: the backend engine for ``steps``
    steps, one §3.1 test, and both extrapolated to a 100,000-step trial with its 11 tests."""
    world = load_world(resolve_world("open_field"))
    robot = RobotSpec()
    params = node(parity.compose_config(f"sim={sim}"), "sim")
    arena = Arena.of(robot, world, int(params["substep_ms"]), "slide", 1024, 128)
    protocol = ProtocolSettings(n_trials=1, train_steps=steps)
    streams = TrialStreams.of(0, 0)
    model = EkmModel.initial(EkmSettings(), streams.generator("init"))
    testbed = OnBackend(params, robot, world, arena)
    engine = testbed.engine(model, protocol, streams)
    try:
        engine.train_until(2)  # warm-up: builds the backend and its scene
        start = time.perf_counter()
        engine.train_until(2 + steps)
        train_s = time.perf_counter() - start
    finally:
        engine.close()
    start = time.perf_counter()
    run_test_on_backend(model, testbed, protocol, streams)
    test_s = time.perf_counter() - start
    emit(
        f"ekm_training.{sim}.{steps}_steps",
        train_s,
        "s",
        per_step_ms=round(1000 * train_s / steps, 3),
        realtime_factor=round(steps * 1.024 / train_s, 1),
        test_s=round(test_s, 2),
    )
    tests = len(ProtocolSettings().test_steps())
    emit(
        f"ekm_training.{sim}.trial_{TRIAL_STEPS}_steps_extrapolated",
        train_s * TRIAL_STEPS / steps + tests * test_s,
        "s",
        extrapolated_from_steps=steps,
        tests=tests,
        note="linear extrapolation of the training, plus the measured test times; not run",
    )


def compiled_training(steps: int) -> None:
    """The compiled kinematic trial loop (what ``hnav train`` runs), caches warm."""
    world = load_world(resolve_world("open_field"))
    arena = Arena.of(RobotSpec(), world, 8, "slide", 1024, 128)
    protocol = ProtocolSettings(n_trials=1, train_steps=steps)
    streams = TrialStreams.of(0, 0)
    targets = training_targets(streams, protocol)
    fresh = EkmModel.initial(EkmSettings(), streams.generator("init"))
    train_until(start_trial(fresh.copy(), arena, streams), 10, targets, arena, protocol)
    trial = start_trial(fresh, arena, streams)
    start = time.perf_counter()
    train_until(trial, steps, targets, arena, protocol)
    wall_s = time.perf_counter() - start
    extra: dict[str, Any] = {"realtime_factor": round(steps * 1.024 / wall_s, 1)}
    if steps != TRIAL_STEPS:
        extra |= {"extrapolated_from_steps": steps, "note": "linear extrapolation, not measured"}
    emit(
        f"ekm_training.kinematic.compiled_{TRIAL_STEPS}_steps",
        wall_s * TRIAL_STEPS / steps,
        "s",
        **extra,
    )


def parity_rows(model: str | None) -> None:
    """Every open-loop sequence and a recorded run, kinematic against both pybullet presets."""
    robot = RobotSpec(noise=False)
    field = load_world(resolve_world("open_field"))
    recorded = parity.recorded_run(model)
    run_name = f"run_{recorded.name}_{'ekm' if model else 'classic'}"
    rows = []
    for preset in ("pybullet", "pybullet_fast"):
        backends = {
            "kinematic": parity.sim_backend("kinematic"),
            preset: parity.sim_backend(preset),
        }
        try:
            for name, commands in parity.command_sequences(robot).items():
                rows.append(
                    parity.compare(commands, backends, field, field.start, name=name, robot=robot)
                )
            rows.append(
                parity.compare(
                    recorded.commands,
                    backends,
                    recorded.world,
                    recorded.start,
                    name=run_name,
                    robot=recorded.robot,
                )
            )
        finally:
            for backend in backends.values():
                backend.close()
    for row in parity.rows_as_dicts(rows):
        emit(f"parity.{row['backend']}.{row['sequence']}", row["max_position_mm"], "mm", **row)
    print(parity.parity_table(rows), file=sys.stderr)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="timed repeats (median)")
    parser.add_argument("--model", help="a trained ekm.h5: also time the EKM reacher")
    parser.add_argument("--parity", action="store_true", help="also print the parity rows")
    parser.add_argument("--quick", action="store_true", help="one repeat, short loops")
    parser.add_argument("--train-steps", type=int, help="training steps timed on pybullet (2000)")
    args = parse_args(parser)
    repeats = 1 if args.quick else args.repeats
    train_steps = args.train_steps or (200 if args.quick else 2000)
    for sim in SIMS:
        control_loop(sim, None, repeats)
        if args.model:
            control_loop(sim, args.model, repeats)
    for sim in SIMS:
        raw_advance(sim, 80 if args.quick else 800, repeats)
    for sim in SIMS:
        if sim != "kinematic":
            backend_training(sim, train_steps)
    compiled_training(10_000 if args.quick else TRIAL_STEPS)
    if args.parity:
        parity_rows(args.model)
    REPORT.close()


if __name__ == "__main__":
    main()
