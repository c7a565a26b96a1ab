"""Progress: plain lines off a terminal; bars fed from worker processes on one."""

from __future__ import annotations

import logging
import time

import pytest

from hybridnav import progress
from hybridnav.workers import parallel_map


def test_off_a_terminal_only_the_lines_print(capsys: pytest.CaptureFixture[str]) -> None:
    assert progress.plain()  # pytest captures stdout: not a terminal
    with progress.progress_display():
        progress.report("indirect trial 0", 4096, 100000)
        progress.report("indirect trial 0", 10000, 100000, "indirect trial 0: E = 3.1 mm")
    progress.report("x", 1, 2, "outside any display")
    assert capsys.readouterr().out == "indirect trial 0: E = 3.1 mm\noutside any display\n"


def test_ci_forces_plain_lines(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("sys.stdout.isatty", lambda: True, raising=False)
    monkeypatch.setenv("CI", "true")
    assert progress.plain()
    monkeypatch.delenv("CI")
    monkeypatch.delenv("HNAV_PLAIN", raising=False)
    assert not progress.plain()


def test_on_a_terminal_workers_reports_reach_the_bars(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(progress, "plain", lambda: False)
    seen: list[progress.Report] = []
    original = progress._Display.__call__

    def spy(self: progress._Display, item: progress.Report) -> None:
        seen.append(item)
        original(self, item)

    monkeypatch.setattr(progress._Display, "__call__", spy)
    root = logging.getLogger()
    stream = logging.StreamHandler()
    root.addHandler(stream)
    try:
        with progress.progress_display():
            # the log handler goes through the bars' console while they show
            assert stream not in root.handlers
            # each worker reports ("job", item, 3) from its own process
            parallel_map(progress.counter("job", 3), [1, 2, 3], workers=2)
            deadline = time.monotonic() + 10
            while len(seen) < 3 and time.monotonic() < deadline:
                time.sleep(0.05)
        assert stream in root.handlers
    finally:
        root.removeHandler(stream)
    assert sorted(r.completed for r in seen) == [1, 2, 3]
    assert {(r.key, r.total) for r in seen} == {("job", 3)}


def test_a_note_drops_the_key_the_bar_shows() -> None:
    assert progress._note("direct trial 1", "direct trial 1: step 10/20  E = 2 mm") == (
        "step 10/20  E = 2 mm"
    )
    assert progress._note("k", "warning: something") == "warning: something"
