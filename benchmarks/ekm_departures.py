"""What each departure from the paper is worth: the §3.1 protocol with one setting changed.

Every variant trains 5 trials x 100,000 steps (seed 0) and tests them with the oracles on
the same targets; it prints one JSON object per variant and, at the end, a Markdown table
(the one in docs/ekm.md, "What departs from the paper").  About 15 s per variant on 2
cores.

    python benchmarks/ekm_departures.py [--steps 100000] [--only NAME ...]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import time
from dataclasses import replace
from typing import Any

from common import REPORT, parse_args

from hybridnav.control.ekm import EkmSettings
from hybridnav.robot.spec import RobotSpec
from hybridnav.trials.arena import Arena
from hybridnav.trials.compiled import CompiledKinematic
from hybridnav.trials.engine import TrialJob, evaluate, run_trials
from hybridnav.trials.protocol import ProtocolSettings
from hybridnav.world.files import load_world, resolve_world

DIRECT = {
    "mapping": "direct",
    "reversal": "none",
    "direction_band_rad": 0.3,
    "exploration_initial_mps": 0.03,
    "exploration_final_mps": 0.03,
}
PAPER_LITERAL = {
    "fallback": "paper",
    "angle_branch": "wrapped",
    "schedule": "constant",
    "matrix_step": "gradient",
    "direction_band_rad": 0.0,
}
# (name, EKM settings changed, protocol settings changed)
VARIANTS: list[tuple[str, dict[str, Any], dict[str, Any]]] = [
    ("indirect: defaults", {}, {}),
    ("indirect: reversal = none (learned only, as the paper)", {"reversal": "none"}, {}),
    ("indirect: mirror learning from the first update", {"mirror_learning_after_updates": 0}, {}),
    ("indirect: paper-literal EKM and 5 mm stop radius", PAPER_LITERAL, {"stop_rule": "radius", "stop_radius_m": 0.005}),
    ("indirect: Eq. 5 fallback = paper (M_k w_k)", {"fallback": "paper"}, {}),
    ("indirect: Eq. 5 fallback = scale", {"fallback": "scale"}, {}),
    ("indirect: angle_branch = neuron", {"angle_branch": "neuron"}, {}),
    ("indirect: Eq. 8 step = gradient (plain)", {"matrix_step": "gradient"}, {}),
    ("indirect: schedule = constant", {"schedule": "constant"}, {}),
    ("indirect: Eq. 4 strict (band 0)", {"direction_band_rad": 0.0}, {}),
    ("indirect: Eq. 4 band 0.3 rad", {"direction_band_rad": 0.3}, {}),
    ("indirect: sigma_final 0.5, anneal 50k", {"sigma_final": 0.5, "anneal_steps": 50_000}, {}),
    ("indirect: exploration 0.03 -> 0.001 m/s", {"exploration_initial_mps": 0.03, "exploration_final_mps": 0.001}, {}),
    ("indirect: stop rule = radius 2 mm", {}, {"stop_rule": "radius"}),
    ("indirect: stop rule = radius 5 mm", {}, {"stop_rule": "radius", "stop_radius_m": 0.005}),
    ("indirect: training tolerance 5 mm", {}, {"train_tolerance_m": 0.005}),
    ("indirect: training targets within 0.08 m", {}, {"train_disc_radius_m": 0.08}),
    ("direct: ekm_direct defaults", DIRECT, {}),
    ("direct: no Eq. 4 band", {**DIRECT, "direction_band_rad": None}, {}),
    ("direct: no exploration", {**DIRECT, "exploration_initial_mps": 0.0, "exploration_final_mps": 0.0}, {}),
    ("direct: 5 mm stop radius", DIRECT, {"stop_rule": "radius", "stop_radius_m": 0.005}),
]  # fmt: skip


def measure(
    name: str, ekm: dict[str, Any], protocol: dict[str, Any], steps: int, seed: int = 0
) -> dict[str, Any]:
    # the §3.1 protocol as hnav train runs it (train.yaml: reversing toward any target)
    settings = replace(EkmSettings(mirror_max_distance_m=None), **ekm)
    rules = replace(ProtocolSettings(train_steps=steps), **protocol)
    arena = Arena.of(RobotSpec(), load_world(resolve_world("open_field")), 8, "slide", 1024, 128)
    start = time.perf_counter()
    testbed = CompiledKinematic(arena)
    jobs = [TrialJob(testbed, settings, rules, seed, r) for r in range(rules.n_trials)]
    with contextlib.redirect_stdout(io.StringIO()):
        outcomes = run_trials(jobs, rules.n_workers())
    ev = evaluate([o.model for o in outcomes], testbed, rules, seed)
    (short, short_oracle), (long, long_oracle) = ev.by_leg.values()
    eps = rules.epsilons_m
    k5, k25 = eps.index(0.005), eps.index(0.025)
    m, o = ev.pooled, ev.oracle

    def clean(x: float) -> float | None:
        return None if math.isnan(x) else round(x, 4)

    return {
        "variant": name,
        "seed": seed,
        "E_mm": clean(1000 * m.mean_positioning_error_m),
        "median_E_mm": clean(1000 * m.median_positioning_error_m),
        "P_5mm": clean(m.reach_probability[k5]),
        "P_25mm": clean(m.reach_probability[k25]),
        "T_25mm_steps_per_m": clean(m.time_to_target_steps_per_m[k25]),
        "T_25mm_ratio_to_oracle": clean(m.time_to_target_steps_per_m[k25] / o.time_to_target_steps_per_m[k25]),
        "capped": clean(m.capped_fraction),
        "max_d_m": clean(max(ev.max_distance_m)),
        "T_25mm_legs_0.1_0.2": clean(short[k25]),
        "oracle_T_25mm_legs_0.1_0.2": clean(short_oracle[k25]),
        "T_25mm_legs_0.4_0.5": clean(long[k25]),
        "oracle_T_25mm_legs_0.4_0.5": clean(long_oracle[k25]),
        "neurons_behind": ev.shape.behind,
        "neurons_behind_with_mirror_images": ev.shape.behind_with_mirror_images,
        "per_trial_E_mm": [round(1000 * t.mean_positioning_error_m, 2) for t in ev.per_trial],
        "wall_s": round(time.perf_counter() - start, 1),
    }  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--only", nargs="*", default=None, help="variants whose name contains any")
    parser.add_argument("--seeds", type=int, default=1, help="seeds 0..N-1, a row each (N > 1)")
    args = parse_args(parser)
    rows = []
    for name, ekm, protocol in VARIANTS:
        if args.only and not any(o in name for o in args.only):
            continue
        for seed in range(args.seeds):
            row = measure(name, ekm, protocol, args.steps, seed)
            if args.seeds > 1:
                row["variant"] = f"{name} (seed {seed})"
            rows.append(row)
            REPORT.row(
                {"name": f"departure.{row['variant']}", "value": row["E_mm"], "unit": "mm", **row}
            )
    print(
        "\n| variant | E [mm] | median E | P(5 mm) | P(25 mm) | T(25 mm) [steps/m] | ÷ oracle | capped | max d_i [m] |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        cells = [
            r[k]
            for k in (
                "E_mm",
                "median_E_mm",
                "P_5mm",
                "P_25mm",
                "T_25mm_steps_per_m",
                "T_25mm_ratio_to_oracle",
                "capped",
                "max_d_m",
            )
        ]
        print(f"| {r['variant']} | " + " | ".join("—" if c is None else f"{c:g}" for c in cells) + " |")  # fmt: skip
    REPORT.close()


if __name__ == "__main__":
    main()
