"""Progress of long work: rich bars on a terminal, plain lines elsewhere (pipes, CI, logs).

Work reports through :func:`report` wherever it runs: in the process that opened a
:func:`progress_display`, or in a worker process of :func:`~hybridnav.trials.protocol.parallel_map`,
whose reports travel back over a queue.  With no display open, :func:`report` prints its
line (if any) and nothing else, which is what a plain run has always printed.

On a terminal, each piece of work (``key``: e.g. ``indirect trial 2``) gets a bar, and the
lines go into the bar's note instead of scrolling; ``print`` output and log records appear
above the bars, not through them.  ``HNAV_PLAIN=1`` or ``CI`` set, or output that is not a
terminal, gives the plain lines.
"""

from __future__ import annotations

import functools
import logging
import os
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

_STOP = None


@dataclass(frozen=True, slots=True)
class Report:
    """One piece of news: ``completed`` of ``total`` done for ``key``, and a line to show."""

    key: str
    completed: int
    total: int
    line: str | None = None


_sink: Any = None  # the open display's handle, or a worker's queue (its ``put``)
_lock = threading.Lock()


def plain() -> bool:
    """Whether to print plain lines instead of bars."""
    if os.environ.get("HNAV_PLAIN") or os.environ.get("CI"):
        return True
    return not (hasattr(sys.stdout, "isatty") and sys.stdout.isatty())


JOB_LABEL_ENV = "HNAV_JOB_LABEL"
"""Set by a sweep job (``job 3``): its lines start with ``[job 3]``, in its workers too."""


def report(key: str, completed: int, total: int, line: str | None = None) -> None:
    """Tell the open display (or print ``line``) that ``key`` has done ``completed``/``total``."""
    label = os.environ.get(JOB_LABEL_ENV)
    if label and line is not None:
        line = f"[{label}] {line}"
    item = Report(key, int(completed), int(total), line)
    sink = _sink
    if sink is None:
        if line is not None:
            print(line, flush=True)
        return
    sink(item)


def counter(key: str, total: int) -> Callable[[int], None]:
    """``f(done)``: report ``done`` of ``total`` for ``key``."""
    return functools.partial(_count, key, total)


def _count(key: str, total: int, done: int) -> None:
    report(key, done, total)


def worker_sink() -> Any:
    """What a worker process needs to report to this process's display (None: no display)."""
    return getattr(_sink, "queue", None)


def attach_worker(queue: Any) -> None:
    """Pool initializer: send this worker's reports to ``queue`` (None: print them)."""
    global _sink
    _sink = None if queue is None else queue.put


class _Display:
    """A rich :class:`~rich.progress.Progress` fed by reports from this and worker processes."""

    def __init__(self) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.console = Console(stderr=False)
        self.progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            TextColumn("{task.fields[note]}"),
            console=self.console,
            transient=False,
        )
        self.tasks: dict[str, Any] = {}
        self.queue: Any = None
        self._thread: threading.Thread | None = None

    def __call__(self, item: Report) -> None:
        with _lock:
            task = self.tasks.get(item.key)
            if task is None:
                task = self.progress.add_task(item.key, total=item.total, note="")
                self.tasks[item.key] = task
            self.progress.update(task, completed=item.completed, total=item.total)
            if item.line is not None:
                if item.line.startswith(("warning", "note")):
                    self.progress.console.print(item.line)
                else:
                    self.progress.update(task, note=_note(item.key, item.line))

    def start(self) -> None:
        import multiprocessing

        self.progress.start()
        self.queue = multiprocessing.get_context("spawn").Queue()
        self._thread = threading.Thread(target=_drain, args=(self.queue, self), daemon=True)
        self._thread.start()

    def stop(self) -> None:
        _stop_draining(self.queue, self._thread)
        self.progress.stop()


def _drain(queue: Any, show: Callable[[Report], None]) -> None:
    """Show the workers' reports in this process until :data:`_STOP`."""
    while True:
        item = queue.get()
        if item is _STOP:
            return
        show(item)


def _stop_draining(queue: Any, thread: threading.Thread | None) -> None:
    if thread is not None:
        queue.put(_STOP)
        thread.join(timeout=5)
    if queue is not None:
        queue.close()


def _note(key: str, line: str) -> str:
    """A report's line without the key it repeats (the bar already shows it)."""
    head = line.split(":", 1)
    return head[1].strip() if len(head) == 2 and head[0].startswith(key) else line


class _Plain:
    """No display: each report's line, printed as it comes.

    Workers' lines come over a queue and this process prints them all, one whole line per
    write: processes writing to one pipe themselves can run their lines together.
    """

    def __init__(self) -> None:
        self.queue: Any = None
        self._thread: threading.Thread | None = None

    def __call__(self, item: Report) -> None:
        if item.line is not None:
            with _lock:
                sys.stdout.write(f"{item.line}\n")
                sys.stdout.flush()

    def start(self) -> None:
        import multiprocessing

        self.queue = multiprocessing.get_context("spawn").Queue()
        self._thread = threading.Thread(target=_drain, args=(self.queue, self), daemon=True)
        self._thread.start()

    def stop(self) -> None:
        _stop_draining(self.queue, self._thread)


@contextmanager
def progress_display() -> Iterator[None]:
    """Show the reports made inside this block (re-entrant: an inner block joins the outer)."""
    global _sink
    if _sink is not None:
        yield
        return
    display: _Display | _Plain = _Plain() if plain() else _Display()
    display.start()
    handlers = _route_logging(display)
    _sink = display
    try:
        yield
    finally:
        _sink = None
        display.stop()
        _restore_logging(handlers)


def _route_logging(display: _Display | _Plain) -> list[tuple[logging.Handler, logging.Handler]]:
    """Send terminal log handlers (Hydra's among them) through the bars' console."""
    if not isinstance(display, _Display):
        return []
    from rich.logging import RichHandler

    swapped: list[tuple[logging.Handler, logging.Handler]] = []
    root = logging.getLogger()
    for handler in list(root.handlers):
        if isinstance(handler, logging.StreamHandler) and not isinstance(
            handler, logging.FileHandler
        ):
            rich_handler = RichHandler(console=display.console, show_path=False)
            rich_handler.setLevel(handler.level)
            root.removeHandler(handler)
            root.addHandler(rich_handler)
            swapped.append((handler, rich_handler))
    return swapped


def _restore_logging(swapped: list[tuple[logging.Handler, logging.Handler]]) -> None:
    root = logging.getLogger()
    for original, replacement in swapped:
        root.removeHandler(replacement)
        root.addHandler(original)
