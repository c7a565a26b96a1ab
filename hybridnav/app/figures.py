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
from hybridnav.io.files import read_json_object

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


def read_metrics(model: ModelFile) -> dict[str, Any] | None:
    """The ``metrics.json`` beside a model file, if there is one."""
    path = model.path.parent / "metrics.json"
    if not path.is_file():
        return None
    doc = read_json_object(path)
    if doc.get("schema") != "hybridnav.metrics":
        raise HybridNavError(f"{path}: schema: expected hybridnav.metrics")
    return doc


def _by_epsilon(rows: list[dict[str, Any]], key: str, eps: list[str]) -> np.ndarray:
    try:
        return np.array(
            [[np.nan if r[key][e] is None else float(r[key][e]) for e in eps] for r in rows]
        )
    except (KeyError, TypeError, ValueError) as err:
        raise HybridNavError(
            f"metrics.json: per_trial[].{key}: missing or malformed ({err})"
        ) from err


def epsilon_curves(doc: dict[str, Any]) -> tuple[Any, Any]:
    """(EKM, oracle) :class:`~hybridnav.plots.ekm.EpsilonCurves` from a metrics document."""
    from hybridnav.plots.ekm import EpsilonCurves

    rows = doc.get("per_trial")
    if not isinstance(rows, list) or not rows:
        raise HybridNavError("metrics.json: per_trial: missing or empty")
    eps = list(rows[0]["reach_probability"])
    eps_m = np.array([float(e) for e in eps])
    oracle_rows = [r["oracle"] for r in rows]
    ekm = EpsilonCurves(
        eps_m,
        _by_epsilon(rows, "reach_probability", eps),
        _by_epsilon(rows, "time_to_target_steps_per_m", eps),
    )
    oracle = EpsilonCurves(
        eps_m,
        _by_epsilon(oracle_rows, "reach_probability", eps),
        _by_epsilon(oracle_rows, "time_to_target_steps_per_m", eps),
    )
    return ekm, oracle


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
    maps = {mapping: m.trial_model().sensory_weights for mapping, m in models.items()}
    written += save_figure(figure_6(maps), out_dir, "fig6_self_organisation")
    return written
