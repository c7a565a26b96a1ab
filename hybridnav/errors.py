"""The one user-facing failure path.

Anything the user can get wrong (a world file, a config override, a model file) raises
:class:`HybridNavError` with a message naming the file and the field.  :func:`user_errors`
turns it into one line on stderr and exit code 2; every other exception is a bug and keeps
its traceback.
"""

from __future__ import annotations

import difflib
import math
import sys
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager

EXIT_USER_ERROR = 2
EXIT_UNREACHABLE = 3
"""Exit code of `hnav plan` and `hnav run` when the planner finds no way to the goal."""
EXIT_WRITE_ERROR = 4
"""Exit code when a result cannot be written (a full disk, no permission, a vanished folder)."""
EXIT_INTERRUPTED = 130
"""Exit code after Ctrl-C (128 + SIGINT, as shells report it)."""
EXIT_BROKEN_PIPE = 141
"""Exit code when the reader of stdout went away (128 + SIGPIPE, as ``cat`` exits)."""


class HybridNavError(Exception):
    """Bad input from the user: a message that names the file and field at fault."""

    exit_code = EXIT_USER_ERROR


class WriteError(HybridNavError):
    """A result file that cannot be written: the message names the file and the OS error.

    Nothing is published under the file's final name, and files written before stay as they
    were (every write goes to a temporary file first, then is renamed into place).
    """

    exit_code = EXIT_WRITE_ERROR


class Interrupted(BaseException):
    """Ctrl-C, carrying what was kept and how to continue, for :func:`interrupts` to print.

    A ``BaseException``, as ``KeyboardInterrupt`` is, so no ``except Exception`` swallows it.
    """


def redeliver_lost_interrupts() -> None:
    """Keep a Ctrl-C that lands in a finaliser from being printed and lost.

    A ``KeyboardInterrupt`` raised while Python runs a weakref callback or a ``__del__`` (the
    garbage collector can run them at any bytecode) cannot propagate: Python prints
    "Exception ignored in ..." with a traceback and drops it.  This hook drops the printout
    instead and delivers the interrupt to the main thread again, so it reaches
    :func:`interrupts` like any other Ctrl-C.  Other unraisable errors print as before.
    """
    import _thread
    import threading

    default = sys.__unraisablehook__

    def hook(unraisable: sys.UnraisableHookArgs) -> None:
        if isinstance(unraisable.exc_value, KeyboardInterrupt | Interrupted):
            # from another thread, a moment later: raised here, it would be unraisable too
            redeliver = threading.Timer(0.02, _thread.interrupt_main)
            redeliver.daemon = True
            redeliver.start()
            return
        default(unraisable)

    sys.unraisablehook = hook


@contextmanager
def interrupts(nothing_kept: str = "nothing was written under a final name") -> Iterator[None]:
    """Turn Ctrl-C into one line on stderr (what was kept) and exit code 130, no traceback."""
    try:
        yield
    except Interrupted as err:
        print(f"\nhnav: interrupted: {err}", file=sys.stderr)
        raise SystemExit(EXIT_INTERRUPTED) from None
    except KeyboardInterrupt:
        print(f"\nhnav: interrupted: {nothing_kept}", file=sys.stderr)
        raise SystemExit(EXIT_INTERRUPTED) from None


def closest(name: str, choices: Iterable[str]) -> str:
    """Return ``" (did you mean 'x'?)"`` for the nearest choice, or ``""`` if none is near."""
    match = difflib.get_close_matches(name, list(choices), n=1, cutoff=0.5)
    return f" (did you mean '{match[0]}'?)" if match else ""


@contextmanager
def user_errors() -> Iterator[None]:
    """Print a :class:`HybridNavError` as one line on stderr and exit with its code (2, or 4
    for a :class:`WriteError`)."""
    try:
        yield
    except HybridNavError as err:
        message = " ".join(str(err).split())
        print(f"hnav: error: {message}", file=sys.stderr)
        raise SystemExit(err.exit_code) from None


def check_number(
    where: str,
    value: object,
    *,
    gt: float | None = None,
    ge: float | None = None,
    le: float | None = None,
    integer: bool = False,
) -> float:
    """Return ``value`` if it is a finite number within the bounds, else raise naming ``where``.

    Bools are not numbers here, and ``integer=True`` also rejects floats such as ``1.5``.
    """
    kind = "an integer" if integer else "a number"
    ok_type = isinstance(value, int) if integer else isinstance(value, int | float)
    if isinstance(value, bool) or not ok_type or not math.isfinite(value):  # type: ignore[arg-type]
        raise HybridNavError(f"{where}: must be {kind}, got {value!r}")
    number = float(value)  # type: ignore[arg-type]
    for ok, text, bound in (
        (gt is None or number > gt, ">", gt),
        (ge is None or number >= ge, ">=", ge),
        (le is None or number <= le, "<=", le),
    ):
        if not ok:
            raise HybridNavError(f"{where}: must be {text} {bound}, got {value!r}")
    return number


def reject_unknown_keys(
    params: Iterable[str], names: Sequence[str], where: str, what: str = "key"
) -> None:
    """Raise naming the first of ``params`` not among ``names`` (``where.key``) and its nearest."""
    for key in params:
        if key not in names:
            raise HybridNavError(f"{where}.{key}: unknown {what}{closest(key, list(names))}")
