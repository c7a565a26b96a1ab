"""``hnav run`` and ``hnav plan``: a config to the files (or the lines) they give."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from omegaconf import DictConfig

from hybridnav.app.build import as_run, build_experiment, check_reacher_model
from hybridnav.app.config import output_dir, resolved_yaml, seed_generators
from hybridnav.errors import HybridNavError

if TYPE_CHECKING:
    from hybridnav.runtime.metrics import RunMetrics
    from hybridnav.signals import FloatArray, Pose
    from hybridnav.world.model import World


def run(cfg: DictConfig) -> RunOutput:
    """One navigation run (``hnav run``): writes ``trajectory.h5`` and ``metrics.json``."""
    from hybridnav.io.hdf5 import atomic_h5
    from hybridnav.io.metrics import RunDocument
    from hybridnav.io.provenance import provenance
    from hybridnav.io.trajectory import SCHEMA, SCHEMA_VERSION, TrajectoryWriter, write_run
    from hybridnav.runtime.metrics import run_metrics
    from hybridnav.runtime.recorder import Recorder
    from hybridnav.world.files import world_text

    check_reacher_model(cfg)
    exp = build_experiment(cfg)
    horizon_ms = cfg.horizon_ms
    if not isinstance(horizon_ms, int) or isinstance(horizon_ms, bool) or horizon_ms <= 0:
        raise HybridNavError(f"horizon_ms: must be a positive integer, got {horizon_ms!r}")
    (rng,) = seed_generators(cfg.seed, 1)
    out = output_dir(cfg)
    path = out / "trajectory.h5"
    prov = provenance(resolved_yaml(as_run(cfg)), int(cfg.seed))
    with atomic_h5(path, SCHEMA, SCHEMA_VERSION, prov) as f:
        recorder = Recorder(exp.robot.n_ir, sink=TrajectoryWriter(f, exp.robot.n_ir))
        try:
            result = exp.runtime.run(exp.world, rng, horizon_ms, recorder=recorder)
        finally:
            exp.runtime.sim.close()
        write_run(
            f,
            result,
            {
                "world_name": exp.world.name,
                "world_source": exp.world.source,
                "world_yaml": world_text(exp.world, moved=_moves_start_or_goal(cfg)),
                "robot_radius_m": exp.robot.radius_m,
            },
        )
        events = f["events"]
        metrics = run_metrics(
            result,
            exp.world,
            exp.robot.radius_m,
            events["t_ms"][:],
            events["pose"][:, :2],
            contact=events["contact"][:],
        )
        group = f.create_group("metrics")
        for key, value in metrics.as_dict().items():
            group.attrs[key] = "none" if value is None else value
    metrics_path = RunDocument(metrics, prov).write(out / "metrics.json")
    print(describe(metrics))
    return RunOutput(path, metrics_path, metrics.outcome)


def _moves_start_or_goal(cfg: DictConfig) -> bool:
    """Whether ``start=`` or ``goal_m=`` replaced the world file's (:func:`build_world`)."""
    return cfg.get("start") is not None or cfg.get("goal_m") is not None


def describe(metrics: RunMetrics) -> str:
    """One line for the terminal: the outcome and its figures."""
    # a ratio only for a reached goal with a way to it (the world may have none)
    ratio = "" if metrics.path_ratio is None else f" (x{metrics.path_ratio:.2f} the shortest)"
    return (
        f"{metrics.outcome}: {metrics.checkpoints_reached} checkpoint(s) in "
        f"{metrics.duration_s:.2f} s simulated, path {metrics.path_length_m:.3f} m"
        f"{ratio}, {metrics.contacts} contact(s), min clearance "
        f"{1000 * metrics.min_clearance_m:.1f} mm, {metrics.replans} replan(s)"
    )


@dataclass(frozen=True, slots=True)
class RunOutput:
    """What ``hnav run`` wrote, and how the run ended."""

    trajectory: Path
    metrics: Path
    outcome: str


def plan(cfg: DictConfig) -> PlanOutput:
    """The checkpoints ``hnav plan`` prints: the planner on the known world, timed."""
    import time

    from hybridnav.app.build import build_robot, build_slot, build_world

    world = build_world(cfg)
    build_robot(cfg)  # a bad robot config is an error here too, not only in hnav run
    planner = build_slot(cfg, "planner")
    start = world.start
    known = world.known()
    checkpoints = planner.plan(known, start, world.goal_m)
    # the first call also pays for imports and caches: time a replan, as the runtime sees it
    t0 = time.perf_counter()
    planner.plan(world.known(), start, world.goal_m)
    elapsed_ms = (time.perf_counter() - t0) * 1000.0
    return PlanOutput(world, start, np.asarray(checkpoints).reshape(-1, 2), elapsed_ms)


@dataclass(frozen=True, slots=True, eq=False)
class PlanOutput:
    """A plan and what it was made from."""

    world: World
    start: Pose
    checkpoints_m: FloatArray
    elapsed_ms: float
    """How long a replan takes (the second call, caches warm)."""

    @property
    def reachable(self) -> bool:
        """An empty plan: the planner found no way to the goal."""
        return len(self.checkpoints_m) > 0
