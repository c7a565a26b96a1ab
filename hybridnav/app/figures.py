"""``hnav figures``: the paper's Figs. 4-6 from stored results, without retraining.

Given run folders (a single ``hnav train`` run, a multirun sweep over the mappings, or any
folders holding ``ekm.h5`` files), it reads every model file below them and the
``metrics.json`` beside each, one per mapping, and draws:

* Fig. 4: E against training steps, from each model file's training curve;
* Fig. 5: P(epsilon) and T(epsilon) after training, from ``metrics.json`` (per trial),
  with the oracle measured on the indirect map's test targets;
* Fig. 6: the self-organised sensory weights of each mapping's best trial.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hybridnav.errors import HybridNavError
from hybridnav.io.ekm_file import ModelFile, read_model
from hybridnav.io.metrics import ReachingFigures, TrainingMetrics

PANEL_ORDER = ("direct", "indirect")  # the paper's Fig. 6: (a) direct, (b) indirect


def find_models(run_dirs: Sequence[Path]) -> dict[str, ModelFile]:
    """One model file per mapping found below ``run_dirs`` (the first, in path order)."""
    found: dict[str, ModelFile] = {}
    for run_dir in run_dirs:
        if not run_dir.exists():
            raise HybridNavError(f"{run_dir}: no such folder")
        paths = [run_dir] if run_dir.is_file() else sorted(run_dir.rglob("ekm.h5"))
        for path in paths:
            model = read_model(path)
            found.setdefault(model.settings.mapping, model)
    if not found:
        raise HybridNavError(
            f"{', '.join(map(str, run_dirs))}: no ekm.h5 below; run hnav train first"
        )
    return dict(sorted(found.items(), key=lambda item: _order(item[0])))


def _order(mapping: str) -> int:
    return PANEL_ORDER.index(mapping) if mapping in PANEL_ORDER else len(PANEL_ORDER)


def read_metrics(model: ModelFile) -> TrainingMetrics | None:
    """The ``metrics.json`` beside a model file, if there is one."""
    path = model.path.parent / "metrics.json"
    return TrainingMetrics.read(path) if path.is_file() else None


def epsilon_curves(doc: TrainingMetrics) -> tuple[Any, Any]:
    """(EKM, oracle) :class:`~hybridnav.plots.ekm.EpsilonCurves` of every trial in ``doc``."""
    from hybridnav.plots.ekm import EpsilonCurves

    if not doc.per_trial:
        raise HybridNavError(f"{doc.model}: metrics.json: per_trial: empty")
    eps = list(doc.per_trial[0].figures.reach_probability)
    eps_m = np.array([float(e) for e in eps])

    def table(rows: list[ReachingFigures], key: str) -> np.ndarray:
        return np.array(
            [
                [np.nan if (v := getattr(r, key).get(e)) is None else float(v) for e in eps]
                for r in rows
            ]
        )

    ekm = [t.figures for t in doc.per_trial]
    oracle = [t.oracle for t in doc.per_trial]
    return (
        EpsilonCurves(
            eps_m, table(ekm, "reach_probability"), table(ekm, "time_to_target_steps_per_m")
        ),
        EpsilonCurves(
            eps_m, table(oracle, "reach_probability"), table(oracle, "time_to_target_steps_per_m")
        ),
    )


def draw_figures(run_dirs: Sequence[Path], out_dir: Path) -> list[Path]:
    """Draw Figs. 4-6 into ``out_dir`` (PNG and PDF); returns the files written."""
    from hybridnav.plots.ekm import TrainingCurve, figure_4, figure_5, figure_6
    from hybridnav.plots.style import save_figure

    models = find_models(run_dirs)
    written: list[Path] = []
    curves = {
        mapping: TrainingCurve(m.curve.steps, m.curve.mean_positioning_error_m)
        for mapping, m in models.items()
        if m.curve is not None
    }
    if curves:
        written += save_figure(figure_4(curves), out_dir, "fig4_positioning_error")
    results: dict[str, Any] = {}
    oracle = None
    for mapping, m in models.items():
        doc = read_metrics(m)
        if doc is None:
            continue
        results[mapping], its_oracle = epsilon_curves(doc)
        if oracle is None or mapping == "indirect":
            oracle = its_oracle
    if results and oracle is not None:
        results["oracle"] = oracle
        written += save_figure(figure_5(results), out_dir, "fig5_reaching")
    from hybridnav.trials.assessment import mirror_images

    trial_models = {mapping: m.trial_model() for mapping, m in models.items()}
    maps = {mapping: model.sensory_weights for mapping, model in trial_models.items()}
    images = {mapping: mirror_images(model) for mapping, model in trial_models.items()}
    written += save_figure(
        figure_6(maps, {k: v for k, v in images.items() if len(v)}),
        out_dir,
        "fig6_self_organisation",
    )
    return written
