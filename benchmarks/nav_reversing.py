"""What reversing costs in navigation: Figs. 7-9 over many seeds, with the trained maps of
``results/paper`` and one trained learned-only (``reacher.reversal=none``).

Each variant runs the three scenarios, nominal and randomised, and prints one JSON row per
scenario and variant: the success rate, the mean contacts per run, the contacts that began
while the fused command drove backwards, and the time it did.  The rows (the docs' table in
docs/ekm.md, "In navigation") compare:

* ``mirror, unlimited, forward avoider``: reversing toward any checkpoint behind, the
  Braitenberg Z of the paper;
* ``mirror, unlimited``: the same with the rear-facing avoider while reversing;
* ``mirror (defaults)``: reversing only toward checkpoints within 0.1 m, rear-facing avoider;
* ``learned only``: the map trained with ``reversal=none`` (it drives forward only).

    python benchmarks/nav_reversing.py [--seeds 20] [--out results/benchmarks/nav_reversing.jsonl]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import tempfile
from pathlib import Path

from common import REPORT, parse_args

from hybridnav.app.config import compose
from hybridnav.app.robustness import run_one, scenario_configs, summarise, sweep_jobs
from hybridnav.app.training import train
from hybridnav.workers import parallel_map

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ("fig7_static_obstacle", "fig8_moving_obstacle", "fig9_changed_environment")
PAPER_MODEL = ROOT / "results" / "paper" / "train" / "indirect" / "ekm.h5"


def learned_only_model(folder: Path) -> Path:
    """The §3.1 protocol at full scale with reversal=none (seed 0), as hnav train runs it."""
    cfg = compose("train", ["reacher.reversal=none", f"paths.output_dir={folder}"])
    with contextlib.redirect_stdout(io.StringIO()):
        return train(cfg)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    args = parse_args(parser)
    with tempfile.TemporaryDirectory() as tmp:
        variants = {
            "mirror, unlimited, forward avoider": (
                PAPER_MODEL,
                ["reacher.mirror_max_distance_m=null", "avoider.when_reversing=same"],
            ),
            "mirror, unlimited": (PAPER_MODEL, ["reacher.mirror_max_distance_m=null"]),
            "mirror (defaults)": (PAPER_MODEL, []),
            "learned only": (learned_only_model(Path(tmp)), []),
        }
        for name, (model, overrides) in variants.items():
            configs = scenario_configs(
                list(SCENARIOS), ["reacher=ekm", f"model={model}", *overrides]
            )
            jobs = sweep_jobs(configs, args.seeds, ["nominal", "randomised"])
            rows = parallel_map(run_one, jobs, args.workers)
            for r in summarise(rows):
                REPORT.emit(
                    f"reversing.{name}.{r.scenario}.{r.variant}",
                    r.mean_contacts,
                    "contacts/run",
                    variant=name,
                    scenario=r.scenario,
                    world=r.variant,
                    runs=r.runs,
                    success_rate=r.success_rate,
                    contacts_reversing=r.contacts_reversing,
                    mean_reversing_s=r.mean_reversing_s,
                    mean_time_to_goal_s=r.mean_time_to_goal_s,
                )
    REPORT.close()


if __name__ == "__main__":
    main()
