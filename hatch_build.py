"""Build hook: stamp the wheel with the git commit it was built from.

An installed wheel has no repository beside it, so without this a result file made by a
plain ``pip install .`` could only name the package version.
"""

from __future__ import annotations

import subprocess
import tempfile
from pathlib import Path
from typing import Any

from hatchling.builders.hooks.plugin.interface import BuildHookInterface


def _commit(root: str) -> str:
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=root,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return f"{sha}-dirty" if dirty else sha


class CustomBuildHook(BuildHookInterface):  # type: ignore[misc]
    """Adds ``hybridnav/_commit.txt`` to the wheel."""

    def initialize(self, version: str, build_data: dict[str, Any]) -> None:
        if version == "editable":
            return  # an editable install runs from the checkout, and git answers there
        stamp = Path(tempfile.mkdtemp()) / "_commit.txt"
        stamp.write_text(_commit(self.root) + "\n")
        build_data["force_include"][str(stamp)] = "hybridnav/_commit.txt"
