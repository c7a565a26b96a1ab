"""Work spread over processes, reporting to this process's progress display."""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from typing import TypeVar

T = TypeVar("T")
R = TypeVar("R")


def parallel_map(
    fn: Callable[[T], R],
    items: Sequence[T],
    workers: int,
    on_result: Callable[[int], None] | None = None,
) -> list[R]:
    """``[fn(item) for item in items]``, in up to ``workers`` processes when worth it.

    Processes are spawned, not forked: a forked child of a process that holds numba's or
    Hydra's threads can hang.  ``fn`` must be a module-level function.  Workers report to
    this process's progress display; ``on_result(k)`` is called here with the number of
    results so far, as they come (in order).

    An exception in a worker is raised here, as it was raised there (a
    :class:`~hybridnav.errors.HybridNavError` keeps its message and class, so it still ends
    the command as one line).  Then, and on Ctrl-C, the items not yet started are dropped
    and the running workers are ended at once (their results are lost anyway: a full disk
    would fail each in turn, after its whole training), so no process outlives the call.
    Workers ignore SIGINT: Ctrl-C is this process's to handle, and an idle worker would
    otherwise print a traceback of its own.
    """
    from hybridnav.progress import worker_sink

    results: list[R] = []
    if workers <= 1 or len(items) <= 1:
        for item in items:
            results.append(fn(item))
            if on_result is not None:
                on_result(len(results))
        return results
    pool = ProcessPoolExecutor(
        min(workers, len(items)),
        mp_context=get_context("spawn"),
        initializer=_start_worker,
        initargs=(worker_sink(),),
    )
    try:
        for result in pool.map(fn, items):
            results.append(result)
            if on_result is not None:
                on_result(len(results))
    except BaseException:
        _stop(pool)
        raise
    pool.shutdown()
    return results


def _start_worker(sink: object) -> None:
    """Pool initializer: ignore SIGINT, and report to the parent's display."""
    from hybridnav.progress import attach_worker

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    attach_worker(sink)


def _stop(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the workers now (3.14 has ``terminate_workers``).

    SIGPIPE is ignored from here on: ``hnav`` gives it its default action (a closed stdout
    ends it quietly), but the pool's pipes to the ended workers are still written to, up to
    the interpreter's exit (the queue's feeder flushing cancelled items), and would end it by
    SIGPIPE before it reports why it stopped.
    """
    if hasattr(signal, "SIGPIPE") and threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGPIPE, signal.SIG_IGN)
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in procs:
        process.terminate()
    for process in procs:
        process.join(timeout=5)
