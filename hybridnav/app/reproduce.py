"""``hnav reproduce``: the paper's Section 3 from scratch, into one folder.

It trains both mappings with the §3.1 protocol (each training ends with the §3.1 test of
every trial next to the oracles), drives the three scenarios of Figs. 7-9 with the trained
indirect map, runs each scenario again over many seeds (beyond the paper), and writes:

* ``fig4_positioning_error``, ``fig5_reaching``, ``fig6_self_organisation`` and one figure
  per scenario (``fig7_static_obstacle`` ...), each as PNG and PDF;
* ``metrics.json``: every measured figure, the paper's figure beside it, provenance;
* ``REPORT.md``: the same as tables, with the config, versions, commit and run times;
* ``train/<mapping>/`` and ``runs/<scenario>/``: the parts' own files (models, trajectories).

Nothing here measures anything itself: the numbers are read back from the files the parts
wrote, so the report says exactly what ``hnav train`` and ``hnav run`` would.
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from hybridnav.app.config import check_seed
from hybridnav.errors import HybridNavError, check_number
from hybridnav.io.files import read_json_object
from hybridnav.resources import data_dir

SCHEMA = "hybridnav.reproduction"
SCHEMA_VERSION = 1
MAPPINGS = ("indirect", "direct")
STABLE_FACTOR = 1.5
"""Fig. 4's "E began to stabilise at": the first test from which E stays within this factor
of its final value (the paper does not define it)."""
_PACKAGES = ("numpy", "numba", "hydra-core", "omegaconf", "h5py", "matplotlib", "shapely")


@dataclass(frozen=True, slots=True)
class PaperFigure:
    """One figure the paper reports, and how to compare a measurement with it.

    Attributes:
        index: what is measured, in the paper's words.
        mapping: ``indirect`` or ``direct``.
        key: the measured value's key in :func:`reaching_summary`.
        paper: the paper's statement, as text (``"3 mm"``, ``"> 0.9"``).
        better: whether a measured value is at least as good as the paper's, or None when
            the figure describes the map rather than its quality (e.g. the largest d_i).
        unit: how the measured value is shown.
        where: the place in the paper.
    """

    index: str
    mapping: str
    key: str
    paper: str
    better: Callable[[float], bool] | None
    unit: str
    where: str


PAPER_FIGURES = (
    PaperFigure("E", "indirect", "E_mm", "3 mm", lambda v: v <= 3.0, "mm", "§3.1, Fig. 4"),
    PaperFigure("E", "direct", "E_mm", "8 mm", lambda v: v <= 8.0, "mm", "§3.1, Fig. 4"),
    PaperFigure("P(5 mm)", "indirect", "P_5mm", "> 0.9", lambda v: v > 0.9, "", "Fig. 5a"),
    PaperFigure("P(5 mm)", "direct", "P_5mm", "< 0.9", None, "", "Fig. 5a"),
    PaperFigure("P(25 mm)", "indirect", "P_25mm", "≈ 1", lambda v: v >= 0.99, "", "Fig. 5a"),
    PaperFigure("T(25 mm)", "indirect", "T_25mm", "≈ 9 steps/m", lambda v: v <= 9.0, "steps/m", "Fig. 5b"),
    PaperFigure("T(25 mm)", "direct", "T_25mm", "≈ 17.5 steps/m", lambda v: v <= 17.5, "steps/m", "Fig. 5b"),
    PaperFigure("largest d_i", "indirect", "max_d_m", "0.16 m", None, "m", "Fig. 6b"),
    PaperFigure("largest d_i", "direct", "max_d_m", "0.11 m", None, "m", "Fig. 6a"),
    PaperFigure("E stabilises at", "indirect", "stable_step", "≈ 50,000 steps", None, "steps", "Fig. 4"),
    PaperFigure("E stabilises at", "direct", "stable_step", "≈ 50,000 steps", None, "steps", "Fig. 4"),
)  # fmt: skip

PAPER_SCENARIOS = {
    "fig7_static_obstacle": "goes around the unforeseen obstacle and reaches the goal (Fig. 7)",
    "fig8_moving_obstacle": "dodges the circling robot and reaches the goal (Fig. 8)",
    "fig9_changed_environment": "replans through the other doorway and reaches the goal (Fig. 9)",
}


@dataclass(frozen=True, slots=True)
class Settings:
    """The ``hnav reproduce`` config (``conf/reproduce.yaml``), checked."""

    scale: str
    seed: int
    out_dir: Path
    scenario_sim: str
    train_sim: str
    workers: int
    mappings: dict[str, str]
    scenarios: tuple[str, ...]
    robustness_seeds: int

    @classmethod
    def of(cls, cfg: DictConfig) -> Settings:
        """Check every key, naming it in the error."""
        protocols = sorted(p.stem for p in (data_dir("conf") / "protocol").glob("*.yaml"))
        if cfg.scale not in protocols:
            raise HybridNavError(
                f"scale: must be one of {', '.join(protocols)} (conf/protocol), got {cfg.scale!r}"
            )
        mappings = dict(cfg.mappings)
        if set(mappings) != set(MAPPINGS):
            raise HybridNavError(
                f"mappings: must name a reacher for exactly {' and '.join(MAPPINGS)}, "
                f"got {', '.join(map(str, mappings)) or 'none'}"
            )
        if not cfg.scenarios:
            raise HybridNavError("scenarios: give at least one experiment name")
        return cls(
            scale=str(cfg.scale),
            seed=check_seed(cfg.seed),
            out_dir=Path(str(cfg.out_dir)),
            scenario_sim=str(cfg.scenario_sim),
            train_sim=str(cfg.train_sim),
            workers=int(check_number("workers", cfg.workers, ge=0, integer=True)),
            mappings={str(k): str(v) for k, v in mappings.items()},
            scenarios=tuple(str(s) for s in cfg.scenarios),
            robustness_seeds=int(
                check_number("robustness_seeds", cfg.robustness_seeds, ge=0, integer=True)
            ),
        )


def part_overrides(settings: Settings) -> tuple[dict[str, list[str]], dict[str, list[str]]]:
    """The ``train`` overrides of each mapping and the ``run`` overrides of each scenario,
    each checked (one line naming the bad one).

    The run overrides lack ``model=``: the model exists only once training has run.
    """
    from hybridnav.app.overrides import check_overrides

    train = {}
    for mapping in MAPPINGS:
        train[mapping] = [
            f"reacher={settings.mappings[mapping]}",
            f"protocol={settings.scale}",
            f"protocol.workers={settings.workers}",
            f"seed={settings.seed}",
            f"sim={settings.train_sim}",
            f"paths.output_dir={settings.out_dir / 'train' / mapping}",
        ]
        check_overrides("train", train[mapping])
    runs = {}
    for scenario in settings.scenarios:
        runs[scenario] = [
            f"experiment={scenario}",
            f"seed={settings.seed}",
            f"sim={settings.scenario_sim}",
        ]
        check_overrides("run", runs[scenario])
    return train, runs


def _check_mapping(cfg: DictConfig, mapping: str, reacher: str) -> None:
    if cfg.reacher.get("mapping") != mapping:
        raise HybridNavError(
            f"mappings.{mapping}: reacher={reacher} trains the {cfg.reacher.get('mapping')} mapping"
        )


def reproduce(cfg: DictConfig, started: float | None = None) -> list[Path]:
    """Run the whole reproduction described by ``cfg``; returns the files written."""
    from hybridnav.app import navigation, training
    from hybridnav.app.config import compose
    from hybridnav.app.figures import draw_figures
    from hybridnav.io.provenance import git_commit, provenance
    from hybridnav.io.trajectory import read_trajectory
    from hybridnav.plots.run import save_run_figure

    t_start = time.perf_counter() if started is None else started
    settings = Settings.of(cfg)
    commit = git_commit()  # before anything is written: a rewritten tracked file is not a change
    out = settings.out_dir
    stage_s: dict[str, float] = {}
    n_stages = 3 + (settings.robustness_seeds > 0)
    train_args, run_args = part_overrides(settings)
    train_cfgs = {m: compose("train", overrides=a) for m, a in train_args.items()}
    for mapping, train_cfg in train_cfgs.items():
        _check_mapping(train_cfg, mapping, settings.mappings[mapping])
    _stage(1, n_stages, "training both mappings with the §3.1 protocol")
    models: dict[str, Path] = {}
    for mapping in MAPPINGS:
        t0 = time.perf_counter()
        models[mapping] = training.train(train_cfgs[mapping])
        stage_s[f"train_{mapping}"] = time.perf_counter() - t0
    _stage(2, n_stages, "driving the scenarios of Figs. 7-9 with the trained indirect map")
    t0 = time.perf_counter()
    run_outputs = {}
    for scenario, args in run_args.items():
        run_cfg = compose(
            "run",
            overrides=[
                *args,
                f"model={models['indirect']}",
                f"paths.output_dir={out / 'runs' / scenario}",
            ],
        )
        run_outputs[scenario] = navigation.run(run_cfg)
    stage_s["scenarios"] = time.perf_counter() - t0
    robustness: list[dict[str, Any]] = []
    if settings.robustness_seeds:
        _stage(3, n_stages, f"each scenario over {settings.robustness_seeds} seeds")
        t0 = time.perf_counter()
        robustness = _robustness(settings, models["indirect"])
        stage_s["robustness"] = time.perf_counter() - t0
    _stage(n_stages, n_stages, "drawing Figs. 4-9 and writing the report")
    t0 = time.perf_counter()
    written = draw_figures([models[m].parent for m in MAPPINGS], out)
    for scenario, output in run_outputs.items():
        written += save_run_figure(read_trajectory(output.trajectory), out / scenario)
    stage_s["figures"] = time.perf_counter() - t0
    reaching = {m: reaching_summary(models[m]) for m in MAPPINGS}
    scenarios = {s: read_json_object(o.metrics) for s, o in run_outputs.items()}
    prov = provenance(OmegaConf.to_yaml(cfg, resolve=True), settings.seed)
    prov["git_commit"] = commit
    doc = {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        **prov,
        "scale": settings.scale,
        "scenario_sim": settings.scenario_sim,
        "train_sim": settings.train_sim,
        "versions": versions(),
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform()},
        "reaching": reaching,
        "paper_comparison": comparison_rows(reaching),
        "scenarios": {s: {**m, "paper": PAPER_SCENARIOS.get(s, "")} for s, m in scenarios.items()},
        "robustness": robustness,
        "files": {
            "models": {m: str(p) for m, p in models.items()},
            "trajectories": {s: str(o.trajectory) for s, o in run_outputs.items()},
        },
        "stage_wall_s": stage_s,
        "wall_s": time.perf_counter() - t_start,
    }
    from hybridnav.io.files import atomic_write_text

    written.append(
        atomic_write_text(out / "metrics.json", json.dumps(doc, indent=2, allow_nan=False) + "\n")
    )
    written.append(atomic_write_text(out / "REPORT.md", report_markdown(doc, written)))
    return written


def _stage(k: int, n: int, what: str) -> None:
    print(f"[{k}/{n}] {what}", flush=True)


def _robustness(settings: Settings, model: Path) -> list[dict[str, Any]]:
    from hybridnav.app.robustness import VARIANTS, run_sweep, scenario_configs

    configs = scenario_configs(
        list(settings.scenarios), [f"model={model}", f"sim={settings.scenario_sim}"]
    )
    workers = settings.workers or os.cpu_count() or 1
    target = settings.out_dir / "robustness"
    run_sweep(configs, settings.robustness_seeds, list(VARIANTS), workers, target)
    doc = read_json_object(target / "robustness.json")
    table = doc.get("table")
    return list(table) if isinstance(table, list) else []


def stable_step(steps: np.ndarray, error_m: np.ndarray, factor: float = STABLE_FACTOR) -> int:
    """The first test step from which the trials' mean E stays within ``factor`` × its final value."""
    mean = np.nanmean(np.asarray(error_m, dtype=float).reshape(-1, len(steps)), axis=0)
    ok = mean <= factor * mean[-1]
    # the last test at which E was still outside the band; the one after it
    outside = np.flatnonzero(~ok)
    first = 0 if not len(outside) else int(outside[-1]) + 1
    return int(steps[min(first, len(steps) - 1)])


def reaching_summary(model_path: Path) -> dict[str, Any]:
    """The §3.1 figures of one trained model, read from its ``metrics.json`` and ``ekm.h5``."""
    from hybridnav.io.ekm_file import read_model

    doc = read_json_object(model_path.parent / "metrics.json")
    model = read_model(model_path)

    def at(key: str, eps: str) -> float | None:
        value = doc[key].get(eps)
        return None if value is None else float(value)

    t_25 = at("time_to_target_steps_per_m", "0.025")
    oracle_t = doc["oracle"]["time_to_target_steps_per_m"].get("0.025")
    summary = {
        "mapping": doc["mapping"],
        "model": str(model_path),
        "n_trials": doc["n_trials"],
        "n_targets": doc["n_targets"],
        "train_steps": model.curve.steps[-1].item() if model.curve is not None else None,
        "E_mm": 1000 * float(doc["mean_positioning_error_m"]),
        "median_E_mm": 1000 * float(doc["median_positioning_error_m"]),
        "trial_E_mm": [1000 * float(t["mean_positioning_error_m"]) for t in doc["per_trial"]],
        "P_5mm": at("reach_probability", "0.005"),
        "P_25mm": at("reach_probability", "0.025"),
        "T_5mm": at("time_to_target_steps_per_m", "0.005"),
        "T_25mm": t_25,
        "oracle_T_25mm": oracle_t,
        "oracle_E_mm": 1000 * float(doc["oracle"]["mean_positioning_error_m"]),
        "max_d_m": float(doc["max_sensory_distance_m"]),
        "capped_fraction": float(doc["capped_fraction"]),
        "stable_step": None,
        "train_wall_s": doc.get("timing", {}).get("train_wall_s"),
    }
    if model.curve is not None and len(model.curve.steps) > 1:
        summary["stable_step"] = stable_step(
            model.curve.steps, model.curve.mean_positioning_error_m
        )
    return summary


def comparison_rows(reaching: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """The paper's figures next to the measured ones, with a verdict where one applies."""
    rows = []
    for fig in PAPER_FIGURES:
        value = reaching[fig.mapping].get(fig.key)
        verdict = None
        if fig.better is not None and value is not None:
            verdict = "as good or better" if fig.better(float(value)) else "not reached"
        rows.append(
            {
                "index": fig.index,
                "mapping": fig.mapping,
                "paper": fig.paper,
                "measured": value,
                "unit": fig.unit,
                "where": fig.where,
                "verdict": verdict,
            }
        )
    return rows


def versions() -> dict[str, str]:
    """Python's and the numeric stack's versions (pybullet's too, where installed)."""
    found = {"python": platform.python_version()}
    for name in (*_PACKAGES, "pybullet"):
        try:
            found[name] = version(name)
        except PackageNotFoundError:
            continue
    from hybridnav import __version__

    found["hybridnav"] = __version__
    return found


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


def _scenario_rows(doc: dict[str, Any]) -> list[list[str]]:
    rows = []
    for name, m in doc["scenarios"].items():
        ratio = "—" if m.get("path_ratio") is None else f"{m['path_ratio']:.2f}"
        to_goal = "—" if m.get("time_to_goal_s") is None else f"{m['time_to_goal_s']:.1f} s"
        rows.append(
            [
                f"[{name}]({name}.png)",
                m.get("paper", ""),
                f"**{m['outcome']}**",
                to_goal,
                ratio,
                str(m["contacts"]),
                f"{1000 * m['min_clearance_m']:.1f} mm",
                f"{m['replans']} ({m['plan_changes']} changed the plan)",
            ]
        )
    return rows


def _robustness_rows(doc: dict[str, Any]) -> list[list[str]]:
    rows = []
    for r in doc["robustness"]:
        ratio = "—" if r["mean_path_ratio"] is None else f"{r['mean_path_ratio']:.2f}"
        rows.append(
            [
                r["scenario"],
                r["variant"],
                str(r["runs"]),
                f"{r['success_rate']:.0%}",
                f"{r['mean_contacts']:.2f}",
                ratio,
            ]
        )
    return rows


def report_markdown(doc: dict[str, Any], written: Sequence[Path]) -> str:
    """``REPORT.md``: what was measured against the paper, and what made it."""
    out = ["# hybridnav: the paper's Section 3, reproduced", ""]
    reach = doc["reaching"]
    ind = reach["indirect"]
    out += [
        f"Made by `hnav reproduce` (scale `{doc['scale']}`, seed {doc['seed']}, training on "
        f"the {doc['train_sim']} backend, scenarios on the {doc['scenario_sim']} backend) in "
        f"**{doc['wall_s']:.0f} s** on {doc['machine']['cpus']} "
        f"core(s), {doc['created_utc']}, hybridnav {doc['hybridnav_version']} at commit "
        f"`{doc['git_commit']}`.",
        "",
        f"Each mapping: {ind['n_trials']} trial(s) of {_fmt(ind['train_steps'], 'steps')}, "
        f"tested on {ind['n_targets']} random targets per trial (§3.1). The scenarios run with "
        "the indirect map's best trial.",
        "",
        "## Target reaching (§3.1, Figs. 4-6)",
        "",
    ]
    rows = []
    for row in doc["paper_comparison"]:
        verdict = {"as good or better": "✓", "not reached": "✗ not reached"}.get(row["verdict"], "")
        rows.append(
            [
                f"{row['index']}, {row['mapping']}",
                row["paper"],
                f"**{_fmt(row['measured'], row['unit'])}**",
                verdict,
                row["where"],
            ]
        )
    out += _table(["figure", "paper", "measured", "", "where"], rows)
    out += [
        "",
        f"E stabilises: the first test from which the trials' mean E stays within "
        f"{STABLE_FACTOR:g} × its final value. T(25 mm) of the oracle (it knows the robot "
        f"model exactly) on the same targets: {_fmt(ind['oracle_T_25mm'], 'steps/m')}.",
        "",
        *_table(
            ["mapping", "E per trial", "median E", "T(5 mm)", "capped tests", "training wall"],
            [
                [
                    m,
                    ", ".join(f"{e:.2f}" for e in reach[m]["trial_E_mm"]) + " mm",
                    _fmt(reach[m]["median_E_mm"], "mm"),
                    _fmt(reach[m]["T_5mm"], "steps/m"),
                    f"{reach[m]['capped_fraction']:.1%}",
                    "—"
                    if reach[m]["train_wall_s"] is None
                    else f"{reach[m]['train_wall_s']:.1f} s",
                ]
                for m in MAPPINGS
            ],
        ),
        "",
        "![Fig. 4](fig4_positioning_error.png) ![Fig. 5](fig5_reaching.png)",
        "",
        "![Fig. 6](fig6_self_organisation.png)",
        "",
        "## Navigation (§3.2, Figs. 7-9)",
        "",
    ]
    out += _table(
        [
            "scenario",
            "paper",
            "outcome",
            "time to goal",
            "path ÷ shortest",
            "contacts",
            "min clearance",
            "replans",
        ],
        _scenario_rows(doc),
    )
    out += [""]
    out += [f"![{name}]({name}.png)" for name in doc["scenarios"]]
    if doc["robustness"]:
        out += [
            "",
            "### Beyond the paper: each scenario over many seeds",
            "",
            "Nominal: the world as shipped, a new noise seed per run. Randomised: the obstacle, "
            "the circling robot's phase and speed, or the closing time also drawn from the seed.",
            "",
        ]
        out += _table(
            ["scenario", "variant", "runs", "reached", "mean contacts", "path ÷ shortest"],
            _robustness_rows(doc),
        )
    out += ["", "## What made this", ""]
    out += _table(
        ["stage", "wall time"], [[k, f"{v:.1f} s"] for k, v in doc["stage_wall_s"].items()]
    )
    out += [
        "",
        "Versions: " + ", ".join(f"{k} {v}" for k, v in doc["versions"].items()) + ".",
        "",
        "The config (`hnav reproduce` composes `conf/reproduce.yaml`; each part's full config is "
        "in its own `metrics.json` under `train/` and `runs/`):",
        "",
        "```yaml",
        doc["config_yaml"].rstrip(),
        "```",
        "",
        "Files: " + ", ".join(f"`{p.name}`" for p in written if p.parent == written[0].parent),
        "",
    ]
    return "\n".join(out)
