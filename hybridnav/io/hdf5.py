"""HDF5 result files: atomic writes, schema checks, chunked appends.

Every file's root carries ``schema``, ``schema_version`` and the provenance attributes
(:func:`hybridnav.io.provenance.provenance`).  A file appears all at once: it is written
under a temporary name in the same folder, flushed, fsynced and renamed into place, so a
crash never leaves a half-written result nor damages one already there.  Files use h5py's
default format (readable by HDF5 1.10 and later).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from hybridnav.errors import HybridNavError


@contextmanager
def atomic_h5(
    path: str | Path, schema: str, schema_version: int, provenance: Mapping[str, Any]
) -> Iterator[h5py.File]:
    """Yield a new HDF5 file stamped with its schema and provenance; publish it on success.

    On any exception the temporary file is deleted and ``path`` is left as it was.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as err:
        raise HybridNavError(f"{path}: cannot write ({err})") from err
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        with h5py.File(tmp, "w") as f:
            f.attrs["schema"] = schema
            f.attrs["schema_version"] = int(schema_version)
            for key, value in provenance.items():
                f.attrs[key] = value
            yield f
            f.flush()
        with open(tmp, "rb") as handle:
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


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
