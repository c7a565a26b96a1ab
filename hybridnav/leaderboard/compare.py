"""``hnav compare``: prepare every controller, run every task, write the table and the report.

Preparing (training the EKMs and the RL policies, or loading what ``out_dir/models`` keeps)
runs first, one controller at a time; then every (controller, task) pair runs, in parallel
processes, each rebuilding its controller from the kept model.  Written into ``out_dir``:
``results.json`` (the rows, the config, seed, version and commit), ``runs.jsonl`` (one line per
episode), ``REPORT.md`` and ``compare.png``.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from hybridnav.app.config import node
from hybridnav.errors import HybridNavError
from hybridnav.leaderboard.controllers import Context, Preparation, controllers
from hybridnav.leaderboard.tasks import TaskSpec, run_task, summarise

SCHEMA = "hybridnav.compare"
SCHEMA_VERSION = 1
TASKS = ("reaching", "scenarios", "suite")


def _context(cfg: DictConfig, out_dir: Path) -> Context:
    return Context(
        models_dir=out_dir / "models",
        seed=int(cfg.seed),
        protocol=str(cfg.protocol),
        workers=int(cfg.workers),
        retrain=bool(cfg.retrain),
        rl=node(cfg, "rl"),
    )


def task_specs(cfg: DictConfig) -> list[TaskSpec]:
    """The tasks ``cfg.tasks`` lists, each from its settings node."""
    specs = []
    settings = node(cfg, "task_settings")
    for name in cfg.tasks:
        if name not in TASKS:
            raise HybridNavError(f"tasks: unknown task {name!r}; known: {', '.join(TASKS)}")
        s = dict(settings.get(name) or {})
        try:
            specs.append(
                TaskSpec(
                    name=name,
                    episodes=int(s.pop("episodes")),
                    targets=int(s.pop("targets", 50)),
                    worlds=tuple(s.pop("worlds", ())),
                    first=int(s.pop("first", 0)),
                    count=int(s.pop("count", 0)),
                )
            )
        except KeyError as err:
            raise HybridNavError(f"task_settings.{name}: {err.args[0]} is missing") from None
        if s:
            raise HybridNavError(f"task_settings.{name}.{next(iter(s))}: not a task setting")
    return specs


def _controller(label: str, params: dict[str, Any]) -> Any:
    return controllers.create(params, where=f"controllers.{label}")


def _run_pair(args: tuple[str, dict[str, Any], TaskSpec, Context]) -> list[dict[str, Any]]:
    """One controller on one task, in a worker: rebuilt and loaded from the kept models."""
    label, params, task, context = args
    controller = _controller(label, params)
    controller.prepare(replace(context, retrain=False))  # what the preparing stage kept
    records = run_task(task, controller, context.seed)
    for r in records:
        r["controller"] = label
    return records


def compare(cfg: DictConfig) -> list[Path]:
    """Run the leaderboard ``cfg`` describes; the files written."""
    from hybridnav.io.files import atomic_write_text, make_folder
    from hybridnav.io.provenance import provenance
    from hybridnav.leaderboard.report import figure, markdown_report
    from hybridnav.workers import parallel_map

    started = time.perf_counter()
    out_dir = make_folder(Path(str(cfg.out_dir)), "output folder")
    context = _context(cfg, out_dir)
    entries = node(cfg, "controllers")
    chosen = list(cfg.run) if cfg.get("run") else list(entries)
    for label in chosen:
        if label not in entries:
            raise HybridNavError(f"run: no controller {label!r} in controllers")
    tasks = task_specs(cfg)
    built = {label: _controller(label, dict(entries[label])) for label in chosen}  # check all first
    preparations: dict[str, Preparation] = {}
    for k, label in enumerate(chosen, 1):
        print(f"[prepare {k}/{len(chosen)}] {label}", flush=True)
        preparations[label] = built[label].prepare(context)
        p = preparations[label]
        print(
            f"  {p.source}: {p.sim_hours:.2f} simulated hours, {p.wall_s:.0f} s of wall time",
            flush=True,
        )
    pairs = [(label, dict(entries[label]), task, context) for task in tasks for label in chosen]
    workers = context.workers or os.cpu_count() or 1
    print(f"[run] {len(pairs)} controller-task pairs on {min(workers, len(pairs))} process(es)")
    results = parallel_map(_run_pair, pairs, workers, on_result=_announce(pairs))
    rows = []
    all_records = []
    for (label, _, task, _), records in zip(pairs, results, strict=True):
        all_records.extend(records)
        row = {"controller": label, "task": task.name, **summarise(task.name, records)}
        p = preparations[label]
        row.update(
            {
                "navigates": bool(built[label].navigates),
                "training_sim_hours": p.sim_hours,
                "training_wall_s": p.wall_s,
                "training_source": p.source,
            }
        )
        rows.append(row)
    elapsed = time.perf_counter() - started
    config_yaml = OmegaConf.to_yaml(cfg)
    document = {
        "schema": SCHEMA,
        "schema_version": SCHEMA_VERSION,
        **provenance(config_yaml, int(cfg.seed)),
        "wall_s": elapsed,
        "tasks": [asdict(t) for t in tasks],
        "rows": [_finite(r) for r in rows],
    }
    written = [
        atomic_write_text(
            out_dir / "runs.jsonl",
            "".join(json.dumps(_finite(r)) + "\n" for r in all_records),
            "episode records",
        ),
        atomic_write_text(
            out_dir / "results.json", json.dumps(document, indent=2) + "\n", "leaderboard"
        ),
    ]
    written.append(figure(document, out_dir / "compare.png"))
    written.append(
        atomic_write_text(out_dir / "REPORT.md", markdown_report(document), "leaderboard report")
    )
    return written


def _announce(pairs: list[tuple[str, dict[str, Any], TaskSpec, Context]]) -> Any:
    def on_result(k: int) -> None:
        label, _, task, _ = pairs[k - 1]
        print(f"  [{k}/{len(pairs)}] {label} on {task.name}", flush=True)

    return on_result


def _finite(record: dict[str, Any]) -> dict[str, Any]:
    """JSON without NaN: a figure nobody measured is null."""

    def clean(v: Any) -> Any:
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, list):
            return [clean(x) for x in v]
        return v

    return {k: clean(v) for k, v in record.items()}
