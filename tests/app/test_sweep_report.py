"""hnav report: a sweep's jobs, their means and stds over seeds, and the plot, from its files."""

from __future__ import annotations

import csv
import io
import statistics
from pathlib import Path

import pytest
import yaml
from cli_helpers import hnav
from doc_helpers import PROVENANCE, figures, training_metrics

from hybridnav.app.sweep_report import collect, jobs_csv, markdown, write_report
from hybridnav.errors import HybridNavError
from hybridnav.io.metrics import (
    JobStatus,
    RunDocument,
    TrainingMetrics,
)
from hybridnav.runtime.metrics import RunMetrics

# (gamma_d, seed) -> E [m]; job 5 (gamma_d 1500, seed 2) fails
E_M = {(500, 0): 0.004, (500, 1): 0.006, (500, 2): 0.011, (1500, 0): 0.002, (1500, 1): 0.003}


def _job(
    sweep: Path,
    num: int,
    overrides: list[str],
    task: str,
    metrics: TrainingMetrics | RunDocument | None,
    error: str = "",
) -> Path:
    job = sweep / str(num)
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "overrides.yaml").write_text(yaml.safe_dump(overrides))
    (job / ".hydra" / "config.yaml").write_text(yaml.safe_dump({"task_name": task, "seed": 0}))
    if metrics is not None:
        metrics.write(job / "metrics.json")
    JobStatus("failed" if error else "completed", 2 if error else 0, error, num, "").write(
        job / "job_status.json"
    )
    return job


def _ekm_metrics(e_m: float) -> TrainingMetrics:
    return training_metrics(
        figures(
            e_m,
            {"0.001": 0.1, "0.005": 1.0 - 10 * e_m, "0.025": 1.0},
            {"0.001": None, "0.005": 1000 * e_m, "0.025": 7.5},
        )
    )


@pytest.fixture
def train_sweep(tmp_path: Path) -> Path:
    sweep = tmp_path / "multirun"
    num = 0
    for gamma in (500, 1500):
        for seed in (0, 1, 2):
            overrides = [f"reacher.gamma_d={gamma}", f"seed={seed}", "protocol=smoke"]
            e = E_M.get((gamma, seed))
            error = "" if e is not None else "model: no such file"
            _job(sweep, num, overrides, "train", None if e is None else _ekm_metrics(e), error)
            num += 1
    (sweep / ".submitit" / "123").mkdir(parents=True)  # launcher folders are not jobs
    return sweep


def test_collect_finds_the_swept_and_fixed_parameters(train_sweep: Path) -> None:
    report = collect(train_sweep)
    assert report.task == "train"
    assert report.swept == ["reacher.gamma_d", "seed"]
    assert report.fixed == {"protocol": "smoke"}
    assert [r.job for r in report.rows] == ["0", "1", "2", "3", "4", "5"]
    assert report.rows[5].error == "model: no such file"
    assert report.rows[0].values["E_mm"] == pytest.approx(4.0)
    assert report.rows[0].values["P_5mm"] == pytest.approx(0.96)
    assert report.rows[0].values["T_25mm"] == pytest.approx(7.5)


def test_means_and_stds_over_seeds(train_sweep: Path) -> None:
    groups = {g.params["reacher.gamma_d"]: g for g in collect(train_sweep).groups}
    assert set(groups) == {"500", "1500"}
    low = [1000 * E_M[500, s] for s in range(3)]
    high = [1000 * E_M[1500, s] for s in range(2)]
    assert (groups["500"].n, groups["500"].failed) == (3, 0)
    assert (groups["1500"].n, groups["1500"].failed) == (2, 1)
    assert groups["500"].mean["E_mm"] == pytest.approx(statistics.mean(low))
    assert groups["500"].std["E_mm"] == pytest.approx(statistics.stdev(low))
    assert groups["1500"].mean["E_mm"] == pytest.approx(statistics.mean(high))
    assert groups["1500"].std["E_mm"] == pytest.approx(statistics.stdev(high))
    assert groups["500"].std["max_d_m"] == pytest.approx(0.0)


def test_report_files_the_csv_parses_and_the_plot_exists(train_sweep: Path, tmp_path: Path) -> None:
    out = tmp_path / "report"
    report, written = write_report(train_sweep, out)
    names = sorted(p.name for p in written)
    assert names == sorted(
        [
            "sweep_report.md",
            "sweep_report_jobs.csv",
            "sweep_report_means.csv",
            "sweep_E_mm_vs_reacher.gamma_d.png",
            "sweep_E_mm_vs_reacher.gamma_d.pdf",
        ]
    )
    assert sorted(p.name for p in out.iterdir()) == names  # no temporary files left
    assert (out / "sweep_E_mm_vs_reacher.gamma_d.png").stat().st_size > 5_000
    jobs = list(csv.DictReader(io.StringIO((out / "sweep_report_jobs.csv").read_text())))
    assert len(jobs) == 6
    assert float(jobs[1]["E_mm"]) == pytest.approx(6.0)
    assert jobs[5]["E_mm"] == ""
    assert jobs[5]["error"] == "model: no such file"
    means = list(csv.DictReader(io.StringIO((out / "sweep_report_means.csv").read_text())))
    assert [m["reacher.gamma_d"] for m in means] == ["500", "1500"]
    assert float(means[1]["E_mm_mean"]) == pytest.approx(2.5)
    assert float(means[1]["E_mm_std"]) == pytest.approx(statistics.stdev([2.0, 3.0]))
    assert (means[1]["n"], means[1]["failed"]) == ("2", "1")
    text = (out / "sweep_report.md").read_text()
    assert "| 1500 | 2 | 1 | 2.50 ± 0.71 |" in text
    assert "model: no such file" in text
    assert markdown(report) == text


def test_a_plot_of_another_metric_against_the_seed(train_sweep: Path) -> None:
    _, written = write_report(train_sweep, metric="P_5mm", param="seed")
    assert [p.name for p in written[-2:]] == ["sweep_P_5mm_vs_seed.png", "sweep_P_5mm_vs_seed.pdf"]
    assert all(p.parent == train_sweep for p in written)


def test_bad_metric_and_param_names_list_the_available_ones(train_sweep: Path) -> None:
    with pytest.raises(HybridNavError, match=r"--metric: no metric 'E' .*available: E_mm, P_5mm"):
        write_report(train_sweep, metric="E")
    with pytest.raises(
        HybridNavError,
        match=r"--param: 'gamma_d' is not a swept .*available: reacher.gamma_d, seed",
    ):
        write_report(train_sweep, param="gamma_d")
    assert not (train_sweep / "sweep_report.md").exists()  # checked before writing anything


def test_a_run_sweep_reports_outcomes_and_a_word_parameter(tmp_path: Path) -> None:
    sweep = tmp_path / "sw"
    for num, (reacher, seed, outcome, duration) in enumerate(
        [
            ("classic", 0, "reached", 40.0),
            ("classic", 1, "timeout", 120.0),
            ("ekm", 0, "reached", 30.0),
        ]
    ):
        metrics = RunMetrics(
            outcome=outcome,
            time_to_goal_s=duration if outcome == "reached" else None,
            duration_s=duration,
            path_length_m=2.0,
            shortest_path_m=1.6,
            path_ratio=1.2 if outcome == "reached" else None,
            min_clearance_m=0.004,
            contacts=num,
            replans=0,
            plan_changes=0,
            checkpoints_reached=3,
            checkpoints_planned=3,
        )
        _job(
            sweep,
            num,
            [f"reacher={reacher}", f"seed={seed}"],
            "run",
            RunDocument(metrics, PROVENANCE),
        )
    report, written = write_report(sweep, metric="reached")
    classic = next(g for g in report.groups if g.params == {"reacher": "classic"})
    assert classic.mean["reached"] == pytest.approx(0.5)
    assert classic.mean["duration_s"] == pytest.approx(80.0)
    assert classic.mean["path_ratio"] == pytest.approx(1.2)  # the timeout has none
    assert "timeout" in jobs_csv(report)
    assert written[-2].name == "sweep_reached_vs_reacher.png"


def test_not_a_sweep_folder_is_a_user_error(tmp_path: Path) -> None:
    with pytest.raises(HybridNavError, match="no such sweep folder"):
        collect(tmp_path / "nowhere")
    with pytest.raises(HybridNavError, match="no sweep jobs in it"):
        collect(tmp_path)


def test_cli_report_prints_the_means_and_where_it_wrote(train_sweep: Path, tmp_path: Path) -> None:
    result = hnav("report", str(train_sweep), "--out", "rep", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "| reacher.gamma_d | n | failed | E (mm) |" in result.stdout
    assert f"wrote {Path('rep') / 'sweep_report.md'}" in result.stdout
    assert (tmp_path / "rep" / "sweep_E_mm_vs_reacher.gamma_d.pdf").is_file()


@pytest.mark.parametrize(
    ("option", "message"),
    [
        (("--metric", "bogus"), "hnav: error: --metric: no metric 'bogus'"),
        (("--param", "seeds"), "hnav: error: --param: 'seeds' is not a swept parameter"),
    ],
)
def test_cli_bad_names_are_one_line_and_exit_2(
    train_sweep: Path, tmp_path: Path, option: tuple[str, str], message: str
) -> None:
    result = hnav("report", str(train_sweep), *option, cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr.startswith(message)
    assert len(result.stderr.strip().splitlines()) == 1
