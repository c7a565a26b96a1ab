"""What made a result: the resolved config, the seed, the package version and the git commit."""

from __future__ import annotations

import subprocess
from datetime import UTC, datetime
from functools import lru_cache
from pathlib import Path
from typing import Any

from hybridnav import __version__


@lru_cache(maxsize=1)
def git_commit() -> str:
    """The checkout's commit (``-dirty`` if it has uncommitted changes), else ``unknown``.

    An installed wheel has no repository beside it; then the version alone identifies it.
    """
    package_dir = Path(__file__).resolve().parents[1]
    try:
        top = subprocess.run(
            ["git", "rev-parse", "--show-toplevel"],
            cwd=package_dir,
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        if Path(top).resolve() != package_dir.parent:
            return "unknown"
        sha = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=top,
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=top,
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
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
