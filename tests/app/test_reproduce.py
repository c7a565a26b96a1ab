"""``hnav reproduce`` at a tiny scale: every figure and the report, from the parts' own files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from cli_helpers import hnav

from hybridnav.app.reproduce import (
    PAPER_FIGURES,
    comparison_rows,
    stable_step,
)
from hybridnav.errors import HybridNavError
from hybridnav.io.metrics import PROVENANCE_KEYS, Reproduction, RunDocument, TrainingMetrics

FIGURES = (
    "fig4_positioning_error",
    "fig5_reaching",
    "fig6_self_organisation",
    "fig7_static_obstacle",
    "fig8_moving_obstacle",
    "fig9_changed_environment",
)


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    cwd = tmp_path_factory.mktemp("reproduce")
    done = hnav("reproduce", "scale=smoke", "robustness_seeds=1", cwd=cwd)
    assert done.returncode == 0, done.stderr
    return cwd / "results" / "paper", done.stdout


def test_reproduce_writes_every_figure_the_report_and_metrics(reproduced) -> None:
    out, stdout = reproduced
    for stem in FIGURES:
        for suffix in (".png", ".pdf"):
            assert (out / f"{stem}{suffix}").stat().st_size > 5000, stem
    assert stdout.rstrip().endswith("the report: results/paper/REPORT.md")
    for stage in ("[1/4]", "[2/4]", "[3/4]", "[4/4]"):
        assert stage in stdout


def test_the_report_shows_what_the_parts_measured(reproduced) -> None:
    out, _ = reproduced
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["schema"] == "hybridnav.reproduction"
    assert (doc["scale"], doc["seed"]) == ("smoke", 0)
    assert all(doc[key] for key in ("git_commit", "hybridnav_version", "config_yaml"))
    assert "numpy" in doc["versions"]
    indirect = json.loads((out / "train" / "indirect" / "metrics.json").read_text())
    assert doc["reaching"]["indirect"]["E_mm"] == pytest.approx(
        1000 * indirect["mean_positioning_error_m"]
    )
    assert doc["reaching"]["direct"]["max_d_m"] > 0
    report = (out / "REPORT.md").read_text()
    assert f"**{doc['reaching']['indirect']['E_mm']:.2f} mm**" in report
    assert "| E, indirect | 3 mm |" in report
    assert "| E, direct | 8 mm |" in report
    for scenario, metrics in doc["scenarios"].items():
        run = json.loads((out / "runs" / scenario / "metrics.json").read_text())
        assert metrics["outcome"] == run["outcome"]
        assert f"[{scenario}]({scenario}.png)" in report
    # the scenarios ran the indirect map this reproduction trained
    run_cfg = json.loads((out / "runs" / "fig7_static_obstacle" / "metrics.json").read_text())
    assert "model: results/paper/train/indirect/ekm.h5" in run_cfg["provenance"]["config_yaml"]
    # nominal and randomised, with the defaults and with the paper's navigation
    assert len(doc["robustness"]) == 2 * 2 * len(doc["scenarios"])
    labels = {r["scenario"] for r in doc["robustness"]}
    assert labels == {*doc["scenarios"], *(f"{s}, navigation=paper" for s in doc["scenarios"])}
    assert "scale: smoke" in report
    assert "## What made this" in report


def test_a_bad_override_is_one_line_and_writes_nothing(tmp_path: Path) -> None:
    done = hnav("reproduce", "scale=huge", cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.strip() == (
        "hnav: error: scale: must be one of paper, smoke (conf/protocol), got 'huge'"
    )
    assert not (tmp_path / "results").exists()
    typo = hnav("reproduce", "seeds=1", cwd=tmp_path)
    assert typo.returncode == 2
    (line,) = typo.stderr.splitlines()
    assert line.startswith("hnav: error: override seeds")


def test_stable_step_is_the_first_test_after_which_e_stays_near_its_end() -> None:
    steps = np.array([0, 10, 20, 30, 40])
    error = np.array([[9.0, 3.0, 1.2, 1.0, 1.0], [9.0, 1.0, 2.0, 1.1, 1.0]])
    # the mean over trials is 9, 2, 1.6, 1.05, 1.0: 1.6 is outside 1.5 x the final 1.0
    assert stable_step(steps, error) == 30
    error[1, 2] = 1.0  # a mean of 1.1 at step 20: inside
    assert stable_step(steps, error) == 20
    error[0, 3] = 2.0  # a late excursion outside the band moves it on
    assert stable_step(steps, error) == 40


def test_comparison_verdicts_follow_the_paper_direction() -> None:
    reaching = {
        "indirect": {"E_mm": 2.0, "P_5mm": 0.95, "P_25mm": 1.0, "T_25mm": 9.5, "max_d_m": 0.15},
        "direct": {"E_mm": 9.0, "P_5mm": 0.8, "T_25mm": 14.0, "max_d_m": 0.1},
    }
    rows = {(r.index, r.mapping): r for r in comparison_rows(reaching)}
    assert len(rows) == len(PAPER_FIGURES)
    assert rows[("E", "indirect")].verdict == "as good or better"
    assert rows[("E", "direct")].verdict == "not reached"
    assert rows[("T(25 mm)", "indirect")].verdict == "not reached"
    assert rows[("T(25 mm)", "direct")].verdict == "as good or better"
    assert rows[("largest d_i", "indirect")].verdict is None
    assert rows[("E stabilises at", "direct")].measured is None


def test_settings_name_the_bad_key() -> None:
    from omegaconf import OmegaConf

    from hybridnav.app.reproduce import Settings

    base = OmegaConf.load(Path(__file__).parents[2] / "conf" / "reproduce.yaml")
    assert Settings.of(base).mappings == {"indirect": "ekm", "direct": "ekm_direct"}
    one = OmegaConf.merge(base, {})
    one.mappings = {"indirect": "ekm"}
    with pytest.raises(HybridNavError, match=r"^mappings: must name a reacher"):
        Settings.of(one)
    with pytest.raises(HybridNavError, match=r"^robustness_seeds: must be an integer"):
        Settings.of(OmegaConf.merge(base, {"robustness_seeds": 1.5}))
    with pytest.raises(HybridNavError, match=r"^scenarios: give at least one"):
        Settings.of(OmegaConf.merge(base, {"scenarios": []}))


# -- the paper's scale: the committed results come back -------------------------------------------

PAPER = Path(__file__).resolve().parents[2] / "results" / "paper"
FIGURE_STEMS = FIGURES
NOT_RESULTS = {"provenance", "versions", "machine", "files", "stage_wall_s", "wall_s"}
"""What a reproduction records about the run rather than measures: time, place, paths."""


def _measured(doc: Reproduction) -> dict[str, object]:
    """A reproduction's results: every field but where, when and how long."""
    fields = {k: v for k, v in doc.to_dict().items() if k not in NOT_RESULTS}
    for summary in fields["reaching"].values():  # type: ignore[union-attr]
        summary.pop("model")  # a path under the out_dir
        summary.pop("train_wall_s")
    for scenario in fields["scenarios"].values():  # type: ignore[union-attr]
        scenario.pop("provenance")
    for row in PROVENANCE_FREE:
        fields.pop(row, None)
    return fields


PROVENANCE_FREE = ("schema", "schema_version", *PROVENANCE_KEYS)


@pytest.fixture(scope="module")
def paper_scale(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``hnav reproduce`` at the paper's full scale (about 45 s on 2 cores, cold caches)."""
    out = tmp_path_factory.mktemp("paper")
    done = hnav("reproduce", f"out_dir={out}", cwd=out)
    assert done.returncode == 0, done.stderr
    return out


def test_the_committed_results_come_back(paper_scale: Path) -> None:
    """Every number of ``results/paper/metrics.json`` and the parts' files, bit for bit, on the
    processor they were made on (the scenarios are closed-loop runs: a last-bit difference in
    a float changes the rest of a run)."""
    committed, fresh = (
        Reproduction.read(PAPER / "metrics.json"),
        Reproduction.read(paper_scale / "metrics.json"),
    )
    if committed.machine.get("cpu") != fresh.machine.get("cpu"):
        pytest.skip(f"made on {committed.machine.get('cpu')}, this is {fresh.machine.get('cpu')}")
    assert _measured(fresh) == _measured(committed)
    for part in ("train/indirect", "train/direct"):
        a = TrainingMetrics.read(PAPER / part / "metrics.json")
        b = TrainingMetrics.read(paper_scale / part / "metrics.json")
        assert (a.pooled, a.per_trial, a.oracle) == (b.pooled, b.per_trial, b.oracle), part
    for scenario in committed.scenarios:
        a = RunDocument.read(PAPER / "runs" / scenario / "metrics.json")
        b = RunDocument.read(paper_scale / "runs" / scenario / "metrics.json")
        assert a.metrics == b.metrics, scenario
    robustness = (PAPER / "robustness" / "robustness.md").read_text()
    assert (paper_scale / "robustness" / "robustness.md").read_text() == robustness


def test_the_committed_figures_come_back_pixel_for_pixel(paper_scale: Path) -> None:
    from PIL import Image

    committed = Reproduction.read(PAPER / "metrics.json")
    fresh = Reproduction.read(paper_scale / "metrics.json")
    if committed.machine.get("cpu") != fresh.machine.get("cpu"):
        pytest.skip("made on another processor")
    for stem in FIGURE_STEMS:
        a = np.asarray(Image.open(PAPER / f"{stem}.png"))
        b = np.asarray(Image.open(paper_scale / f"{stem}.png"))
        assert a.shape == b.shape, stem
        assert np.array_equal(a, b), stem


def test_the_committed_report_is_its_metrics_rendered() -> None:
    """REPORT.md says what metrics.json holds (the report is rendered from it alone)."""
    from hybridnav.app.paper_report import report_markdown

    doc = Reproduction.read(PAPER / "metrics.json")
    written = [PAPER / name for name in _report_files()]
    assert (PAPER / "REPORT.md").read_text() == report_markdown(doc, written)


def _report_files() -> list[str]:
    line = next(
        row for row in (PAPER / "REPORT.md").read_text().splitlines() if row.startswith("Files: ")
    )
    return [name.strip("` ") for name in line.removeprefix("Files: ").split(",")]


def test_the_paper_scale_reproduction_meets_the_papers_figures(paper_scale: Path) -> None:
    """Every figure the paper states for the indirect map (T(25 mm) through the reversal
    mirror, docs/ekm.md), the direct mapping's too, and each scenario reaches its goal."""
    doc = Reproduction.read(paper_scale / "metrics.json")
    verdicts = {(r.index, r.mapping): r.verdict for r in doc.paper_comparison}
    assert verdicts == {
        ("E", "indirect"): "as good or better",
        ("E", "direct"): "as good or better",
        ("P(5 mm)", "indirect"): "as good or better",
        ("P(5 mm)", "direct"): None,
        ("P(25 mm)", "indirect"): "as good or better",
        ("T(25 mm)", "indirect"): "as good or better",
        ("T(25 mm)", "direct"): "as good or better",
        ("largest d_i", "indirect"): None,
        ("largest d_i", "direct"): None,
        ("E stabilises at", "indirect"): None,
        ("E stabilises at", "direct"): None,
    }
    # the paper's direct map misses P(5 mm) > 0.9; ours too, as the paper says of it
    assert doc.reaching["direct"].P_5mm is not None
    assert doc.reaching["direct"].P_5mm < 0.9
    # T(25 mm), indirect: within issue 15's 1.15 x the oracle on the same targets
    t_25, oracle_t_25 = doc.reaching["indirect"].T_25mm, doc.reaching["indirect"].oracle_T_25mm
    assert t_25 is not None
    assert oracle_t_25 is not None
    assert t_25 <= min(9.0, 1.15 * oracle_t_25)
    assert {s.run.metrics.outcome for s in doc.scenarios.values()} == {"reached"}
    assert all(r.success_rate >= 0.9 for r in doc.robustness)
    # Fig. 9: the closed doorway makes the planner change its checkpoints
    assert doc.scenarios["fig9_changed_environment"].run.metrics.plan_changes >= 1
