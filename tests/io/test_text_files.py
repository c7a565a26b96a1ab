"""Small result files (JSON, Markdown) appear atomically and fail in one line."""

from __future__ import annotations

from pathlib import Path

import pytest

from hybridnav.errors import HybridNavError
from hybridnav.io.files import atomic_write_text


def test_atomic_write_text_writes_and_replaces_without_leftovers(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "metrics.json"
    assert atomic_write_text(path, "first\n") == path
    assert path.read_text() == "first\n"
    atomic_write_text(path, "second ü\n")
    assert path.read_text(encoding="utf-8") == "second ü\n"
    assert [p.name for p in path.parent.iterdir()] == ["metrics.json"]
    assert path.stat().st_mode & 0o777 == 0o644


def test_atomic_write_text_to_an_unwritable_target_is_a_user_error(tmp_path: Path) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    target = blocker / "metrics.json"
    with pytest.raises(HybridNavError, match="cannot write") as err:
        atomic_write_text(target, "{}\n")
    assert str(target) in str(err.value)
    assert "\n" not in str(err.value)
    assert [p.name for p in tmp_path.iterdir()] == ["a_file"]


def test_atomic_write_text_failure_keeps_the_old_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import os

    path = tmp_path / "metrics.json"
    atomic_write_text(path, "old\n")

    def boom(*args: object) -> None:
        raise OSError("no rename today")

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(
        HybridNavError, match=r"metrics.json: cannot write the file \(no rename today\)"
    ):
        atomic_write_text(path, "new\n")
    monkeypatch.undo()
    assert path.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.json"]
