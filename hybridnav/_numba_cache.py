"""Keep numba's on-disk caches honest across edits of the functions a kernel compiles in."""

from __future__ import annotations

import hashlib
from pathlib import Path


def drop_stale_cache(module_file: str, sources: list[Path]) -> None:
    """Delete ``module_file``'s cached machine code when any of ``sources`` changed.

    numba keys a cached function on its own file only, so an edit to, say,
    ``robot/motors.py`` would otherwise keep running the old compiled ``motor_step`` inside
    a kernel that compiled it in.  ``sources`` should include ``module_file`` itself.
    """
    here = Path(module_file).resolve()
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in sources)).hexdigest()
    cache = here.parent / "__pycache__"
    stamp = cache / f"{here.stem}.sources.sha256"
    try:
        if stamp.is_file() and stamp.read_text() == digest:
            return
        for stale in cache.glob(f"{here.stem}.*.nb[ic]"):
            stale.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        stamp.write_text(digest)
    except OSError:
        pass  # a read-only install: numba caches elsewhere, and its sources never change


def needs_compiling(*dispatchers: object) -> bool:
    """Whether any of these ``njit(cache=True)`` functions has no machine code cached yet, so
    its first call compiles (seconds): worth a word before a progress bar that would sit at 0.

    Reads numba's cache index path, which numba keeps private; if that ever moves, the answer
    is False (no note), never an error.
    """
    for dispatcher in dispatchers:
        try:
            index = Path(dispatcher._cache._cache_file._index_path)  # type: ignore[attr-defined]
        except AttributeError:
            return False
        if not index.is_file():
            return True
    return False
