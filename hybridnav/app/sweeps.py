"""Sweeps (``hnav train -m ...``): a failing job records its error and the others finish.

Two halves, one per process:

* **in a job** (:func:`job_errors`, around each ``*_job`` task of :mod:`tasks`): a
  :class:`~hybridnav.errors.HybridNavError` becomes one line on stderr and a
  ``job_status.json`` in the job's folder.  Outside a sweep it then exits with its code (2,
  or 4 for a :class:`~hybridnav.errors.WriteError`); inside one it raises :class:`SweepJobError`, an ``Exception``, because Hydra's
  launchers catch ``Exception`` (and mark the job failed) but not the ``SystemExit`` that
  would take the whole sweep (or a joblib worker) down with it.  A sweep job also gets
  ``protocol.workers=0`` replaced by its share of the cores (:func:`prepare_job`).
* **in the parent** (:func:`supervise`, around Hydra's multirun in ``cli._forward``): the
  launcher Hydra builds is wrapped (:class:`_SupervisedLauncher`), so the parent knows how
  many jobs run at once (it tells the jobs through :data:`JOBS_AT_ONCE_ENV`), shows which
  jobs have finished while the launcher waits (a thread watching for ``job_status.json``
  files: a rich bar on a terminal, plain lines otherwise), keeps each failure instead of
  letting Hydra's sweeper re-raise the first one, and ends the sweep with a one-line
  summary and exit code 4 (a job could not write its results), 2 (any other user error) or 1
  (a crash), 0 when every job finished.

Hydra callbacks cannot do this: they are configured with ``_target_``, which our configs
never use, and their job hooks run in the job's process, not the parent's.
"""

from __future__ import annotations

import errno
import multiprocessing
import os
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hybridnav.errors import (
    EXIT_INTERRUPTED,
    EXIT_USER_ERROR,
    EXIT_WRITE_ERROR,
    HybridNavError,
    Interrupted,
    WriteError,
    redeliver_lost_interrupts,
)
from hybridnav.progress import JOB_LABEL_ENV

if TYPE_CHECKING:
    from hydra.core.utils import JobReturn
    from hydra.plugins.launcher import Launcher
    from omegaconf import DictConfig

STATUS_FILE = "job_status.json"
"""Written into every sweep job's folder (and a run folder Hydra made) when the job ends."""

JOBS_AT_ONCE_ENV = "HNAV_JOBS_AT_ONCE"
"""How many sweep jobs share this machine; the parent sets it for launchers that run here."""

EXIT_CRASH = 1

# launchers whose jobs run on this machine, and how many at once (None: the whole batch)
_LOCAL_LAUNCHERS = ("BasicLauncher", "JoblibLauncher", "LocalLauncher")
_POLL_S = 0.25


class SweepJobError(Exception):
    """A sweep job's user error, raised so Hydra's launcher records the job as failed.

    Carries only the message and the exit code (2, or 4 for a result that could not be
    written), so it pickles across joblib, submitit and Ray.
    """

    def __init__(self, message: str, exit_code: int = EXIT_USER_ERROR) -> None:
        super().__init__(message)
        self.message = message
        self.exit_code = exit_code

    def __reduce__(self) -> tuple[type[SweepJobError], tuple[str, int]]:
        return type(self), (self.message, self.exit_code)


def in_sweep() -> bool:
    """Whether this process runs a job of a Hydra multirun."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    return HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN


def _job_folder(cfg: DictConfig) -> Path | None:
    """The job's output folder, where its status goes; None when there is none to write."""
    from hydra.core.hydra_config import HydraConfig

    if HydraConfig.initialized():
        out = Path(str(HydraConfig.get().runtime.output_dir))
        # a single run folder only if Hydra made one (hnav plan writes none: output_subdir null)
        if in_sweep() or (out / ".hydra").is_dir():
            return out
        return None
    try:  # a test or notebook calling a *_job function with paths.output_dir set
        return Path(str(cfg.paths.output_dir))
    except Exception:
        return None


def _job_num() -> int | None:
    from hydra.core.hydra_config import HydraConfig

    if not HydraConfig.initialized():
        return None
    try:
        return int(HydraConfig.get().job.num)
    except Exception:  # a single run has no job number
        return None


def record_status(
    folder: Path | None, status: str, exit_code: int, error: str = "", quiet: bool = False
) -> None:
    """Write ``job_status.json`` into ``folder``: how the job ended, and its error if any.

    A status that cannot be written is a warning (``quiet``: not even that, when the job's own
    error already says that the folder cannot be written); a folder that does not exist (it
    was removed while the job ran) gets none.
    """
    from hybridnav.io.metrics import JobStatus

    if folder is None or not folder.is_dir():  # none, or removed meanwhile: not made again
        return
    finished = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    try:
        JobStatus(status, exit_code, error, _job_num(), finished).write(
            folder / STATUS_FILE, parents=False
        )
    except HybridNavError as err:  # a full disk must not hide the job's own error
        if not quiet:
            print(f"hnav: warning: {' '.join(str(err).split())}", file=sys.stderr)


def worker_count(cores: int, jobs_at_once: int) -> int:
    """Trial processes for one of ``jobs_at_once`` jobs sharing ``cores`` cores (at least 1)."""
    return max(1, cores // max(1, jobs_at_once))


def _available_cores() -> int:
    # the cores this process may run on: under Slurm or a container, fewer than the machine's
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0)) or 1
    return os.cpu_count() or 1


def prepare_job(cfg: DictConfig) -> None:
    """Make a sweep job a good neighbour of the jobs running beside it.

    * ``protocol.workers=0`` (one process per core) becomes ``cores // jobs at once``, so
      ``n_jobs`` training jobs do not each start a process per core.
    * Its progress is plain lines (``HNAV_PLAIN``), labelled ``[job N]``: the parent's bar
      counts the jobs.
    * A joblib (loky) worker's default multiprocessing start method is ``"loky"``, which
      the spawned grandchildren of the trial pool cannot resolve: they die and the pool
      breaks.  Reset it to ``"spawn"``, which the trial pool uses anyway.
    """
    from omegaconf import open_dict, read_write

    if not in_sweep():
        return
    redeliver_lost_interrupts()  # a job's worker process did not start at cli.main
    # jobs running side by side share the terminal: the parent draws the only bar, and each
    # job's lines (its workers' too: they inherit the environment) say which job they are
    os.environ["HNAV_PLAIN"] = "1"
    os.environ[JOB_LABEL_ENV] = f"job {_job_num()}"
    method = multiprocessing.get_start_method(allow_none=True)
    if method is not None and method not in multiprocessing.get_all_start_methods():
        multiprocessing.set_start_method("spawn", force=True)
    protocol = cfg.get("protocol")
    if protocol is not None and protocol.get("workers") == 0:
        jobs_at_once = int(os.environ.get(JOBS_AT_ONCE_ENV) or 1)
        cores = _available_cores()
        with read_write(cfg), open_dict(cfg):
            cfg.protocol.workers = worker_count(cores, jobs_at_once)
        print(
            f"sweep job: protocol.workers={cfg.protocol.workers} ({cores} core(s), "
            f"{jobs_at_once} job(s) at once)",
            flush=True,
        )


def one_line(err: BaseException) -> str:
    """An error's message on one line."""
    return " ".join(str(err).split())


@contextmanager
def job_errors(cfg: DictConfig, kept: Callable[[], str] | None = None) -> Iterator[None]:
    """``user_errors()`` for a Hydra job, which also records how the job ended.

    A user error prints ``hnav: error: ...`` and writes ``job_status.json`` (status
    ``failed``); then it exits with its code outside a sweep (2, or 4 for a
    :class:`~hybridnav.errors.WriteError`), or raises :class:`SweepJobError` inside one.  An
    ``OSError`` that can only be a failed write (a full disk or quota, a read-only file
    system, a file too large) is a ``WriteError`` too, wherever it was raised.  Any other
    exception is a bug: recorded as ``crashed`` with its traceback
    on stderr, and re-raised.  A job that ends normally is recorded as ``completed``.  Ctrl-C
    is recorded as ``interrupted`` and raised as :class:`~hybridnav.errors.Interrupted` with
    what ``kept()`` says was kept.
    """
    folder = _job_folder(cfg)
    sweep = in_sweep()
    try:
        prepare_job(cfg)
        yield
    except (HybridNavError, OSError) as caught:
        err = _as_write_error(caught) if isinstance(caught, OSError) else caught
        if err is None:  # an OSError of another kind: a bug, as below
            _crashed(folder, sweep, caught)
            raise
        message = one_line(err)
        print(f"hnav: error: {message}", file=sys.stderr, flush=True)
        code = err.exit_code
        record_status(folder, "failed", code, message, quiet=isinstance(err, WriteError))
        if sweep:
            raise SweepJobError(message, code) from None
        raise SystemExit(code) from None
    except KeyboardInterrupt:
        message = kept() if kept is not None else "nothing was written under a final name"
        record_status(folder, "interrupted", EXIT_INTERRUPTED, message)
        raise Interrupted(message) from None
    except Exception as err:
        _crashed(folder, sweep, err)
        raise
    record_status(folder, "completed", 0)


def _crashed(folder: Path | None, sweep: bool, err: BaseException) -> None:
    if sweep:  # Hydra keeps only the exception: show where it came from
        traceback.print_exc(file=sys.stderr)
    record_status(folder, "crashed", EXIT_CRASH, f"{type(err).__name__}: {one_line(err)}")


_WRITE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG})
"""OS errors that only a write raises, whichever call let them through unnamed."""


def _as_write_error(err: OSError) -> WriteError | None:
    """A bare ``OSError`` of a failed write as a :class:`~hybridnav.errors.WriteError`."""
    from hybridnav.io.files import os_reason

    if err.errno not in _WRITE_ERRNOS:
        return None
    where = os.fsdecode(err.filename) if err.filename is not None else "a result file"
    return WriteError(f"{where}: cannot write ({os_reason(err, where)})")


# ---------------------------------------------------------------------------------------------
# the parent: progress, failures and the summary


@dataclass(frozen=True, slots=True)
class JobResult:
    """How one sweep job ended, as the parent sees it."""

    num: int
    folder: str
    ok: bool
    error: str = ""
    user_error: bool = False
    exit_code: int = EXIT_CRASH
    """The job's own exit code: 2 for a user error, 4 for a result it could not write."""


def _report_style() -> str:
    """``bar`` on a terminal, ``lines`` when piped or under CI."""
    if os.environ.get("CI") or not sys.stderr.isatty():
        return "lines"
    return "bar"


class _Progress:
    """Announces finished sweep jobs as their ``job_status.json`` files appear."""

    def __init__(self, sweep_dir: Path, nums: Sequence[int], total: Callable[[], int]) -> None:
        self.sweep_dir = sweep_dir
        self.nums = set(nums)
        self.total = total
        self.started = time.time() - 1.0  # mtimes can lag the clock a little
        self.seen: set[int] = set()
        self.done = 0
        self.failed = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="hnav-sweep-progress", daemon=True)
        self._bar: Any = None
        self._task: Any = None

    def __enter__(self) -> _Progress:
        if _report_style() == "bar":
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
            )

            self._bar = Progress(
                TextColumn("{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                console=Console(stderr=True),
            )
            self._bar.start()
            self._task = self._bar.add_task("sweep jobs", total=self.total())
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        self._scan()
        if self._bar is not None:
            self._bar.stop()

    def _watch(self) -> None:
        while not self._stop.wait(_POLL_S):
            self._scan()

    def _scan(self) -> None:
        try:
            paths = list(self.sweep_dir.rglob(STATUS_FILE))
        except OSError:
            return
        from hybridnav.io.metrics import JobStatus

        for path in paths:
            try:
                if path.stat().st_mtime < self.started:
                    continue  # a job of an earlier sweep into the same folder
                status = JobStatus.read(path)
            except (OSError, HybridNavError):
                continue
            if status.job_num is None or status.job_num not in self.nums:
                continue
            folder = str(path.parent.absolute())  # as Hydra reports it, when the scan misses it
            self.announce(JobResult(status.job_num, folder, status.completed, status.error))

    def announce(self, result: JobResult) -> None:
        """Print a line for a job that has just finished (once per job)."""
        with self._lock:
            if result.num in self.seen:
                return
            self.seen.add(result.num)
            if result.ok:
                self.done += 1
            else:
                self.failed += 1
            count = f"job {self.done + self.failed}/{self.total()}"
            line = (
                f"{count} done: {result.folder}"
                if result.ok
                else f"{count} failed: {result.folder}: {result.error}"
            )
            if self._bar is not None:
                self._bar.update(self._task, completed=self.done + self.failed)
                self._bar.console.print(line, markup=False, highlight=False, soft_wrap=True)
            else:
                print(line, flush=True)


def _result_of(ret: JobReturn, num: int) -> JobResult:
    """A Hydra job return as a :class:`JobResult` (its exception read without re-raising)."""
    from hydra.core.utils import JobStatus

    folder = ""
    try:
        folder = str(ret.hydra_cfg.hydra.runtime.output_dir)  # type: ignore[union-attr]
    except Exception:  # no Hydra config: the job failed before it started
        folder = str(ret.working_dir or "")
    if ret.status == JobStatus.COMPLETED:
        return JobResult(num, folder, ok=True)
    err = _job_exception(ret)
    if isinstance(err, SweepJobError):
        return JobResult(
            num, folder, ok=False, error=err.message, user_error=True, exit_code=err.exit_code
        )
    return JobResult(num, folder, ok=False, error=f"{type(err).__name__}: {one_line(err)}")


def _job_exception(ret: JobReturn) -> BaseException:
    """A failed job's exception, through Hydra's public ``return_value`` (which re-raises it),
    without the line it writes to stderr: the sweep's own summary says it better."""
    import contextlib
    import io

    try:
        with contextlib.redirect_stderr(io.StringIO()):
            ret.return_value  # noqa: B018 - the property re-raises the job's exception
    except BaseException as err:  # a job may have raised anything, SystemExit included
        return err
    return RuntimeError("the job failed without an exception")


def _jobs_at_once(launcher: Launcher, batch_size: int) -> int | None:
    """How many of ``batch_size`` jobs ``launcher`` runs on this machine at once; None if
    they run elsewhere (Slurm, Ray), where each job sizes itself to its own allocation."""
    kind = type(launcher).__name__
    if kind not in _LOCAL_LAUNCHERS:
        return None
    if kind == "BasicLauncher":
        return 1
    if kind == "JoblibLauncher":
        from joblib import effective_n_jobs  # type: ignore[import-untyped]

        n_jobs = getattr(launcher, "joblib", {}).get("n_jobs", -1)
        return max(1, min(int(effective_n_jobs(n_jobs)), batch_size))
    return batch_size  # submitit_local starts every job of the batch at once


@dataclass
class SweepLog:
    """Every job of a sweep, as it ended, for the closing summary."""

    results: list[JobResult] = field(default_factory=list)
    sweep_dir: str = ""

    @property
    def failures(self) -> list[JobResult]:
        """The jobs that did not complete."""
        return [r for r in self.results if not r.ok]

    def summary(self) -> str:
        """One line: how many jobs completed, and the failures (the first few in full)."""
        n, bad = len(self.results), self.failures
        head = f"sweep: {n - len(bad)} of {n} job(s) done"
        if not bad:
            return f"{head} in {self.sweep_dir}"
        shown = "; ".join(f"job {r.num} ({r.folder}): {r.error}" for r in bad[:3])
        more = f"; and {len(bad) - 3} more" if len(bad) > 3 else ""
        return f"hnav: error: {head}, {len(bad)} failed: {shown}{more}"

    def exit_code(self) -> int:
        """0 if every job completed; 4 if any could not write its results; else 2 if any had
        a user error; 1 if only crashes."""
        bad = self.failures
        if not bad:
            return 0
        if any(r.user_error and r.exit_code == EXIT_WRITE_ERROR for r in bad):
            return EXIT_WRITE_ERROR
        return EXIT_USER_ERROR if any(r.user_error for r in bad) else EXIT_CRASH


class _SupervisedLauncher:
    """Hydra's launcher, with progress and failures kept by the parent.

    Hydra's sweeper reads every job's ``return_value`` after a batch, which re-raises the
    first failed job's exception and abandons the remaining batches.  The failures are
    recorded in :class:`SweepLog` and handed back to the sweeper as completed jobs instead;
    the summary and the exit code come from the log once the sweep is over.
    """

    def __init__(self, inner: Launcher, log: SweepLog) -> None:
        self._inner = inner
        self._log = log

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Any:
        from hydra.core.utils import JobStatus

        config = getattr(self._inner, "config", None)
        sweep_dir = Path(str(config.hydra.sweep.dir)) if config is not None else Path(".")
        self._log.sweep_dir = str(sweep_dir)
        nums = range(initial_job_idx, initial_job_idx + len(job_overrides))
        at_once = _jobs_at_once(self._inner, len(job_overrides))
        saved = os.environ.pop(JOBS_AT_ONCE_ENV, None)
        if at_once is not None:  # process launchers pass the parent's environment on
            os.environ[JOBS_AT_ONCE_ENV] = str(at_once)
        known = len(self._log.results)

        def total() -> int:  # the jobs launched so far
            return known + len(job_overrides)

        try:
            with _Progress(sweep_dir, list(nums), total) as progress:
                returns = self._inner.launch(job_overrides, initial_job_idx=initial_job_idx)
                for num, ret in zip(nums, returns, strict=True):
                    result = _result_of(ret, num)
                    progress.announce(result)
                    self._log.results.append(result)
                    if not result.ok:
                        ret.status, ret.return_value = JobStatus.COMPLETED, None
        except KeyboardInterrupt:
            raise Interrupted(_interrupted_sweep(sweep_dir, total())) from None
        finally:
            os.environ.pop(JOBS_AT_ONCE_ENV, None)
            if saved is not None:
                os.environ[JOBS_AT_ONCE_ENV] = saved
        return returns


def _interrupted_sweep(sweep_dir: Path, total: int) -> str:
    """What Ctrl-C left of a sweep: the jobs that completed (their files are whole)."""
    from hybridnav.io.metrics import JobStatus

    completed = []
    for path in sorted(sweep_dir.glob(f"*/{STATUS_FILE}")):
        try:
            if JobStatus.read(path).completed:
                completed.append(path.parent.name)
        except HybridNavError:
            continue
    done = f" ({', '.join(completed)})" if completed else ""
    return (
        f"{len(completed)} of {total} job(s) of the sweep in {sweep_dir} completed{done}, "
        "their files whole; the others wrote nothing final"
    )


def _stop_ray_log_forwarding() -> None:
    """Disconnect from Ray, if a sweep used it, before the summary is printed.

    Ray's driver forwards the workers' output from a thread of its own, late and with
    ``print`` (text, then newline, in two writes); still connected, it wrote a job's last line
    into the middle of the summary line.  Shutting down joins that thread.  On a cluster it
    only disconnects this driver: the cluster keeps running.
    """
    ray = sys.modules.get("ray")
    if ray is not None and ray.is_initialized():
        ray.shutdown()


@contextmanager
def supervise() -> Iterator[SweepLog]:
    """Wrap every launcher Hydra builds meanwhile; end a sweep with its summary and exit code.

    Outside a sweep Hydra builds no launcher and nothing changes.  The summary goes to stdout
    when every job completed, else to stderr, followed by ``SystemExit`` (4, 2 or 1).
    """
    from hydra.core.plugins import Plugins

    log = SweepLog()
    original = Plugins.instantiate_launcher

    def instantiate_launcher(self: Plugins, *args: Any, **kwargs: Any) -> Launcher:
        inner = original(self, *args, **kwargs)
        return _SupervisedLauncher(inner, log)  # type: ignore[return-value]

    Plugins.instantiate_launcher = instantiate_launcher  # type: ignore[method-assign]
    try:
        yield log
    finally:
        Plugins.instantiate_launcher = original  # type: ignore[method-assign]
        if log.results:
            code = log.exit_code()
            _stop_ray_log_forwarding()
            stream = sys.stderr if code else sys.stdout
            stream.write(log.summary() + "\n")  # one write: no other thread's text inside it
            stream.flush()
            if code and sys.exc_info()[0] is None:
                raise SystemExit(code)
