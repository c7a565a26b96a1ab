"""Running ``hnav`` in a subprocess, as a user's shell would (shared by the CLI tests)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

TINY_TRAINING = (
    "protocol=smoke",
    "protocol.train_steps=300",
    "protocol.test_interval_steps=300",
    "protocol.test_targets=4",
    "protocol.n_trials=1",
)
"""An ``hnav train`` of one 300-step trial (about a second)."""


def hnav(*args: str, cwd: Path, **run: Any) -> subprocess.CompletedProcess[str]:
    """``python -m hybridnav ARGS`` in ``cwd``, output captured as text (``run``: more
    arguments of ``subprocess.run``, e.g. ``env``)."""
    return subprocess.run(
        [sys.executable, "-m", "hybridnav", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        **run,
    )
