"""Work spread over processes, reporting to this process's progress display."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from typing import Any, TypeVar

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
    the command as one line); the items not yet started are dropped, and those running are
    waited for, so no process outlives the call.
    """
    from hybridnav.progress import worker_sink

    results: list[R] = []
    if workers <= 1 or len(items) <= 1:
        for item in items:
            results.append(fn(item))
            if on_result is not None:
                on_result(len(results))
        return results
    with ProcessPoolExecutor(
        min(workers, len(items)),
        mp_context=get_context("spawn"),
        initializer=_start_worker,
        initargs=(worker_sink(),),
    ) as pool:
        try:
            for result in pool.map(fn, items):
                results.append(result)
                if on_result is not None:
                    on_result(len(results))
        except BaseException:
            # the result is lost anyway: do not start the rest (a full disk would fail each
            # of them in turn, after its whole training)
            pool.shutdown(wait=True, cancel_futures=True)
            raise
    return results


def _start_worker(progress_queue: Any) -> None:
    """Pool initializer: report progress to the parent's display, and keep a Ctrl-C that
    lands in a finaliser (:func:`~hybridnav.errors.redeliver_lost_interrupts`)."""
    from hybridnav.errors import redeliver_lost_interrupts
    from hybridnav.progress import attach_worker

    attach_worker(progress_queue)
    redeliver_lost_interrupts()
