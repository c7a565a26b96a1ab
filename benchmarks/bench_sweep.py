"""A training sweep's wall time with its jobs in parallel (joblib) and one by one, as JSON lines.

Runs ``hnav train -m reacher.gamma_d=500,1500 seed=0,1`` (4 jobs) at a modest protocol scale,
once per launcher setting, each in a fresh process as a user would, and prints one object per
line (``name``, ``value``, ``unit`` and details):

* ``sweep_wall.n_jobs_<k>``: the sweep's wall time with ``hydra.launcher.n_jobs=<k>``; each
  job's trials get ``cores // k`` worker processes (``protocol.workers=0``, the default);
* ``sweep_wall.oversubscribed`` (with ``--oversubscribed``): ``n_jobs=2`` with every job
  forced to one trial process per core, what the default avoids;
* ``sweep_speedup``: the wall time with ``n_jobs=1`` over that with ``n_jobs=2``.

Every job's exit status is checked; the sweep folders go to a temporary folder and are removed.

    python benchmarks/bench_sweep.py [--train-steps 200000] [--trials 2] [--oversubscribed]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import REPORT, emit, parse_args


def sweep(where: Path, name: str, args: argparse.Namespace, *extra: str) -> float:
    """One ``hnav train -m`` sweep in a subprocess; its wall time in seconds."""
    command = [
        sys.executable,
        "-m",
        "hybridnav",
        "train",
        "-m",
        "reacher.gamma_d=500,1500",
        "seed=0,1",
        f"protocol.n_trials={args.trials}",
        f"protocol.train_steps={args.train_steps}",
        f"protocol.test_interval_steps={args.train_steps}",  # tests at the start and the end
        f"hydra.sweep.dir={where / name}",
        *extra,
    ]
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, env={**os.environ, "CI": "1"})
    wall = time.perf_counter() - start
    if done.returncode != 0:
        sys.exit(f"{name}: exit {done.returncode}\n{done.stderr[-2000:]}")
    jobs = sorted((where / name).glob("*/metrics.json"))
    if len(jobs) != 4:
        sys.exit(f"{name}: {len(jobs)} of 4 jobs wrote metrics.json")
    return wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--train-steps", type=int, default=200_000)
    parser.add_argument("--trials", type=int, default=2)
    parser.add_argument("--oversubscribed", action="store_true")
    args = parse_args(parser)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    common = {"jobs": 4, "trials": args.trials, "train_steps": args.train_steps, "cores": cores}
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        where = Path(tmp)
        parallel = sweep(where, "n_jobs_2", args, "hydra.launcher.n_jobs=2")
        emit("sweep_wall.n_jobs_2", parallel, "s", **common)
        serial = sweep(where, "n_jobs_1", args, "hydra.launcher.n_jobs=1")
        emit("sweep_wall.n_jobs_1", serial, "s", **common)
        if args.oversubscribed:
            forced = sweep(
                where,
                "oversubscribed",
                args,
                "hydra.launcher.n_jobs=2",
                f"protocol.workers={cores}",
            )
            emit("sweep_wall.oversubscribed", forced, "s", workers_per_job=cores, **common)
    emit("sweep_speedup", serial / parallel, "x", **common)
    REPORT.close()


if __name__ == "__main__":
    main()
