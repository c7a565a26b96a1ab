"""Named models: ``hnav train name=NAME`` keeps a trained map under a short name.

A named model is a folder ``<models_dir>/<NAME>/`` holding the run's ``ekm.h5`` and its
``metrics.json``.  ``models_dir`` is ``paths.models_dir`` (default ``models/`` in the working
folder, or ``$HNAV_MODELS_DIR``).  Wherever a model is asked for (``model=``,
``init_model=``), a value that is an existing path is that path, and a
bare name is looked up there.  Reading a model reads HDF5 arrays and JSON text only; nothing
stored in a file is ever executed.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from hybridnav.errors import HybridNavError, WriteError, closest
from hybridnav.io.files import TEMP_MARK, fsync_file, os_reason
from hybridnav.io.metrics import TrainingMetrics

MODEL_FILE = "ekm.h5"
METRICS_FILE = "metrics.json"
NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$")


MODELS_DIR_VARIABLE = "HNAV_MODELS_DIR"
"""The environment variable that moves the named models' folder (else ``./models``)."""


def default_models_dir() -> Path:
    """``$HNAV_MODELS_DIR``, else ``models`` in the working folder (``paths.models_dir``'s default)."""
    return Path(os.environ.get(MODELS_DIR_VARIABLE) or "models")


def check_name(name: object, where: str = "name") -> str:
    """A model name: letters, digits, ``.``, ``_`` and ``-``, not a path."""
    if not isinstance(name, str) or not NAME_PATTERN.match(name) or name.endswith(".h5"):
        raise HybridNavError(
            f"{where}: a model name is letters, digits, '.', '_' and '-' (at most 64, no "
            f"'/', not ending in .h5), got {name!r}"
        )
    return name


def _is_name(ref: str) -> bool:
    return bool(NAME_PATTERN.match(ref)) and not ref.endswith(".h5")


def model_names(models_dir: Path) -> list[str]:
    """The names of the models kept in ``models_dir``."""
    if not models_dir.is_dir():
        return []
    return sorted(p.name for p in models_dir.iterdir() if (p / MODEL_FILE).is_file())


def resolve_model(ref: object, models_dir: Path, where: str = "model") -> Path:
    """The ``ekm.h5`` that ``ref`` (a path, a run folder or a model name) refers to."""
    text = str(ref)
    path = Path(text).expanduser()
    if path.is_file():
        return path
    if path.is_dir() and (path / MODEL_FILE).is_file():
        return path / MODEL_FILE
    if _is_name(text) and (models_dir / text / MODEL_FILE).is_file():
        return models_dir / text / MODEL_FILE
    if not _is_name(text):
        raise HybridNavError(f"{where}: {text}: no such file")
    names = model_names(models_dir)
    known = f"the models there: {', '.join(names)}" if names else "there are none yet"
    raise HybridNavError(
        f"{where}: no file {text} and no model named {text!r} in {models_dir.resolve()}/"
        f"{closest(text, names)} ({known}; hnav train name={text} makes one; "
        f"{MODELS_DIR_VARIABLE}=DIR or paths.models_dir=DIR looks elsewhere)"
    )


def check_name_free(name: str, models_dir: Path) -> None:
    """Refuse a name already taken, before any training time is spent on it."""
    if (models_dir / name).exists():
        raise HybridNavError(
            f"name: {models_dir / name} already exists; choose another name, or delete that "
            "folder to replace the model"
        )


def keep_model(run_dir: Path, name: str, models_dir: Path) -> Path:
    """Copy a run's ``ekm.h5`` and ``metrics.json`` to ``models_dir/name``; returns the model.

    The folder appears whole or not at all (a temporary folder, its files fsynced, then one
    rename), and an existing model of that name is never replaced.  A failed copy (a full
    disk, no permission) is a :class:`~hybridnav.errors.WriteError` naming the model's folder.
    """
    check_name(name)
    check_name_free(name, models_dir)
    target = models_dir / name
    try:
        models_dir.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{name}{TEMP_MARK}", dir=models_dir))
        try:
            for file in (MODEL_FILE, METRICS_FILE):
                if (run_dir / file).is_file():
                    shutil.copy2(run_dir / file, staging / file)
            (staging / "source.txt").write_text(f"{run_dir.resolve()}\n")
            for written in staging.iterdir():
                fsync_file(written)
            os.rename(staging, target)  # fails if the name appeared meanwhile
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
    except OSError as err:
        raise WriteError(
            f"name: cannot keep the model as {target} ({os_reason(err, target)})"
        ) from err
    return target / MODEL_FILE


@dataclass(frozen=True, slots=True)
class ModelEntry:
    """One kept model, as ``hnav models`` lists it."""

    name: str
    path: Path
    mapping: str
    n_trials: int
    training_steps: int
    seed: int | None
    git_commit: str
    created_utc: str
    metrics: TrainingMetrics | None
    """Its ``metrics.json`` (E, P, T, the backend), if it has one."""


def describe_model(name: str, path: Path) -> ModelEntry:
    """A model's key figures and provenance (HDF5 attributes and JSON only)."""
    from hybridnav.io.ekm_file import read_model

    model = read_model(path)
    attrs = model.attrs
    metrics_path = path.parent / METRICS_FILE
    metrics = TrainingMetrics.read(metrics_path) if metrics_path.is_file() else None
    seed = attrs.get("seed")
    return ModelEntry(
        name=name,
        path=path,
        mapping=model.settings.mapping,
        n_trials=len(model.models),
        training_steps=int(attrs.get("training_steps", 0)),
        seed=None if seed is None else int(seed),
        git_commit=str(attrs.get("git_commit", "unknown")),
        created_utc=str(attrs.get("created_utc", "")),
        metrics=metrics,
    )


def list_models(models_dir: Path) -> list[ModelEntry]:
    """Every model kept in ``models_dir``, by name."""
    return [describe_model(n, models_dir / n / MODEL_FILE) for n in model_names(models_dir)]
