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


class HybridNavError(Exception):
    """Bad input from the user: a message that names the file and field at fault."""


def closest(name: str, choices: Iterable[str]) -> str:
    """Return ``" (did you mean 'x'?)"`` for the nearest choice, or ``""`` if none is near."""
    match = difflib.get_close_matches(name, list(choices), n=1, cutoff=0.5)
    return f" (did you mean '{match[0]}'?)" if match else ""


@contextmanager
def user_errors() -> Iterator[None]:
    """Print a :class:`HybridNavError` as one line on stderr and exit with code 2."""
    try:
        yield
    except HybridNavError as err:
        message = " ".join(str(err).split())
        print(f"hnav: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_USER_ERROR) from None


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
