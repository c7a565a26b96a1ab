"""Small result files (JSON, Markdown, CSV) that appear atomically."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from hybridnav.errors import HybridNavError


def new_file_mode() -> int:
    """The mode ``open()`` would give a new file (``mkstemp`` makes its files 0600)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


@contextmanager
def atomic_output(path: str | Path, what: str = "file") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success move it over ``path``.

    A failure (or an interrupt) removes the temporary file and leaves ``path`` as it was, so
    a reader sees the old file or the whole new one.  An ``OSError`` becomes one line naming
    ``path`` and ``what`` was being written.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        # the real suffix last: writers such as Pillow pick the format from it
        fd, tmp_name = tempfile.mkstemp(
            dir=path.parent, prefix=f".{path.stem}.tmp.", suffix=path.suffix
        )
        os.close(fd)
    except OSError as err:
        raise HybridNavError(f"{path}: cannot write the {what} ({err})") from err
    tmp = Path(tmp_name)
    try:
        yield tmp
        os.chmod(tmp, new_file_mode())
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise HybridNavError(f"{path}: cannot write the {what} ({err})") from err
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def read_json_object(path: str | Path) -> dict[str, Any]:
    """A JSON file holding an object; an unreadable one is one line naming the file."""
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise HybridNavError(f"{path}: not readable JSON ({err})") from err
    if not isinstance(doc, dict):
        raise HybridNavError(f"{path}: expected a JSON object")
    return doc


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to a temporary file beside ``path``, fsync it, then rename it into place.

    A crash leaves either the old file or the new one, never half of either.
    """
    with atomic_output(path) as tmp, open(tmp, "w", encoding="utf-8") as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
    return Path(path)
