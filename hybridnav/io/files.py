"""Result files that appear atomically, and the one way a failed write is reported.

Every result file of the package (JSON, Markdown, CSV, HDF5, figures, animations) is written
to a temporary file beside its final name, fsynced, then renamed over it
(:func:`atomic_output`).  A write that fails (a full disk, no permission, a folder that
vanished, a file too large) raises :class:`~hybridnav.errors.WriteError`: one line naming
the final file and the OS error, exit code 4.  The temporary file is removed, nothing is
published under the final name, and a file already there stays as it was.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from hybridnav.errors import HybridNavError, WriteError

TEMP_MARK = ".tmp."
"""Temporary files are named ``.<stem>.tmp.<random><suffix>`` beside their final name."""


def new_file_mode() -> int:
    """The mode ``open()`` would give a new file (``mkstemp`` makes its files 0600)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def os_reason(err: OSError, path: str | Path | None = None) -> str:
    """An OS error as the text of a one-line message: ``[Errno 28] No space left on device``.

    The names it carries are kept, except the final file's (the message names it already)
    and our temporary files' (a random name means nothing to the reader).  ``ENOENT`` for a
    folder that does not exist (or no longer does) says so.
    """
    if not err.strerror:
        return str(err) or type(err).__name__
    text = err.strerror if err.errno is None else f"[Errno {err.errno}] {err.strerror}"
    final = None if path is None else os.fspath(path)
    names = [
        os.fsdecode(name)
        for name in (err.filename, err.filename2)
        if name is not None and os.fsdecode(name) != final and not _is_temporary(os.fsdecode(name))
    ]
    if names:
        text += ": " + " -> ".join(repr(name) for name in names)
    if path is not None and isinstance(err, FileNotFoundError):
        parent = Path(path).parent
        if not parent.is_dir():
            text += f"; the folder {parent} does not exist"
    return text


def _is_temporary(name: str) -> bool:
    """Whether ``name`` is (or is inside) one of our temporary files or staging folders."""
    return any(part.startswith(".") and TEMP_MARK in part for part in Path(name).parts)


def write_error(path: str | Path, what: str, err: OSError) -> WriteError:
    """The :class:`~hybridnav.errors.WriteError` for ``err`` while writing ``what`` at ``path``."""
    return WriteError(f"{path}: cannot write the {what} ({os_reason(err, path)})")


def _discard(tmp: Path) -> None:
    # never let the clean-up hide the error (the folder may have vanished, or turned read-only)
    with contextlib.suppress(OSError):
        tmp.unlink(missing_ok=True)


def fsync_file(path: str | Path) -> None:
    """Flush a written file's data to the disk (where a full network disk may yet fail)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def atomic_output(path: str | Path, what: str = "file", *, parents: bool = True) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success fsync it and move it over ``path``.

    The temporary file is made before the block runs, so a folder that cannot be written
    fails before any work is done.  A failure (or an interrupt) removes the temporary file
    and leaves ``path`` as it was, so a reader sees the old file or the whole new one.  An
    ``OSError`` (in the block, the fsync or the rename; or one a writer's clean-up error
    hides) becomes a :class:`~hybridnav.errors.WriteError` naming ``path``, ``what`` was
    being written and the OS error.

    Args:
        path: the final file.
        what: what it is, for the message (``cannot write the <what>``).
        parents: make missing parent folders; with False, a missing folder (a run folder
            removed meanwhile) is an error.
    """
    path = Path(path)
    try:
        if parents:
            path.parent.mkdir(parents=True, exist_ok=True)
        # the real suffix last: writers such as Pillow pick the format from it
        fd, tmp_name = tempfile.mkstemp(
            dir=path.parent, prefix=f".{path.stem}{TEMP_MARK}", suffix=path.suffix
        )
        os.close(fd)
    except OSError as err:
        raise write_error(path, what, err) from err
    tmp = Path(tmp_name)
    try:
        yield tmp
        fsync_file(tmp)
        os.chmod(tmp, new_file_mode())
        os.replace(tmp, path)
    except OSError as err:
        _discard(tmp)
        raise write_error(path, what, err) from err
    except Exception as err:
        _discard(tmp)
        failed = None if isinstance(err, HybridNavError) else _os_error_behind(err)
        if failed is None:
            raise
        raise write_error(path, what, failed) from err
    except BaseException:
        _discard(tmp)
        raise


def _os_error_behind(err: BaseException) -> OSError | None:
    """The ``OSError`` that ``err`` was raised while handling, if any.

    A writer's clean-up can fail after the disk did and hide its error: matplotlib's PDF
    writer, closing its stream after a full disk, raises ``zlib.error`` (inconsistent stream
    state).  The write failed for the disk's reason, which is the one to report.
    """
    seen: set[int] = set()
    cause = err.__cause__ or err.__context__
    while cause is not None and id(cause) not in seen:
        if isinstance(cause, OSError):
            return cause
        seen.add(id(cause))
        cause = cause.__cause__ or cause.__context__
    return None


def write_all(tmp: Path, data: bytes | bytearray | memoryview) -> None:
    """Write ``data`` to ``tmp`` through plain Python I/O (a failure is an ``OSError``)."""
    with open(tmp, "wb") as handle:
        handle.write(data)


def atomic_write_bytes(
    path: str | Path,
    data: bytes | bytearray | memoryview,
    what: str = "file",
    *,
    parents: bool = True,
) -> Path:
    """Write ``data`` to ``path`` atomically (:func:`atomic_output`); returns ``path``."""
    with atomic_output(path, what, parents=parents) as tmp:
        write_all(tmp, data)
    return Path(path)


def atomic_copy(source: str | Path, path: str | Path, what: str = "file") -> Path:
    """Copy ``source`` to ``path`` atomically; returns ``path``.

    A source that cannot be read is a :class:`~hybridnav.errors.HybridNavError` naming it;
    a copy that cannot be written, a :class:`~hybridnav.errors.WriteError` naming ``path``.
    """
    try:
        data = Path(source).read_bytes()
    except OSError as err:
        raise HybridNavError(
            f"{source}: cannot read the {what} ({os_reason(err, source)})"
        ) from err
    return atomic_write_bytes(path, data, what)


def folder_error(path: str | Path, what: str, err: OSError) -> WriteError:
    """The :class:`~hybridnav.errors.WriteError` for ``err`` while making the folder ``path``."""
    return WriteError(f"{path}: cannot make the {what} ({os_reason(err, path)})")


def make_folder(path: str | Path, what: str = "folder") -> Path:
    """``mkdir -p path``; a failure is a :class:`~hybridnav.errors.WriteError` naming it."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise folder_error(path, what, err) from err
    return path


def read_json_object(path: str | Path) -> dict[str, Any]:
    """A JSON file holding an object; an unreadable one is one line naming the file."""
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise HybridNavError(f"{path}: not readable JSON ({err})") from err
    if not isinstance(doc, dict):
        raise HybridNavError(f"{path}: expected a JSON object")
    return doc


def atomic_write_text(
    path: str | Path, text: str, what: str = "file", *, parents: bool = True
) -> Path:
    """Write ``text`` (UTF-8) to a temporary file beside ``path``, fsync it, then rename it
    into place.

    A crash leaves either the old file or the new one, never half of either; a failed write
    is a :class:`~hybridnav.errors.WriteError` (see :func:`atomic_output`).
    """
    return atomic_write_bytes(path, text.encode("utf-8"), what, parents=parents)
