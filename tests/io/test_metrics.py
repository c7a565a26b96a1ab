"""The typed result documents: each reads back what its writer wrote, key for key, and a bad
file is one line naming it and the field."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from doc_helpers import figures, training_metrics

from hybridnav.errors import HybridNavError
from hybridnav.io.metrics import (
    JobStatus,
    Reproduction,
    RobustnessDoc,
    RunDocument,
    TrainingMetrics,
    epsilon_key,
)

PAPER = Path(__file__).resolve().parents[2] / "results" / "paper"
COMMITTED = [
    (TrainingMetrics, PAPER / "train" / "indirect" / "metrics.json"),
    (TrainingMetrics, PAPER / "train" / "direct" / "metrics.json"),
    (RunDocument, PAPER / "runs" / "fig9_changed_environment" / "metrics.json"),
    (RobustnessDoc, PAPER / "robustness" / "robustness.json"),
    (Reproduction, PAPER / "metrics.json"),
]


@pytest.mark.parametrize(("kind", "path"), COMMITTED, ids=lambda v: getattr(v, "name", ""))
def test_the_committed_results_read_back_key_for_key(kind: type, path: Path) -> None:
    """Reading then writing a document gives its file's content, in the same key order."""
    doc = kind.read(path)
    assert json.dumps(doc.to_dict()) == json.dumps(json.loads(path.read_text()))


def test_the_headline_figures_are_properties() -> None:
    doc = TrainingMetrics.read(PAPER / "train" / "indirect" / "metrics.json")
    raw = json.loads((PAPER / "train" / "indirect" / "metrics.json").read_text())
    assert doc.E_mm == 1000 * raw["mean_positioning_error_m"]
    assert doc.P_5mm == raw["reach_probability"]["0.005"]
    assert doc.T_25mm == raw["time_to_target_steps_per_m"]["0.025"]
    paper = Reproduction.read(PAPER / "metrics.json")
    assert paper.reaching["indirect"].E_mm == doc.E_mm
    assert paper.scenarios["fig9_changed_environment"].run.metrics.reached
    assert epsilon_key(0.025) == "0.025"


def test_a_document_written_is_read_back_equal(tmp_path: Path) -> None:
    doc = training_metrics(figures(0.0013))
    assert TrainingMetrics.read(doc.write(tmp_path / "metrics.json")) == doc
    status = JobStatus("failed", 2, "model: no such file", 3, "2026-12-17T00:00:00Z")
    assert JobStatus.read(status.write(tmp_path / "job_status.json")) == status


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.update(schema="hybridnav.run_metrics"), "schema: expected hybridnav.metrics"),
        (lambda d: d.update(schema_version=9), "v9 is newer than this hybridnav reads"),
        (lambda d: d.pop("sim"), "sim: missing"),
        (lambda d: d.update(n_trials="five"), "n_trials: must be an integer"),
        (lambda d: d["reach_probability"].update({"0.005": "high"}), "reach_probability.0.005"),
        (lambda d: d["per_trial"][0].pop("oracle"), r"per_trial\[0\]\.oracle: missing"),
    ],
)
def test_a_bad_document_is_one_line_naming_file_and_field(
    tmp_path: Path, edit: object, message: str
) -> None:
    path = training_metrics(figures(0.0013)).write(tmp_path / "metrics.json")
    raw = json.loads(path.read_text())
    edit(raw)  # type: ignore[operator]
    path.write_text(json.dumps(raw))
    with pytest.raises(HybridNavError, match=message) as err:
        TrainingMetrics.read(path)
    assert str(err.value).startswith(str(path))
    assert "\n" not in str(err.value)
