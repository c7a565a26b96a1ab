"""The Hydra jobs behind the verbs: one-line user errors, a job status, the files written.

``hnav run`` hands :data:`JOBS` ``["run"]`` to Hydra, and so on; each turns a user error into
one line and exit code 2 (or a failed sweep job), and prints where the outputs went.  They
stay at module level so process-based launchers can pickle them.  What a job runs is imported
when it runs: ``hnav run --cfg job`` and ``--help`` need Hydra, not numba and the simulator.
"""

from __future__ import annotations

from collections.abc import Callable

from omegaconf import DictConfig

from hybridnav.app.config import output_dir
from hybridnav.app.sweeps import in_sweep, job_errors
from hybridnav.errors import EXIT_UNREACHABLE


def run_job(cfg: DictConfig) -> None:
    """``hnav run`` under Hydra: one-line user errors, then print the output paths.

    An unreachable goal exits with code 3 (after writing its files) outside a sweep.
    """
    from hybridnav.app.navigation import run
    from hybridnav.runtime.rules import UNREACHABLE

    with job_errors(cfg, lambda: _nothing_final(cfg, "a run's files appear when it ends")):
        written = run(cfg)
    print(f"wrote {written.trajectory}")
    print(f"wrote {written.metrics}")
    if written.outcome == UNREACHABLE and not in_sweep():
        raise SystemExit(EXIT_UNREACHABLE)


def plan_job(cfg: DictConfig) -> None:
    """``hnav plan`` under Hydra: print the checkpoints, draw them if asked; exit 3 if none."""
    from hybridnav.app.navigation import plan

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

    with job_errors(cfg, lambda: _training_kept(cfg)):
        path = train(cfg)
    print(f"wrote {path}")


def eval_job(cfg: DictConfig) -> None:
    """``hnav eval`` under Hydra."""
    from hybridnav.app.training import evaluate_model

    with job_errors(cfg, lambda: _nothing_final(cfg, "metrics.json appears when the test ends")):
        path = evaluate_model(cfg)
    print(f"wrote {path}")


def _nothing_final(cfg: DictConfig, why: str) -> str:
    return f"{why}: nothing final was written in {output_dir(cfg)}"


def _training_kept(cfg: DictConfig) -> str:
    """What Ctrl-C during ``hnav train`` leaves: the trials' checkpoints, and how to go on."""
    out = output_dir(cfg)
    if (out / "ekm.h5").is_file():
        return f"the model was written: {out / 'ekm.h5'}"
    kept = sorted((out / "checkpoints").glob("trial_*.h5"))
    if not kept:
        return f"no trial had reached its first test, so no checkpoint was kept in {out}"
    return (
        f"kept the checkpoints of {len(kept)} trial(s) in {out / 'checkpoints'}; "
        f"continue with: hnav train resume={out}"
    )


JOBS: dict[str, Callable[[DictConfig], None]] = {
    "plan": plan_job,
    "run": run_job,
    "train": train_job,
    "eval": eval_job,
}
