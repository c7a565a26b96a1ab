"""The wheel carries conf/ and worlds/ inside the package, so hnav works from any folder."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    pytest.importorskip("hatchling")
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            str(ROOT),
            "--no-deps",
            "--no-build-isolation",
            "--quiet",
            "-w",
            str(out),
        ],
        check=True,
        capture_output=True,
        timeout=300,
    )
    (path,) = out.glob("hybridnav-*.whl")
    return path


def test_wheel_ships_configs_and_worlds(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for conf in (ROOT / "conf").rglob("*.yaml"):
        assert f"hybridnav/conf/{conf.relative_to(ROOT / 'conf').as_posix()}" in names
    for world in (ROOT / "worlds").glob("*.yaml"):
        assert f"hybridnav/worlds/{world.name}" in names
    assert "hybridnav/conf/__init__.py" in names
    assert "hybridnav/py.typed" in names
    assert "hybridnav/_commit.txt" in names
    assert any(n.endswith("entry_points.txt") for n in names)
