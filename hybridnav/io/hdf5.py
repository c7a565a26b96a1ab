"""HDF5 result files: atomic writes, schema checks, chunked appends.

Every file's root carries ``schema``, ``schema_version`` and the provenance attributes
(:func:`hybridnav.io.provenance.provenance`).  A file appears all at once: HDF5 builds it in
memory, and its bytes are written under a temporary name in the same folder, fsynced and
renamed into place (:func:`hybridnav.io.files.atomic_output`), so a crash never leaves a
half-written result nor damages one already there.  The HDF5 library never writes to the
disk itself: a disk that fails it (full, read-only, a folder removed) is an ``OSError`` in
Python, reported as one :class:`~hybridnav.errors.WriteError` line, where HDF5's own failed
writes left its caches broken (tracebacks from every object freed, then a crash at exit).
Files use h5py's default format (readable by HDF5 1.10 and later); the bytes are those HDF5
would have written to the disk.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from hybridnav.errors import HybridNavError
from hybridnav.io.files import atomic_output, write_all

_WHAT = {
    "hybridnav.trajectory": "trajectory",
    "hybridnav.ekm": "model",
    "hybridnav.ekm_checkpoint": "checkpoint",
}


@contextmanager
def atomic_h5(
    path: str | Path,
    schema: str,
    schema_version: int,
    provenance: Mapping[str, Any],
    what: str | None = None,
) -> Iterator[h5py.File]:
    """Yield a new HDF5 file stamped with its schema and provenance; publish it on success.

    The file lives in memory until the block ends; then its image is written atomically to
    ``path``, whose folder must exist (a run folder removed meanwhile is an error, not
    silently made again).  The temporary file is made first, so an unwritable folder fails
    before the block runs.  On any exception nothing is published and ``path`` is left as it
    was; a failed write is a :class:`~hybridnav.errors.WriteError` naming ``path`` and
    ``what`` it is (by default from the schema: trajectory, model, checkpoint).
    """
    path = Path(path)
    with atomic_output(path, what or _WHAT.get(schema, "HDF5 file"), parents=False) as tmp:
        # the temporary file's name only names the in-memory file (unique, as HDF5 needs)
        f = h5py.File(tmp, "w", driver="core", backing_store=False)
        try:
            f.attrs["schema"] = schema
            f.attrs["schema_version"] = int(schema_version)
            for key, value in provenance.items():
                f.attrs[key] = value
            yield f
            f.flush()
            image = f.id.get_file_image()
        finally:
            f.close()
        write_all(tmp, image)


@contextmanager
def open_checked(path: str | Path, schema: str, max_version: int) -> Iterator[h5py.File]:
    """Open a result file for reading, checking that it is ``schema`` at a version we read."""
    path = Path(path)
    if not path.is_file():
        raise HybridNavError(f"{path}: no such file")
    try:
        f = h5py.File(path, "r")
    except OSError as err:
        raise HybridNavError(f"{path}: not a readable HDF5 file ({err})") from err
    with f:
        try:
            found = _text(f.attrs.get("schema", ""))
            version = f.attrs.get("schema_version")
        except (OSError, RuntimeError, KeyError) as err:
            raise HybridNavError(f"{path}: damaged HDF5 file ({err})") from err
        if found != schema:
            raise HybridNavError(f"{path}: schema: expected {schema}, got {found or 'none'}")
        if not isinstance(version, int | np.integer):
            raise HybridNavError(f"{path}: schema_version: missing or not an integer")
        if int(version) > max_version:
            raise HybridNavError(
                f"{path}: schema {schema} v{int(version)} is newer than this hybridnav reads "
                f"(v{max_version})"
            )
        yield f


def _text(value: Any) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def create_appendable(
    group: h5py.Group, name: str, width: tuple[int, ...], dtype: Any, units: str = ""
) -> h5py.Dataset:
    """A resizable dataset of rows of shape ``width``, chunked for block appends."""
    dataset = group.create_dataset(
        name, shape=(0, *width), maxshape=(None, *width), chunks=(4096, *width), dtype=dtype
    )
    if units:
        dataset.attrs["units"] = units
    return dataset


def append_rows(dataset: h5py.Dataset, rows: np.ndarray) -> None:
    """Append a block of rows to a dataset made by :func:`create_appendable`."""
    n = dataset.shape[0]
    dataset.resize(n + len(rows), axis=0)
    dataset[n:] = rows


def read_attr(f: h5py.File | h5py.Group, name: str, path: Path | str) -> Any:
    """An attribute, or a one-line error naming the file and attribute."""
    if name not in f.attrs:
        raise HybridNavError(f"{path}: attribute {name} is missing")
    value = f.attrs[name]
    return _text(value) if isinstance(value, bytes | str) else value


def read_dataset(f: h5py.File | h5py.Group, name: str, path: Path | str) -> np.ndarray:
    """A whole dataset, or a one-line error naming the file and dataset."""
    if name not in f:
        raise HybridNavError(f"{path}: dataset {f.name.rstrip('/')}/{name} is missing")
    return np.asarray(f[name][()])


def read_array(
    f: h5py.File | h5py.Group, name: str, path: Path | str, shape: tuple[int, ...]
) -> np.ndarray:
    """A numeric dataset of exactly ``shape``, or a one-line error naming the file and dataset."""
    array = read_dataset(f, name, path)
    where = f"{f.name.rstrip('/')}/{name}"
    if array.shape != shape:
        raise HybridNavError(f"{path}: dataset {where} has shape {array.shape}, expected {shape}")
    if not np.issubdtype(array.dtype, np.number):
        raise HybridNavError(f"{path}: dataset {where} is not numeric ({array.dtype})")
    return array
