"""The tasks behind the Hydra verbs: plain functions from a config to the paths they wrote.

``run(cfg)`` is what tests call with a composed config; ``run_job(cfg)`` is what ``hnav run``
hands to Hydra: it turns a user error into one line and exit code 2, and prints where the
outputs went.  Both stay at module level so process-based launchers can pickle them.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from hybridnav.errors import HybridNavError, user_errors
from hybridnav.experiment.build import build_experiment, seed_generators


def output_dir(cfg: DictConfig) -> Path:
    """The run folder (Hydra's, or the one a test or notebook set in ``paths.output_dir``)."""
    try:
        out = Path(str(cfg.paths.output_dir))
    except Exception as err:  # an unresolved ${hydra:...} outside a Hydra run
        raise HybridNavError("paths.output_dir: set it when running outside hnav") from err
    out.mkdir(parents=True, exist_ok=True)
    return out


def run(cfg: DictConfig) -> Path:
    """One navigation run (``hnav run``): writes ``trajectory.h5`` and returns its path."""
    from hybridnav.io.hdf5 import atomic_h5
    from hybridnav.io.provenance import provenance
    from hybridnav.io.trajectory import SCHEMA, SCHEMA_VERSION, TrajectoryWriter, write_run
    from hybridnav.runtime.recorder import Recorder

    exp = build_experiment(cfg)
    horizon_ms = cfg.horizon_ms
    if not isinstance(horizon_ms, int) or isinstance(horizon_ms, bool) or horizon_ms <= 0:
        raise HybridNavError(f"horizon_ms: must be a positive integer, got {horizon_ms!r}")
    (rng,) = seed_generators(cfg.seed, 1)
    path = output_dir(cfg) / "trajectory.h5"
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
            },
        )
    print(
        f"{result.outcome}: {result.checkpoints_reached} checkpoint(s) in "
        f"{result.duration_ms / 1000:.2f} s simulated, path {result.path_length_m:.3f} m, "
        f"{result.contacts} contact(s)"
    )
    return path


def run_job(cfg: DictConfig) -> None:
    """``hnav run`` under Hydra: one-line user errors, then print the output path."""
    with user_errors():
        path = run(cfg)
    print(f"wrote {path}")


def train_job(cfg: DictConfig) -> None:
    """``hnav train`` under Hydra."""
    from hybridnav.experiment.ekm_tasks import train

    with user_errors():
        path = train(cfg)
    print(f"wrote {path}")


def eval_job(cfg: DictConfig) -> None:
    """``hnav eval`` under Hydra."""
    from hybridnav.experiment.ekm_tasks import evaluate_model

    with user_errors():
        path = evaluate_model(cfg)
    print(f"wrote {path}")


JOBS: dict[str, Callable[[DictConfig], None]] = {
    "run": run_job,
    "train": train_job,
    "eval": eval_job,
}
