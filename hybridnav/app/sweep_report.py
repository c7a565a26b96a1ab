"""``hnav report SWEEP_DIR``: one table of a sweep's jobs, their means over seeds, and a plot.

A sweep folder (``results/<verb>/multirun/<time>``) holds one folder per job, each with the
overrides Hydra gave it (``.hydra/overrides.yaml``), the task it ran (``.hydra/config.yaml``:
``task_name``), its ``metrics.json`` and the ``job_status.json`` of
:mod:`hybridnav.app.sweeps`.  The swept parameters are the overrides whose values
differ between jobs (the others are listed once, as fixed); jobs are grouped by every swept
parameter except ``seed`` and each group gets the mean, the sample standard deviation and n
of every metric.  A failed job is a row with its error, and counts in no mean.
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from hybridnav.errors import HybridNavError, closest
from hybridnav.io.metrics import JobStatus, RunDocument, TrainingMetrics

if TYPE_CHECKING:
    from hybridnav.plots.sweep import Series

SEED = "seed"
REPORT_STEM = "sweep_report"


@dataclass(frozen=True, slots=True)
class Metric:
    """A column of the report: a number (or a word) read from one job's metrics document."""

    name: str  # what --metric takes
    label: str  # the column heading and the plot's axis label
    digits: int  # decimals in the Markdown tables
    read: Callable[[Any], float | str | None]


def _times(factor: float, value: float | None) -> float | None:
    return None if value is None else float(value) * factor


# train and eval write the same document (hybridnav.metrics): §3.1's figures
EKM_METRICS = (
    Metric("E_mm", "E (mm)", 2, lambda d: d.E_mm),
    Metric("P_5mm", "P(5 mm)", 3, lambda d: d.P_5mm),
    Metric("T_5mm", "T(5 mm) (steps/m)", 2, lambda d: d.T_5mm),
    Metric("T_25mm", "T(25 mm) (steps/m)", 2, lambda d: d.T_25mm),
    Metric("max_d_m", "max d_i (m)", 3, lambda d: float(d.max_sensory_distance_m)),
)
# hnav run (hybridnav.run_metrics); `reached` is 1 or 0, so its mean is a success rate
RUN_METRICS = (
    Metric("outcome", "outcome", 0, lambda d: d.metrics.outcome),
    Metric("reached", "reached", 2, lambda d: float(d.metrics.reached)),
    Metric("duration_s", "duration (s)", 2, lambda d: float(d.metrics.duration_s)),
    Metric(
        "time_to_goal_s", "time to goal (s)", 2, lambda d: _times(1.0, d.metrics.time_to_goal_s)
    ),
    Metric("path_length_m", "path (m)", 3, lambda d: float(d.metrics.path_length_m)),
    Metric("path_ratio", "path ratio", 2, lambda d: _times(1.0, d.metrics.path_ratio)),
    Metric("contacts", "contacts", 1, lambda d: float(d.metrics.contacts)),
    Metric(
        "min_clearance_mm",
        "min clearance (mm)",
        1,
        lambda d: _times(1000.0, d.metrics.min_clearance_m),
    ),
    Metric("replans", "replans", 1, lambda d: float(d.metrics.replans)),
)
METRICS = {"train": EKM_METRICS, "eval": EKM_METRICS, "run": RUN_METRICS}
DOCUMENTS: dict[str, Callable[[Path], Any]] = {
    "train": TrainingMetrics.read,
    "eval": TrainingMetrics.read,
    "run": RunDocument.read,
}
DEFAULT_METRIC = {"train": "E_mm", "eval": "E_mm", "run": "duration_s"}


@dataclass(frozen=True, slots=True)
class JobRow:
    """One job of the sweep: its overrides, its metrics, or its error."""

    job: str  # the job's folder, relative to the sweep folder
    params: dict[str, str]
    values: dict[str, float | str | None]
    error: str = ""

    @property
    def ok(self) -> bool:
        """Whether the job finished and wrote its metrics."""
        return not self.error


@dataclass(frozen=True, slots=True)
class Group:
    """The jobs that differ only in their seed, and their metrics' statistics."""

    params: dict[str, str]
    n: int
    failed: int
    mean: dict[str, float | None]
    std: dict[str, float | None]  # sample std (ddof 1); None for n < 2


@dataclass(frozen=True)
class SweepReport:
    """A sweep's jobs and their groups."""

    sweep_dir: Path
    task: str
    swept: list[str]
    fixed: dict[str, str]
    metrics: tuple[Metric, ...]
    rows: list[JobRow]
    groups: list[Group] = field(default_factory=list)

    @property
    def group_params(self) -> list[str]:
        """The swept parameters a group is keyed by: all but the seed."""
        return [p for p in self.swept if p != SEED]

    @property
    def numeric_metrics(self) -> list[Metric]:
        """The metrics that have means (not the outcome word)."""
        return [m for m in self.metrics if m.name != "outcome"]

    def metric(self, name: str | None) -> Metric:
        """The metric called ``name`` (default: the task's), or an error listing them."""
        name = name or DEFAULT_METRIC[self.task]
        choices = [m.name for m in self.numeric_metrics]
        for m in self.numeric_metrics:
            if m.name == name:
                return m
        raise HybridNavError(
            f"--metric: no metric {name!r} in a {self.task} sweep{closest(name, choices)}; "
            f"available: {', '.join(choices)}"
        )

    def param(self, name: str | None) -> str:
        """The swept parameter called ``name`` (default: the first but the seed)."""
        if name is None:
            if not self.swept:
                raise HybridNavError(
                    f"--param: {self.sweep_dir} sweeps no parameter (every job has the same "
                    "overrides)"
                )
            return (self.group_params or self.swept)[0]
        if name not in self.swept:
            raise HybridNavError(
                f"--param: {name!r} is not a swept parameter of {self.sweep_dir}"
                f"{closest(name, self.swept)}; available: {', '.join(self.swept) or 'none'}"
            )
        return name


def _overrides(path: Path) -> dict[str, str]:
    """``key=value`` overrides as a mapping (``+``/``++``/``~`` prefixes dropped)."""
    try:
        items = yaml.safe_load(path.read_text()) or []
    except (OSError, yaml.YAMLError) as err:
        raise HybridNavError(f"{path}: cannot read the job's overrides ({err})") from err
    params = {}
    for item in items:
        key, _, value = str(item).partition("=")
        params[key.lstrip("+~")] = value
    return params


def _task_name(job: Path) -> str | None:
    try:
        doc = yaml.safe_load((job / ".hydra" / "config.yaml").read_text()) or {}
    except (OSError, yaml.YAMLError):
        return None
    return doc.get("task_name") if isinstance(doc, dict) else None


def _sort_key(value: str) -> tuple[int, float, str]:
    """Numbers in numeric order before words in alphabetical order."""
    try:
        return (0, float(value), "")
    except ValueError:
        return (1, 0.0, value)


def _job_folders(sweep_dir: Path) -> list[Path]:
    """Every job folder under ``sweep_dir``, by job number (hidden folders skipped)."""
    found = []
    for overrides in sweep_dir.rglob(".hydra/overrides.yaml"):
        job = overrides.parent.parent
        rel = job.relative_to(sweep_dir)
        if any(part.startswith(".") for part in rel.parts):
            continue  # submitit's own folders
        found.append(job)
    return sorted(
        found,
        key=lambda p: [_sort_key(s) for s in re.split(r"[/\\]", str(p.relative_to(sweep_dir)))],
    )


def _job_error(job: Path) -> str:
    """The job's recorded error; "" if it completed."""
    status_path = job / "job_status.json"
    if status_path.is_file():
        try:
            status = JobStatus.read(status_path)
        except HybridNavError as err:
            return f"unreadable {status_path.name} ({' '.join(str(err).split())})"
        if not status.completed:
            return status.error or status.status or "failed"
    if not (job / "metrics.json").is_file():
        return "no metrics.json (still running, or killed)"
    return ""


def _read_metrics(job: Path, task: str) -> dict[str, float | str | None]:
    doc = DOCUMENTS[task](job / "metrics.json")
    return {m.name: m.read(doc) for m in METRICS[task]}


def _stats(values: list[float]) -> tuple[float | None, float | None]:
    if not values:
        return None, None
    mean = math.fsum(values) / len(values)
    if len(values) < 2:
        return mean, None
    var = math.fsum((v - mean) ** 2 for v in values) / (len(values) - 1)
    return mean, math.sqrt(var)


def _groups(rows: list[JobRow], keys: list[str], metrics: list[Metric]) -> list[Group]:
    by_key: dict[tuple[str, ...], list[JobRow]] = {}
    for row in rows:
        by_key.setdefault(tuple(row.params.get(k, "") for k in keys), []).append(row)
    groups = []
    for key in sorted(by_key, key=lambda k: [_sort_key(v) for v in k]):
        members = by_key[key]
        ok = [r for r in members if r.ok]
        mean, std = {}, {}
        for m in metrics:
            numbers = [v for r in ok if isinstance(v := r.values.get(m.name), float)]
            mean[m.name], std[m.name] = _stats([v for v in numbers if math.isfinite(v)])
        groups.append(
            Group(dict(zip(keys, key, strict=True)), len(ok), len(members) - len(ok), mean, std)
        )
    return groups


def collect(sweep_dir: str | Path) -> SweepReport:
    """Read every job of the sweep in ``sweep_dir``; group them over seeds."""
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        raise HybridNavError(f"{sweep_dir}: no such sweep folder")
    jobs = _job_folders(sweep_dir)
    if not jobs:
        raise HybridNavError(
            f"{sweep_dir}: no sweep jobs in it (folders with .hydra/overrides.yaml); pass a "
            "folder of hnav train/eval/run -m, e.g. results/train/multirun/<time>"
        )
    tasks = {t for t in (_task_name(j) for j in jobs) if t is not None}
    if len(tasks) != 1 or (task := tasks.pop()) not in METRICS:
        found = ", ".join(sorted(str(t) for t in tasks)) or "unknown"
        raise HybridNavError(
            f"{sweep_dir}: can only report a sweep of hnav train, eval or run (found: {found})"
        )
    metrics = METRICS[task]
    params = [_overrides(j / ".hydra" / "overrides.yaml") for j in jobs]
    keys = list(dict.fromkeys(k for p in params for k in p))
    swept = [k for k in keys if len({p.get(k) for p in params}) > 1]
    fixed = {k: params[0][k] for k in keys if k not in swept}
    rows = []
    for job, p in zip(jobs, params, strict=True):
        error = _job_error(job)
        values = {} if error else _read_metrics(job, task)
        rows.append(JobRow(str(job.relative_to(sweep_dir)), p, values, error))
    report = SweepReport(sweep_dir, task, swept, fixed, metrics, rows)
    report.groups.extend(_groups(rows, report.group_params, report.numeric_metrics))
    return report


# ---------------------------------------------------------------------------------------------
# tables


def _fmt(value: float | str | None, digits: int) -> str:
    if value is None:
        return "-"
    if isinstance(value, str):
        return value
    if not math.isfinite(value):
        return str(value)
    return f"{value:.{digits}f}"


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    cells = [header, *rows]
    lines = ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in cells]
    lines.insert(1, "|" + "|".join("---" for _ in header) + "|")
    return "\n".join(lines)


def jobs_markdown(report: SweepReport) -> str:
    """Every job: its swept parameters, its metrics or its error."""
    header = ["job", *report.swept, *(m.label for m in report.metrics), "error"]
    rows = [
        [
            r.job,
            *(r.params.get(k, "") for k in report.swept),
            *(_fmt(r.values.get(m.name), m.digits) if r.ok else "" for m in report.metrics),
            r.error,
        ]
        for r in report.rows
    ]
    return _md_table(header, rows)


def groups_markdown(report: SweepReport) -> str:
    """Mean ± std (n) of each metric per group of seeds."""
    header = [*report.group_params, "n", "failed", *(m.label for m in report.numeric_metrics)]
    rows = []
    for g in report.groups:
        cells = []
        for m in report.numeric_metrics:
            mean, std = g.mean[m.name], g.std[m.name]
            text = _fmt(mean, m.digits)
            cells.append(text if std is None else f"{text} ± {_fmt(std, m.digits)}")
        rows.append([*(g.params[k] for k in report.group_params), str(g.n), str(g.failed), *cells])
    return _md_table(header, rows)


def markdown(report: SweepReport) -> str:
    """The whole report as Markdown."""
    n_failed = sum(not r.ok for r in report.rows)
    fixed = " ".join(f"`{k}={v}`" for k, v in report.fixed.items()) or "none"
    over = " and ".join(f"`{p}`" for p in report.group_params) or "nothing but the seed"
    return (
        f"# Sweep report: {report.sweep_dir}\n\n"
        f"{len(report.rows)} job(s) of `hnav {report.task}`, {n_failed} failed. "
        f"Fixed overrides: {fixed}.\n\n"
        f"## Jobs\n\n{jobs_markdown(report)}\n\n"
        f"## Mean ± std over seeds (grouped by {over})\n\n"
        "n: jobs that finished; std: sample standard deviation (none for n = 1).\n\n"
        f"{groups_markdown(report)}\n"
    )


def _csv_value(value: float | str | None) -> str:
    if value is None:
        return ""
    return value if isinstance(value, str) else repr(value)


def jobs_csv(report: SweepReport) -> str:
    """Every job as a CSV row (metric names as headers, full precision)."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["job", *report.swept, *(m.name for m in report.metrics), "error"])
    for r in report.rows:
        writer.writerow(
            [
                r.job,
                *(r.params.get(k, "") for k in report.swept),
                *(_csv_value(r.values.get(m.name)) for m in report.metrics),
                r.error,
            ]
        )
    return buf.getvalue()


def groups_csv(report: SweepReport) -> str:
    """One CSV row per group: ``<metric>_mean``, ``<metric>_std`` and n."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    stats = [f"{m.name}_{s}" for m in report.numeric_metrics for s in ("mean", "std")]
    writer.writerow([*report.group_params, "n", "failed", *stats])
    for g in report.groups:
        values = [
            _csv_value(v) for m in report.numeric_metrics for v in (g.mean[m.name], g.std[m.name])
        ]
        writer.writerow([*(g.params[k] for k in report.group_params), g.n, g.failed, *values])
    return buf.getvalue()


def plot_series(
    report: SweepReport, metric: Metric, param: str
) -> tuple[dict[str, Series], list[str] | None]:
    """The lines of the plot: one per combination of the swept parameters but ``param`` and
    the seed, each with the mean and std over seeds at every value of ``param``.

    Returns:
        The series by label, and the category names when ``param``'s values are not numbers.
    """
    import numpy as np

    from hybridnav.plots.sweep import Series

    values = sorted({r.params.get(param, "") for r in report.rows}, key=_sort_key)
    numeric = all(_sort_key(v)[0] == 0 for v in values)
    position = {v: (float(v) if numeric else float(i)) for i, v in enumerate(values)}
    others = [p for p in report.swept if p not in (param, SEED)]
    lines: dict[str, dict[str, list[float]]] = {}
    for row in report.rows:
        value = row.values.get(metric.name) if row.ok else None
        label = ", ".join(f"{k}={row.params.get(k, '')}" for k in others)
        at = lines.setdefault(label, {})
        at.setdefault(row.params.get(param, ""), [])
        if isinstance(value, float) and math.isfinite(value):
            at[row.params.get(param, "")].append(value)
    series = {}
    for label in sorted(lines, key=lambda k: [_sort_key(v) for v in k.split(", ")]):
        at = lines[label]
        xs = sorted(at, key=_sort_key)
        stats = [_stats(at[x]) for x in xs]
        series[label] = Series(
            x=np.array([position[x] for x in xs]),
            mean=np.array([np.nan if m is None else m for m, _ in stats]),
            std=np.array([np.nan if s is None else s for _, s in stats]),
            points_x=np.array([position[x] for x in xs for _ in at[x]]),
            points_y=np.array([v for x in xs for v in at[x]]),
        )
    if not any(s.points_y.size for s in series.values()):
        series = {}
    return series, None if numeric else values


def save_sweep_plot(report: SweepReport, metric: Metric, param: str, out_dir: Path) -> list[Path]:
    """Plot ``metric`` against ``param`` into ``out_dir/sweep_<metric>_vs_<param>.png/.pdf``;
    nothing (``[]``) when no job has a value of it."""
    from hybridnav.plots.sweep import save_sweep_figure, sweep_figure

    series, categories = plot_series(report, metric, param)
    if not series:
        return []  # every job failed: the tables still say why
    fig = sweep_figure(series, param, metric.label, categories)
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "_", f"sweep_{metric.name}_vs_{param}")
    return save_sweep_figure(fig, out_dir, stem)


def write_report(
    sweep_dir: str | Path,
    out_dir: str | Path | None = None,
    metric: str | None = None,
    param: str | None = None,
) -> tuple[SweepReport, list[Path]]:
    """Write the Markdown and CSV tables and the plot of ``metric`` against ``param``.

    Names are checked before anything is written.  Every file appears atomically.

    Returns:
        The report, and the paths written: ``.md``, jobs ``.csv``, groups ``.csv``, PNG, PDF.
    """
    from hybridnav.io.files import atomic_write_text

    report = collect(sweep_dir)
    chosen, x_param = report.metric(metric), report.param(param)
    out = Path(out_dir) if out_dir is not None else report.sweep_dir
    written = [
        atomic_write_text(out / f"{REPORT_STEM}.md", markdown(report)),
        atomic_write_text(out / f"{REPORT_STEM}_jobs.csv", jobs_csv(report)),
        atomic_write_text(out / f"{REPORT_STEM}_means.csv", groups_csv(report)),
    ]
    written += save_sweep_plot(report, chosen, x_param, out)
    return report, written
