"""The tasks behind the Hydra verbs: plain functions from a config to the paths they wrote.

``run(cfg)`` is what tests call with a composed config; ``run_job(cfg)`` is what ``hnav run``
hands to Hydra: it turns a user error into one line and exit code 2, and prints where the
outputs went.  Both stay at module level so process-based launchers can pickle them.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from omegaconf import DictConfig, OmegaConf

from hybridnav.app.build import build_experiment, seed_generators
from hybridnav.app.sweeps import in_sweep, job_errors
from hybridnav.errors import EXIT_UNREACHABLE, HybridNavError
from hybridnav.runtime.rules import UNREACHABLE

if TYPE_CHECKING:
    from hybridnav.runtime.metrics import RunMetrics
    from hybridnav.signals import FloatArray, Pose
    from hybridnav.world.model import World


def output_dir(cfg: DictConfig) -> Path:
    """The run folder (Hydra's, or the one a test or notebook set in ``paths.output_dir``)."""
    try:
        out = Path(str(cfg.paths.output_dir))
    except Exception as err:  # an unresolved ${hydra:...} outside a Hydra run
        raise HybridNavError("paths.output_dir: set it when running outside hnav") from err
    out.mkdir(parents=True, exist_ok=True)
    return out


def check_reacher_model(cfg: DictConfig) -> None:
    """A navigation run with the EKM needs a trained map, unless it is learning online."""
    reacher = cfg.get("reacher") or {}
    if reacher.get("name") == "ekm" and not reacher.get("model") and not cfg.runtime.get("learn"):
        raise HybridNavError(
            "model: reacher=ekm needs a trained map: pass model=PATH (an ekm.h5 from "
            "hnav train), or run with reacher=classic"
        )


def run(cfg: DictConfig) -> RunOutput:
    """One navigation run (``hnav run``): writes ``trajectory.h5`` and ``metrics.json``."""
    from hybridnav.io.files import atomic_write_text
    from hybridnav.io.hdf5 import atomic_h5
    from hybridnav.io.provenance import provenance
    from hybridnav.io.trajectory import SCHEMA, SCHEMA_VERSION, TrajectoryWriter, write_run
    from hybridnav.runtime.metrics import run_metrics
    from hybridnav.runtime.recorder import Recorder

    check_reacher_model(cfg)
    exp = build_experiment(cfg)
    horizon_ms = cfg.horizon_ms
    if not isinstance(horizon_ms, int) or isinstance(horizon_ms, bool) or horizon_ms <= 0:
        raise HybridNavError(f"horizon_ms: must be a positive integer, got {horizon_ms!r}")
    (rng,) = seed_generators(cfg.seed, 1)
    out = output_dir(cfg)
    path = out / "trajectory.h5"
    prov = provenance(OmegaConf.to_yaml(cfg, resolve=True), int(cfg.seed))
    with atomic_h5(path, SCHEMA, SCHEMA_VERSION, prov) as f:
        recorder = Recorder(exp.robot.n_ir, sink=TrajectoryWriter(f, exp.robot.n_ir))
        try:
            result = exp.runtime.run(exp.world, rng, horizon_ms, recorder=recorder)
        finally:
            exp.runtime.sim.close()
        source = Path(exp.world.source)
        write_run(
            f,
            result,
            {
                "world_name": exp.world.name,
                "world_source": str(source),
                "world_yaml": source.read_text() if source.is_file() else "",
                "robot_radius_m": exp.robot.radius_m,
            },
        )
        metrics = run_metrics(
            result, exp.world, exp.robot.radius_m, f["events/t_ms"][:], f["events/pose"][:, :2]
        )
        group = f.create_group("metrics")
        for key, value in metrics.as_dict().items():
            group.attrs[key] = "none" if value is None else value
    doc = {"schema": "hybridnav.run_metrics", "schema_version": 1, **metrics.as_dict()}
    doc["provenance"] = prov
    metrics_path = atomic_write_text(
        out / "metrics.json", json.dumps(doc, indent=2, allow_nan=False) + "\n"
    )
    print(describe(metrics))
    return RunOutput(path, metrics_path, metrics.outcome)


def describe(metrics: RunMetrics) -> str:
    """One line for the terminal: the outcome and its figures."""
    ratio = "-" if metrics.path_ratio is None else f"{metrics.path_ratio:.2f}"
    return (
        f"{metrics.outcome}: {metrics.checkpoints_reached} checkpoint(s) in "
        f"{metrics.duration_s:.2f} s simulated, path {metrics.path_length_m:.3f} m "
        f"(x{ratio} the shortest), {metrics.contacts} contact(s), min clearance "
        f"{1000 * metrics.min_clearance_m:.1f} mm, {metrics.replans} replan(s)"
    )


@dataclass(frozen=True, slots=True)
class RunOutput:
    """What ``hnav run`` wrote, and how the run ended."""

    trajectory: Path
    metrics: Path
    outcome: str


def run_job(cfg: DictConfig) -> None:
    """``hnav run`` under Hydra: one-line user errors, then print the output paths.

    An unreachable goal exits with code 3 (after writing its files) outside a sweep.
    """
    with job_errors(cfg):
        written = run(cfg)
    print(f"wrote {written.trajectory}")
    print(f"wrote {written.metrics}")
    if written.outcome == UNREACHABLE and not _in_sweep():
        raise SystemExit(EXIT_UNREACHABLE)


def _in_sweep() -> bool:
    return in_sweep()


def plan(cfg: DictConfig) -> PlanOutput:
    """The checkpoints ``hnav plan`` prints: the planner on the known world, timed."""
    import time

    from hybridnav.app.build import build_robot, build_slot, build_world
    from hybridnav.signals import Pose

    world = build_world(cfg)
    build_robot(cfg)  # a bad robot config is an error here too, not only in hnav run
    planner = build_slot(cfg, "planner")
    start = world.start
    if cfg.get("start") is not None:
        raw = list(cfg.start)
        if len(raw) not in (2, 3) or not all(isinstance(v, int | float) for v in raw):
            raise HybridNavError(f"start: expected [x, y] or [x, y, heading], got {raw!r}")
        start = Pose(float(raw[0]), float(raw[1]), float(raw[2]) if len(raw) == 3 else 0.0)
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


def plan_job(cfg: DictConfig) -> None:
    """``hnav plan`` under Hydra: print the checkpoints, draw them if asked; exit 3 if none."""
    with job_errors(cfg):
        out = plan(cfg)
        name = cfg.planner.name
        if not out.reachable:
            print(
                f"unreachable: planner {name} finds no way from ({out.start.x_m:.3f}, "
                f"{out.start.y_m:.3f}) to the goal ({out.world.goal_m[0]:.3f}, "
                f"{out.world.goal_m[1]:.3f}) in {out.world.name}"
            )
        else:
            print(
                f"{len(out.checkpoints_m)} checkpoint(s) from planner {name} in "
                f"{out.world.name} (a replan takes {out.elapsed_ms:.2f} ms):"
            )
            for i, (x, y) in enumerate(out.checkpoints_m):
                label = "goal" if i == len(out.checkpoints_m) - 1 else f"{i + 1}"
                print(f"  {label:>4}: ({x:.3f}, {y:.3f}) m")
        if cfg.get("draw"):
            from hybridnav.plots.world import save_plan_figure

            print(f"wrote {save_plan_figure(out.world, out.start, out.checkpoints_m, cfg.draw)}")
    if not out.reachable:
        raise SystemExit(EXIT_UNREACHABLE)


def train_job(cfg: DictConfig) -> None:
    """``hnav train`` under Hydra."""
    from hybridnav.app.training import train

    with job_errors(cfg):
        path = train(cfg)
    print(f"wrote {path}")


def eval_job(cfg: DictConfig) -> None:
    """``hnav eval`` under Hydra."""
    from hybridnav.app.training import evaluate_model

    with job_errors(cfg):
        path = evaluate_model(cfg)
    print(f"wrote {path}")


JOBS: dict[str, Callable[[DictConfig], None]] = {
    "plan": plan_job,
    "run": run_job,
    "train": train_job,
    "eval": eval_job,
}
