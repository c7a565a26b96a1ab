"""Navigation that never stalls (issue 16), measured: the generated floor-plan suite and the
paper's scenarios over many seeds, with the defaults and with the paper's navigation.

Trains the indirect EKM with the §3.1 protocol (seed 0, as ``hnav train``), then runs
``hnav robustness``'s sweeps, each into a folder of ``--out`` (``runs.jsonl``,
``robustness.json``, ``robustness.md``):

* ``suite``: the 200 worlds of ``conf/suite/floorplans.yaml`` x ``--suite-seeds`` seeds;
* ``suite_paper_navigation``: the same with ``navigation=paper``;
* ``scenarios_kinematic`` / ``scenarios_pybullet``: Figs. 7-9, the plain rooms and the
  U-trap over ``--seeds`` seeds, nominal and randomised, on each backend;
* ``scenarios_paper_navigation``: the same on the kinematic backend with ``navigation=paper``.

It prints one line per sweep with its wall time (the suite's budget: 200 worlds x 5 seeds in
at most 2 minutes on 2 cores) and the simulated time over wall time.

    python benchmarks/nav_robustness.py [--seeds 100] [--suite-seeds 5] [--out results/navigation]
        [--only suite scenarios_pybullet ...]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from hybridnav.app.config import compose
from hybridnav.app.robustness import VARIANTS, run_sweep, scenario_configs
from hybridnav.app.training import train
from hybridnav.io.files import atomic_write_text
from hybridnav.io.metrics import RobustnessDoc

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = [
    "plain_three_rooms",
    "fig7_static_obstacle",
    "fig8_moving_obstacle",
    "fig9_changed_environment",
    "concave_trap",
]


def sweeps(model: Path, seeds: int, suite_seeds: int) -> dict[str, tuple[dict, int]]:
    """Each sweep's configs (by row label) and its seeds."""
    ekm = ["reacher=ekm", f"model={model}"]
    return {
        "suite": (scenario_configs([], ekm, suites=["floorplans"]), suite_seeds),
        "suite_paper_navigation": (
            scenario_configs([], [*ekm, "navigation=paper"], suites=["floorplans"]),
            suite_seeds,
        ),
        "scenarios_kinematic": (scenario_configs(SCENARIOS, [f"model={model}"]), seeds),
        "scenarios_pybullet": (
            scenario_configs(SCENARIOS, [f"model={model}", "sim=pybullet"]),
            seeds,
        ),
        "scenarios_paper_navigation": (
            scenario_configs(SCENARIOS, [f"model={model}", "navigation=paper"]),
            seeds,
        ),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=100)
    parser.add_argument("--suite-seeds", type=int, default=5)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "navigation")
    parser.add_argument("--only", nargs="*", default=None)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    model_dir = args.out / "model"
    model = model_dir / "ekm.h5"
    if not model.is_file():
        train(compose("train", [f"paths.output_dir={model_dir}"]))
    figures = []
    for name, (configs, seeds) in sweeps(model, args.seeds, args.suite_seeds).items():
        if args.only and name not in args.only:
            continue
        t0 = time.perf_counter()
        run_sweep(configs, seeds, list(VARIANTS), args.workers, args.out / name)
        wall_s = time.perf_counter() - t0
        doc = RobustnessDoc.read(args.out / name / "robustness.json")
        runs = sum(r.runs for r in doc.table)
        row = {
            "sweep": name,
            "runs": runs,
            "wall_s": round(wall_s, 1),
            "simulated_s": round(doc.simulated_s),
            "realtime_factor": round(doc.simulated_s / wall_s),
            "workers": args.workers,
        }
        figures.append(row)
        print(json.dumps(row), flush=True)
    if figures:
        summary = args.out / "sweeps.jsonl"
        old = summary.read_text().splitlines() if summary.is_file() else []
        kept = [
            line for line in old if json.loads(line)["sweep"] not in {f["sweep"] for f in figures}
        ]
        atomic_write_text(
            summary, "".join(f"{line}\n" for line in kept + [json.dumps(f) for f in figures])
        )


if __name__ == "__main__":
    main()
