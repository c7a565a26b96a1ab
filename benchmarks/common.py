"""What every benchmark shares: its figures as JSON lines, on stdout and in a results file.

Each figure is one object, ``{"name", "value", "unit", ...details}``.  With ``--out FILE``
the same lines go to FILE (atomically, when the benchmark ends), followed by one line named
``run`` that says where and when they were measured (commit, date, cores, Python): the
documentation's tables are rendered from these files (``results/benchmarks/``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from datetime import UTC, datetime
from pathlib import Path
from typing import Any


class Report:
    """The figures of one benchmark run."""

    def __init__(self, out: str | None) -> None:
        self.out = Path(out) if out else None
        self.rows: list[dict[str, Any]] = []

    def emit(self, name: str, value: float | None, unit: str, **extra: Any) -> dict[str, Any]:
        """Print (and keep) one figure, rounded to three decimals."""
        rounded = None if value is None else round(float(value), 3)
        return self.row({"name": name, "value": rounded, "unit": unit, **extra})

    def row(self, row: dict[str, Any]) -> dict[str, Any]:
        """Print (and keep) one row as it is."""
        print(json.dumps(row), flush=True)
        self.rows.append(row)
        return row

    def close(self) -> None:
        """Write the rows and the ``run`` line to ``--out``, if one was given."""
        if self.out is None:
            return
        from hybridnav.io.files import atomic_write_text
        from hybridnav.io.provenance import git_commit

        run = {
            "name": "run",
            "value": None,
            "unit": "",
            "script": Path(sys.argv[0]).name,
            "argv": [repository_relative(a) for a in sys.argv[1:]],
            "commit": git_commit(),
            "date_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "platform": platform.platform(),
        }
        text = "".join(json.dumps(r) + "\n" for r in [*self.rows, run])
        atomic_write_text(self.out, text)


REPOSITORY = Path(__file__).resolve().parents[1]


def repository_relative(arg: str) -> str:
    """A path argument inside the repository as the repository names it (the same record
    whichever folder the checkout or the shell is in); anything else as it is."""
    if arg.startswith("-") or "/" not in arg:
        return arg
    path = Path(arg).resolve()
    return path.relative_to(REPOSITORY).as_posix() if path.is_relative_to(REPOSITORY) else arg


REPORT = Report(None)
"""This process's figures (a benchmark script runs in a process of its own)."""


def emit(name: str, value: float | None, unit: str, **extra: Any) -> dict[str, Any]:
    """Print (and keep) one figure in :data:`REPORT`."""
    return REPORT.emit(name, value, unit, **extra)


def parse_args(parser: argparse.ArgumentParser) -> argparse.Namespace:
    """``parser``'s arguments, with ``--out FILE`` added: :data:`REPORT` also writes its lines
    there (``results/benchmarks/<script>.jsonl``) when it is closed."""
    parser.add_argument("--out", help="also write the JSON lines to this file")
    args = parser.parse_args()
    REPORT.out = Path(args.out) if args.out else None
    return args
