"""The leaderboard's report: one table per task, the best of each column in bold, and a figure."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

TASK_TITLES = {
    "reaching": "The §3.1 reaching test",
    "scenarios": "The paper's scenarios (plain rooms, Figs. 7-9)",
    "suite": "The generated floor-plan suite",
}
# (key, heading, format, better): better is +1 when higher is better, -1 when lower
COLUMNS: dict[str, list[tuple[str, str, str, int]]] = {
    "reaching": [
        ("success", "at rest within 5 mm", "pct", 1),
        ("E_mm", "E [mm]", "{:.2f}", -1),
        ("P_5mm", "P(5 mm)", "{:.3f}", 1),
        ("T_25mm", "T(25 mm) [steps/m]", "{:.2f}", -1),
        ("capped", "capped", "pct", -1),
        ("path_ratio", "path ÷ leg", "{:.2f}", -1),
        ("time_s", "time per target [s]", "{:.1f}", -1),
    ],
    "navigation": [
        ("success", "success", "pct", 1),
        ("contacts", "contacts per run", "{:.2f}", -1),
        ("path_ratio", "path ÷ shortest", "{:.2f}", -1),
        ("time_s", "time to goal [s]", "{:.1f}", -1),
    ],
}
TRAINING = [
    ("training_sim_hours", "training [sim h]", "{:.1f}"),
    ("wall_s", "run wall [s]", "{:.0f}"),
]


def _fmt(value: Any, fmt: str) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    if fmt == "pct":
        return f"{100.0 * value:.1f}%"
    return fmt.format(value)


MIN_SUCCESS = 0.5
"""A row competes in the other columns only if it reaches at least this share: a robot that
never leaves its start has no contacts, and that is not a merit."""


def _competes(row: dict[str, Any], key: str) -> bool:
    return key == "success" or (row.get("success") or 0.0) >= MIN_SUCCESS


def _best(rows: Sequence[dict[str, Any]], key: str, better: int) -> float | None:
    values = [
        r[key]
        for r in rows
        if r.get(key) is not None and math.isfinite(r[key]) and _competes(r, key)
    ]
    if not values:
        return None
    return float(max(values) if better > 0 else min(values))


def task_table(rows: Sequence[dict[str, Any]], task: str) -> str:
    """A markdown table of ``rows`` (one task's), the best value of each column in bold."""
    columns = COLUMNS["reaching" if task == "reaching" else "navigation"]
    heading = ["controller", "drives", *[c[1] for c in columns], *[c[1] for c in TRAINING]]
    lines = ["| " + " | ".join(heading) + " |", "|" + " --- |" * len(heading)]
    best = {key: _best(rows, key, better) for key, _, _, better in columns}
    for r in rows:
        cells = [f"`{r['controller']}`", "alone" if r["navigates"] else "as Fig. 1's reacher"]
        for key, _, fmt, _ in columns:
            text = _fmt(r.get(key), fmt)
            value = r.get(key)
            if (
                value is not None
                and best[key] is not None
                and _competes(r, key)
                and _fmt(best[key], fmt) == text
            ):
                text = f"**{text}**"
            cells.append(text)
        cells += [_fmt(r.get(k), f) for k, _, f in TRAINING]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _where_ekm_stands(rows: Sequence[dict[str, Any]], task: str) -> str:
    """Which controllers beat the indirect EKM in which column, in words from the numbers."""
    ekm = next((r for r in rows if r["controller"] == "ekm_indirect"), None)
    if ekm is None:
        return ""
    columns = COLUMNS["reaching" if task == "reaching" else "navigation"]
    parts = []
    for key, heading, fmt, better in columns:
        mine = ekm.get(key)
        if mine is None or not math.isfinite(mine):
            continue
        beaten = [
            r["controller"]
            for r in rows
            if r is not ekm
            and _competes(r, key)
            and r.get(key) is not None
            and math.isfinite(r[key])
            and _fmt(r[key], fmt) != _fmt(mine, fmt)
            and (r[key] - mine) * better > 0
        ]
        if beaten:
            parts.append(f"{heading}: {', '.join(f'`{b}`' for b in beaten)}")
    if not parts:
        return "The indirect EKM is best or tied in every column.\n"
    return (
        "Better than the indirect EKM (among the rows that reach at least half the time) — "
        + "; ".join(parts)
        + ".\n"
    )


def markdown_report(document: dict[str, Any]) -> str:
    """REPORT.md of a leaderboard run."""
    rows = document["rows"]
    lines = [
        "# hybridnav leaderboard: the EKM against classic and RL controllers",
        "",
        f"Made by `hnav compare` (seed {document['seed']}) in **{document['wall_s']:.0f} s**, "
        f"{document['created_utc']}, hybridnav {document['hybridnav_version']} at commit "
        f"`{document['git_commit']}`. Every controller drives the same robot through the same "
        "envs and sees the same observation. *As Fig. 1's reacher*: the controller is the "
        "target-reaching module, and the Braitenberg avoider and fusion complete the "
        "architecture (in the reaching test it drives alone, as in the protocol). *Alone*: it "
        "avoids by itself. Training counts simulated robot time: an EKM's 5 trials × 100,000 "
        "ticks of 1.024 s are 142 h (the best trial drives).",
        "",
    ]
    for task in document["tasks"]:
        name = task["name"]
        task_rows = [r for r in rows if r["task"] == name]
        lines += [f"## {TASK_TITLES[name]}", "", _task_scope(task), ""]
        lines += [task_table(task_rows, name), _where_ekm_stands(task_rows, name)]
    lines += ["![the leaderboard](compare.png)", ""]
    return "\n".join(lines)


def _task_scope(task: dict[str, Any]) -> str:
    if task["name"] == "reaching":
        return (
            f"{task['episodes']} trial(s) × {task['targets']} targets: the protocol's own test "
            "targets (uniform over a 0.5 m disc, in sequence from the origin), each until the "
            "robot stops. E is the mean distance at rest (Eq. 11)."
        )
    if task["name"] == "suite":
        return (
            f"Worlds {task['first']}–{task['first'] + task['count'] - 1} of suite "
            f"`{task['worlds'][0]}`, {task['episodes']} seed(s) each, noise on."
        )
    return (
        f"{', '.join(f'`{w}`' for w in task['worlds'])}, {task['episodes']} seed(s) each, "
        "noise on. Path ratio and time over the runs that reached the goal."
    )


def figure(document: dict[str, Any], path: Path) -> Path:
    """Bars of each task's success and of the reaching test's E, per controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hybridnav.plots.style import write_figure

    tasks = [t["name"] for t in document["tasks"]]
    rows = document["rows"]
    panels = [(t, "success") for t in tasks]
    if "reaching" in tasks:
        panels.append(("reaching", "E_mm"))
    fig, axes = plt.subplots(1, len(panels), figsize=(3.2 * len(panels), 3.0), squeeze=False)
    for ax, (task, key) in zip(axes[0], panels, strict=True):
        task_rows = [r for r in rows if r["task"] == task]
        names = [r["controller"] for r in task_rows]
        values = [(r.get(key) or 0.0) * (100.0 if key == "success" else 1.0) for r in task_rows]
        ax.barh(range(len(names)), values, color="0.4")
        ax.set_yticks(range(len(names)), names, fontsize=7)
        ax.invert_yaxis()
        ax.set_title(f"{task}: {'success [%]' if key == 'success' else 'E [mm]'}", fontsize=8)
        ax.tick_params(axis="x", labelsize=7)
    fig.tight_layout()
    try:
        return write_figure(fig, path)
    finally:
        plt.close(fig)
