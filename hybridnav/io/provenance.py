"""What made a result: the resolved config, the seed, the package version and the git commit."""

from __future__ import annotations

import subprocess
from datetime import UTC, datetime
from functools import lru_cache
from pathlib import Path
from typing import Any

from hybridnav import __version__


def _git(*args: str, cwd: Path) -> str:
    return subprocess.run(
        ["git", *args], cwd=cwd, capture_output=True, text=True, timeout=5, check=True
    ).stdout.strip()


@lru_cache(maxsize=1)
def git_commit() -> str:
    """The commit this code came from, ``-dirty`` if it had uncommitted changes.

    A checkout (or editable install) asks git; a wheel carries the commit it was built from;
    anything else is ``unknown``.
    """
    package = Path(__file__).resolve().parents[1]
    checkout = package.parent
    stamp = package / "_commit.txt"  # written into wheels by hatch_build.py
    if stamp.is_file():
        return stamp.read_text().strip() or "unknown"
    try:
        if Path(_git("rev-parse", "--show-toplevel", cwd=checkout)).resolve() != checkout:
            return "unknown"
        sha = _git("rev-parse", "HEAD", cwd=checkout)
        dirty = _git("status", "--porcelain", "--untracked-files=no", cwd=checkout)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return f"{sha}-dirty" if dirty else sha


def provenance(config_yaml: str, seed: int) -> dict[str, Any]:
    """The attributes every result file carries."""
    return {
        "config_yaml": config_yaml,
        "seed": int(seed),
        "hybridnav_version": __version__,
        "git_commit": git_commit(),
        "created_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
    }
