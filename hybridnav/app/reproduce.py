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

import os
import platform
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from hybridnav.app.config import check_seed, resolved_yaml
from hybridnav.app.paper_report import MAPPINGS, STABLE_FACTOR, report_markdown
from hybridnav.errors import HybridNavError, check_number
from hybridnav.io.files import atomic_write_text
from hybridnav.io.metrics import (
    PaperRow,
    ReachingSummary,
    Reproduction,
    RobustnessDoc,
    RobustnessRow,
    RunDocument,
    ScenarioResult,
    TrainingMetrics,
)
from hybridnav.resources import data_dir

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
    robustness: list[RobustnessRow] = []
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
    scenarios = {
        s: ScenarioResult(RunDocument.read(o.metrics), PAPER_SCENARIOS.get(s, ""))
        for s, o in run_outputs.items()
    }
    prov = provenance(resolved_yaml(cfg), settings.seed)
    prov["git_commit"] = commit
    doc = Reproduction(
        provenance=prov,
        scale=settings.scale,
        scenario_sim=settings.scenario_sim,
        train_sim=settings.train_sim,
        versions=versions(),
        machine={"cpus": os.cpu_count(), "platform": platform.platform(), "cpu": cpu_model()},
        reaching=reaching,
        paper_comparison=comparison_rows(reaching),
        scenarios=scenarios,
        robustness=robustness,
        files={
            "models": {m: str(p) for m, p in models.items()},
            "trajectories": {s: str(o.trajectory) for s, o in run_outputs.items()},
        },
        stage_wall_s=stage_s,
        wall_s=time.perf_counter() - t_start,
    )
    written.append(doc.write(out / "metrics.json"))
    written.append(atomic_write_text(out / "REPORT.md", report_markdown(doc, written)))
    return written


def _stage(k: int, n: int, what: str) -> None:
    print(f"[{k}/{n}] {what}", flush=True)


PAPER_NAVIGATION = ", navigation=paper"
"""How the robustness rows of the paper's navigation are labelled."""


def _robustness(settings: Settings, model: Path) -> list[RobustnessRow]:
    from hybridnav.app.robustness import VARIANTS, run_sweep, scenario_configs

    overrides = [f"model={model}", f"sim={settings.scenario_sim}"]
    configs = scenario_configs(list(settings.scenarios), overrides)
    # the paper's navigation beside the defaults (no sensed map, no recovery, its checkpoints)
    paper = scenario_configs(list(settings.scenarios), [*overrides, "navigation=paper"])
    configs.update({f"{name}{PAPER_NAVIGATION}": config for name, config in paper.items()})
    workers = settings.workers or os.cpu_count() or 1
    target = settings.out_dir / "robustness"
    run_sweep(configs, settings.robustness_seeds, list(VARIANTS), workers, target)
    return RobustnessDoc.read(target / "robustness.json").table


def stable_step(steps: np.ndarray, error_m: np.ndarray, factor: float = STABLE_FACTOR) -> int:
    """The first test step from which the trials' mean E stays within ``factor`` × its final value."""
    mean = np.nanmean(np.asarray(error_m, dtype=float).reshape(-1, len(steps)), axis=0)
    ok = mean <= factor * mean[-1]
    # the last test at which E was still outside the band; the one after it
    outside = np.flatnonzero(~ok)
    first = 0 if not len(outside) else int(outside[-1]) + 1
    return int(steps[min(first, len(steps) - 1)])


def reaching_summary(model_path: Path) -> ReachingSummary:
    """The §3.1 figures of one trained model, read from its ``metrics.json`` and ``ekm.h5``."""
    from hybridnav.io.ekm_file import read_model

    doc = TrainingMetrics.read(model_path.parent / "metrics.json")
    curve = read_model(model_path).curve
    stable = None
    if curve is not None and len(curve.steps) > 1:
        stable = stable_step(curve.steps, curve.mean_positioning_error_m)
    legs = doc.time_to_target_by_leg
    return ReachingSummary(
        mapping=doc.mapping,
        model=str(model_path),
        n_trials=doc.n_trials,
        n_targets=doc.n_targets,
        train_steps=curve.steps[-1].item() if curve is not None else None,
        E_mm=doc.E_mm,
        median_E_mm=1000 * doc.pooled.median_positioning_error_m,
        trial_E_mm=[t.figures.E_mm for t in doc.per_trial],
        P_5mm=doc.P_5mm,
        P_25mm=doc.P_25mm,
        T_5mm=doc.T_5mm,
        T_25mm=doc.T_25mm,
        oracle_T_25mm=doc.oracle.T(0.025),
        oracle_E_mm=doc.oracle.E_mm,
        max_d_m=doc.max_sensory_distance_m,
        capped_fraction=doc.pooled.capped_fraction,
        stable_step=stable,
        train_wall_s=doc.timing.get("train_wall_s"),
        T_25mm_short_legs=legs.get("0.1-0.2", {}).get("ekm", {}).get("0.025"),
        oracle_T_25mm_short_legs=legs.get("0.1-0.2", {}).get("oracle", {}).get("0.025"),
        T_25mm_long_legs=legs.get("0.4-0.5", {}).get("ekm", {}).get("0.025"),
        oracle_T_25mm_long_legs=legs.get("0.4-0.5", {}).get("oracle", {}).get("0.025"),
        neurons_behind=doc.map_shape.get("behind"),
        neurons_behind_with_mirror_images=doc.map_shape.get("behind_with_mirror_images"),
        neurons_per_sector=doc.map_shape.get("neurons_per_sector"),
    )


def comparison_rows(reaching: Mapping[str, Any]) -> list[PaperRow]:
    """The paper's figures next to the measured ones, with a verdict where one applies.

    ``reaching`` maps a mapping to its :class:`ReachingSummary` (or any mapping of its keys).
    """
    rows = []
    for fig in PAPER_FIGURES:
        value = reaching[fig.mapping].get(fig.key)
        verdict = None
        if fig.better is not None and value is not None:
            verdict = "as good or better" if fig.better(float(value)) else "not reached"
        rows.append(
            PaperRow(fig.index, fig.mapping, fig.paper, value, fig.unit, fig.where, verdict)
        )
    return rows


def cpu_model() -> str:
    """The processor's model name (bit-identical results are promised on the same model)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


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
