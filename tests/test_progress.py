"""Progress: plain lines off a terminal; bars fed from worker processes on one."""

from __future__ import annotations

import logging
import os
import re
import subprocess
import sys
import time
from pathlib import Path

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


def _chatty(job: tuple[int, float, float]) -> int:
    """Lines from one worker as fast as it can, from ``start`` to ``end`` (wall clock), so
    the workers' lines overlap in time as parallel trials' do."""
    worker, start, end = job
    while time.time() < start:
        time.sleep(0.01)
    step = 0
    while time.time() < end:
        progress.report(f"trial {worker}", step, 1, f"indirect trial {worker}: E = {step} mm")
        step += 1
    return step


def test_plain_lines_from_parallel_workers_never_run_together() -> None:
    code = (
        "import time\n"
        "from hybridnav import progress\n"
        "from hybridnav.workers import parallel_map\n"
        "from test_progress import _chatty\n"
        "t = time.time() + 4.0  # both workers are up by then\n"
        "with progress.progress_display():\n"
        "    print(sum(parallel_map(_chatty, [(0, t, t + 0.5), (1, t, t + 0.5)], workers=2)))\n"
    )
    here = Path(__file__).parent
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        cwd=here,
        env={**os.environ, "HNAV_PLAIN": "1", "PYTHONPATH": str(here)},
        timeout=120,
    ).stdout
    *lines, total = out.splitlines()
    re_line = re.compile(r"indirect trial [01]: E = \d+ mm")
    assert len(lines) == int(total) > 1000
    assert all(re_line.fullmatch(line) for line in lines), [
        line for line in lines if not re_line.fullmatch(line)
    ][:3]


def test_a_sweep_jobs_lines_carry_its_label(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv(progress.JOB_LABEL_ENV, "job 3")
    progress.report("indirect trial 0", 1, 2, "indirect trial 0: E = 3.1 mm")
    assert capsys.readouterr().out == "[job 3] indirect trial 0: E = 3.1 mm\n"


def test_a_first_run_says_numba_is_compiling(tmp_path: Path) -> None:
    from hybridnav._numba_cache import needs_compiling

    class Dispatcher:
        class _cache:
            class _cache_file:
                _index_path = str(tmp_path / "kernel.nbi")

    assert needs_compiling(Dispatcher())
    (tmp_path / "kernel.nbi").write_bytes(b"")
    assert not needs_compiling(Dispatcher())
    assert not needs_compiling(object())  # numba moved its cache: no note, no error


def test_training_announces_the_compile_on_a_first_run(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from hybridnav.app import training
    from hybridnav.control.ekm import EkmSettings
    from hybridnav.trials.compiled import CompiledKinematic
    from hybridnav.trials.protocol import ProtocolSettings

    testbed = CompiledKinematic.__new__(CompiledKinematic)
    for cold in (True, False):
        monkeypatch.setattr(CompiledKinematic, "compiles_first", staticmethod(lambda c=cold: c))
        training._announce(testbed, ProtocolSettings(), EkmSettings(), None)
        said = capsys.readouterr().out
        assert ("numba compiles the training kernels" in said) is cold
