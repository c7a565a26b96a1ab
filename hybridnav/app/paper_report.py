"""``REPORT.md`` of ``hnav reproduce``: the paper's figures beside the measured ones.

Rendered from the :class:`~hybridnav.io.metrics.Reproduction` document alone, so the report
says exactly what ``results/paper/metrics.json`` holds.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hybridnav.io.metrics import Reproduction

MAPPINGS = ("indirect", "direct")
STABLE_FACTOR = 1.5
"""Fig. 4's "E began to stabilise at": the first test from which E stays within this factor
of its final value (the paper does not define it)."""


def _fmt(value: Any, unit: str) -> str:
    if value is None:
        return "—"
    if unit == "steps":
        return f"{int(value):,} steps"
    if unit == "mm":
        return f"{value:.2f} mm"
    if unit == "m":
        return f"{value:.3f} m"
    if unit == "steps/m":
        return f"{value:.2f} steps/m"
    return f"{value:.3f}"


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines


def _contacts(n: int, surfaces: tuple[str, ...]) -> str:
    """``1 (walls[3], a jamb of doorway 'lower')``: the count, and what each contact was with."""
    return f"{n} ({'; '.join(surfaces)})" if surfaces else str(n)


def _against(value: float | None, oracle: float | None) -> str:
    return f"{_fmt(value, 'steps/m')} ({'—' if oracle is None else f'{oracle:.2f}'})"


def _behind_the_robot(reach: dict[str, Any]) -> list[str]:
    """Beyond the paper: T by leg length, and how much of Fig. 6's circle each map covers."""
    rows = []
    for m in MAPPINGS:
        r = reach[m]
        if r.neurons_per_sector is None:  # a document from before they were kept
            return []
        rows.append(
            [
                m,
                _against(r.T_25mm_short_legs, r.oracle_T_25mm_short_legs),
                _against(r.T_25mm_long_legs, r.oracle_T_25mm_long_legs),
                f"{r.neurons_behind:.1f}"
                + (
                    f" ({r.neurons_behind_with_mirror_images:.1f} with the mirror images)"
                    if r.neurons_behind_with_mirror_images != r.neurons_behind
                    else ""
                ),
                " ".join(f"{c:.0f}" for c in r.neurons_per_sector),
            ]
        )
    return [
        "T(25 mm) on short and long legs (the oracle's in brackets), and how many neurons "
        "encode a target behind the robot (|α_i| ≥ 2.9 rad, d_i ≥ 0.05 m; the paper's "
        "α = ±3 clusters), means over the trials:",
        "",
        *_table(
            [
                "mapping",
                "T, legs 0.1-0.2 m",
                "T, legs 0.4-0.5 m",
                "neurons behind",
                "neurons per 45° of α, from −π",
            ],
            rows,
        ),
        "",
    ]


def _scenario_rows(doc: Reproduction) -> list[list[str]]:
    rows = []
    for name, scenario in doc.scenarios.items():
        m = scenario.run.metrics
        ratio = "—" if m.path_ratio is None else f"{m.path_ratio:.2f}"
        to_goal = "—" if m.time_to_goal_s is None else f"{m.time_to_goal_s:.1f} s"
        rows.append(
            [
                f"[{name}]({name}.png)",
                scenario.paper,
                f"**{m.outcome}**",
                to_goal,
                ratio,
                _contacts(m.contacts, m.contact_surfaces),
                f"{1000 * m.min_clearance_m:.1f} mm",
                f"{m.replans} ({m.plan_changes} changed the plan)",
            ]
        )
    return rows


def _robustness_rows(doc: Reproduction) -> list[list[str]]:
    rows = []
    for r in doc.robustness:
        ratio = "—" if r.mean_path_ratio is None else f"{r.mean_path_ratio:.2f}"
        rows.append(
            [
                r.scenario,
                r.variant,
                str(r.runs),
                f"{r.success_rate:.0%}",
                f"{r.mean_contacts:.2f}",
                ratio,
                "—" if r.mean_stalls is None else f"{r.mean_stalls:.2f}",
            ]
        )
    return rows


def paper_table(doc: Reproduction) -> list[str]:
    """The paper's figures beside the measured ones, as Markdown table lines."""
    rows = []
    for row in doc.paper_comparison:
        verdict = {"as good or better": "✓", "not reached": "✗ not reached"}.get(
            row.verdict or "", ""
        )
        rows.append(
            [
                f"{row.index}, {row.mapping}",
                row.paper,
                f"**{_fmt(row.measured, row.unit)}**",
                verdict,
                row.where,
            ]
        )
    return _table(["figure", "paper", "measured", "", "where"], rows)


def scenario_table(doc: Reproduction) -> list[str]:
    """The §3.2 scenarios, as Markdown table lines."""
    header = ["scenario", "paper", "outcome", "time to goal", "path ÷ shortest", "contacts",
              "min clearance", "replans"]  # fmt: skip
    return _table(header, _scenario_rows(doc))


def report_markdown(doc: Reproduction, written: Sequence[Path]) -> str:
    """``REPORT.md``: what was measured against the paper, and what made it."""
    out = ["# hybridnav: the paper's Section 3, reproduced", ""]
    reach = doc.reaching
    ind = reach["indirect"]
    prov = doc.provenance
    out += [
        f"Made by `hnav reproduce` (scale `{doc.scale}`, seed {prov['seed']}, training on "
        f"the {doc.train_sim} backend, scenarios on the {doc.scenario_sim} backend) in "
        f"**{doc.wall_s:.0f} s** on {doc.machine['cpus']} "
        f"core(s), {prov['created_utc']}, hybridnav {prov['hybridnav_version']} at commit "
        f"`{prov['git_commit']}`.",
        "",
        f"Each mapping: {ind.n_trials} trial(s) of {_fmt(ind.train_steps, 'steps')}, "
        f"tested on {ind.n_targets} random targets per trial (§3.1). The scenarios run with "
        "the indirect map's best trial.",
        "",
        "## Target reaching (§3.1, Figs. 4-6)",
        "",
    ]
    out += paper_table(doc)
    out += [
        "",
        f"E stabilises: the first test from which the trials' mean E stays within "
        f"{STABLE_FACTOR:g} × its final value. T(25 mm) of the oracle (it knows the robot "
        f"model exactly) on the same targets: {_fmt(ind.oracle_T_25mm, 'steps/m')}.",
        "",
        *_table(
            ["mapping", "E per trial", "median E", "T(5 mm)", "capped tests", "training wall"],
            [
                [
                    m,
                    ", ".join(f"{e:.2f}" for e in reach[m].trial_E_mm) + " mm",
                    _fmt(reach[m].median_E_mm, "mm"),
                    _fmt(reach[m].T_5mm, "steps/m"),
                    f"{reach[m].capped_fraction:.1%}",
                    "—" if reach[m].train_wall_s is None else f"{reach[m].train_wall_s:.1f} s",
                ]
                for m in MAPPINGS
            ],
        ),
        "",
        *_behind_the_robot(reach),
        "![Fig. 4](fig4_positioning_error.png) ![Fig. 5](fig5_reaching.png)",
        "",
        "![Fig. 6](fig6_self_organisation.png)",
        "",
        "## Navigation (§3.2, Figs. 7-9)",
        "",
    ]
    out += scenario_table(doc)
    out += [""]
    out += [f"![{name}]({name}.png)" for name in doc.scenarios]
    if doc.robustness:
        out += [
            "",
            "### Beyond the paper: each scenario over many seeds",
            "",
            "Nominal: the world as shipped, a new noise seed per run. Randomised: the obstacle, "
            "the circling robot's phase and speed, or the closing time also drawn from the seed. "
            "Rows marked navigation=paper run the paper's navigation (no sensed map, no "
            "recovery, checkpoints without the clearance margin); the others the defaults.",
            "",
        ]
        out += _table(
            [
                "scenario", "variant", "runs", "reached", "mean contacts", "path ÷ shortest",
                "stalls per run",
            ],
            _robustness_rows(doc),
        )  # fmt: skip
    out += ["", "## What made this", ""]
    out += _table(["stage", "wall time"], [[k, f"{v:.1f} s"] for k, v in doc.stage_wall_s.items()])
    out += [
        "",
        "Versions: " + ", ".join(f"{k} {v}" for k, v in doc.versions.items()) + ".",
        "",
        "The config (`hnav reproduce` composes `conf/reproduce.yaml`; each part's full config is "
        "in its own `metrics.json` under `train/` and `runs/`):",
        "",
        "```yaml",
        str(prov["config_yaml"]).rstrip(),
        "```",
        "",
        "Files: " + ", ".join(f"`{p.name}`" for p in written if p.parent == written[0].parent),
        "",
    ]
    return "\n".join(out)
