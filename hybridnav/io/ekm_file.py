"""EKM model files (``ekm.h5``): self-describing HDF5.

Model file, schema ``hybridnav.ekm`` v1 (documented in docs/file-formats.md):

- root attributes: ``schema``, ``schema_version``, the provenance (``config_yaml``,
  ``seed``, ``hybridnav_version``, ``git_commit``, ``created_utc``), ``mapping``,
  ``settings_json`` (every :class:`~hybridnav.control.ekm.EkmSettings` field),
  ``n_trials``, ``training_steps`` (steps each trial trained), ``protocol_json``;
- ``lattice`` ``(N, 2)``; per trial ``sensory_weights`` ``(R, N, 2)`` [rad, m],
  ``control_matrices`` ``(R, N, 2, 2)``, ``direct_outputs`` ``(R, N, 2)`` [m/s],
  ``updates`` ``(R,)``;
- ``curve/``: the test at every test step: ``steps`` ``(T,)``, ``epsilons_m`` ``(K,)``,
  ``mean_positioning_error_m`` and ``median_positioning_error_m`` and ``capped_fraction``
  ``(R, T)``, ``reach_probability`` and ``time_to_target_steps_per_m`` ``(R, T, K)``.

Reading checks every name, shape and value and raises one line naming the file and the
field; nothing in a file is ever executed (JSON and arrays only).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import h5py
import numpy as np

from hybridnav.control.ekm import EkmModel, EkmSettings
from hybridnav.errors import HybridNavError
from hybridnav.io.hdf5 import atomic_h5, open_checked, read_array, read_attr, read_dataset


class TestFigures(Protocol):
    """One test's indices, as the training curve stores them (a ``ReachingMetrics``)."""

    @property
    def mean_positioning_error_m(self) -> float: ...
    @property
    def median_positioning_error_m(self) -> float: ...
    @property
    def capped_fraction(self) -> float: ...
    @property
    def reach_probability(self) -> tuple[float, ...]: ...
    @property
    def time_to_target_steps_per_m(self) -> tuple[float, ...]: ...


SCHEMA = "hybridnav.ekm"
SCHEMA_VERSION = 1


@dataclass(frozen=True, slots=True, eq=False)
class Curve:
    """The training curve: test metrics per trial at every test step."""

    steps: np.ndarray
    epsilons_m: np.ndarray
    mean_positioning_error_m: np.ndarray
    median_positioning_error_m: np.ndarray
    capped_fraction: np.ndarray
    reach_probability: np.ndarray
    time_to_target_steps_per_m: np.ndarray

    @classmethod
    def of(
        cls,
        steps: list[int],
        epsilons_m: tuple[float, ...],
        per_trial: Sequence[Sequence[TestFigures]],
    ) -> Curve:
        """Stack each trial's list of metrics (one per step)."""

        def stack(name: str) -> np.ndarray:
            return np.array([[getattr(m, name) for m in trial] for trial in per_trial], dtype=float)

        return cls(
            steps=np.asarray(steps, dtype=np.int64),
            epsilons_m=np.asarray(epsilons_m, dtype=float),
            mean_positioning_error_m=stack("mean_positioning_error_m"),
            median_positioning_error_m=stack("median_positioning_error_m"),
            capped_fraction=stack("capped_fraction"),
            reach_probability=stack("reach_probability"),
            time_to_target_steps_per_m=stack("time_to_target_steps_per_m"),
        )


_CURVE_2D = ("mean_positioning_error_m", "median_positioning_error_m", "capped_fraction")
_CURVE_3D = ("reach_probability", "time_to_target_steps_per_m")


@dataclass(frozen=True, slots=True, eq=False)
class ModelFile:
    """A read model file."""

    path: Path
    settings: EkmSettings
    models: list[EkmModel]
    curve: Curve | None
    attrs: dict[str, Any]

    def trial_model(self, trial: int | None = None) -> EkmModel:
        """A copy of trial ``trial``'s map (:meth:`trial_index` says which for None)."""
        return self.models[self.trial_index(trial)].copy()

    def trial_index(self, trial: int | None = None) -> int:
        """``trial``, checked; None: the trial whose last test had the lowest E."""
        if trial is None:
            if self.curve is None or not len(self.curve.steps):
                return 0
            final = self.curve.mean_positioning_error_m[:, -1]
            return int(np.nanargmin(final)) if np.isfinite(final).any() else 0
        if (
            not isinstance(trial, int)
            or isinstance(trial, bool)
            or not 0 <= trial < len(self.models)
        ):
            raise HybridNavError(
                f"model_trial: {self.path} has trials 0..{len(self.models) - 1}, got {trial!r}"
            )
        return trial


def write_model(
    path: Path,
    models: list[EkmModel],
    provenance: dict[str, Any],
    training_steps: int,
    curve: Curve | None = None,
    protocol: dict[str, Any] | None = None,
) -> Path:
    """Write ``ekm.h5`` atomically (all trials' maps, share one settings and lattice)."""
    settings = models[0].settings
    with atomic_h5(path, SCHEMA, SCHEMA_VERSION, provenance) as f:
        f.attrs["mapping"] = settings.mapping
        f.attrs["settings_json"] = json.dumps(settings.as_dict())
        f.attrs["n_trials"] = len(models)
        f.attrs["training_steps"] = int(training_steps)
        f.attrs["protocol_json"] = json.dumps(protocol or {})
        f["lattice"] = models[0].lattice
        f["sensory_weights"] = np.stack([m.sensory_weights for m in models])
        f["sensory_weights"].attrs["units"] = "rad, m"
        f["control_matrices"] = np.stack([m.control_matrices for m in models])
        f["direct_outputs"] = np.stack([m.direct_outputs for m in models])
        f["direct_outputs"].attrs["units"] = "m/s"
        f["updates"] = np.array([m.updates for m in models], dtype=np.int64)
        if curve is not None:
            g = f.create_group("curve")
            for name in ("steps", "epsilons_m", *_CURVE_2D, *_CURVE_3D):
                g[name] = getattr(curve, name)
    return path


def read_model(path: str | Path) -> ModelFile:
    """Read and check a model file; every problem is one line naming the file and field."""
    path = Path(path)
    with open_checked(path, SCHEMA, SCHEMA_VERSION) as f:
        try:
            return _read_model(f, path)
        except (OSError, RuntimeError, KeyError, ValueError, TypeError) as err:
            # h5py raises OSError or RuntimeError from a damaged file's metadata
            raise HybridNavError(f"{path}: unreadable model file ({err})") from err


def _json_attr(f: h5py.File, name: str, path: Path) -> dict[str, Any]:
    raw = read_attr(f, name, path)
    try:
        value = json.loads(raw)
    except (TypeError, json.JSONDecodeError) as err:
        raise HybridNavError(f"{path}: attribute {name} is not JSON ({err})") from err
    if not isinstance(value, dict):
        raise HybridNavError(f"{path}: attribute {name} must hold a JSON object")
    return value


def _read_model(f: h5py.File, path: Path) -> ModelFile:
    settings = EkmSettings.from_mapping(
        _json_attr(f, "settings_json", path), f"{path}: settings_json"
    )
    mapping = read_attr(f, "mapping", path)
    if mapping != settings.mapping:
        raise HybridNavError(
            f"{path}: attribute mapping={mapping!r} disagrees with settings_json ({settings.mapping!r})"
        )
    n_trials = read_attr(f, "n_trials", path)
    if not isinstance(n_trials, int | np.integer) or n_trials < 1:
        raise HybridNavError(
            f"{path}: attribute n_trials must be a positive integer, got {n_trials!r}"
        )
    r, n = int(n_trials), settings.n_neurons
    lattice = read_array(f, "lattice", path, (n, 2)).astype(float)
    weights = read_array(f, "sensory_weights", path, (r, n, 2)).astype(float)
    matrices = read_array(f, "control_matrices", path, (r, n, 2, 2)).astype(float)
    outputs = read_array(f, "direct_outputs", path, (r, n, 2)).astype(float)
    updates = read_array(f, "updates", path, (r,))
    for name, array in (
        ("lattice", lattice),
        ("sensory_weights", weights),
        ("control_matrices", matrices),
        ("direct_outputs", outputs),
    ):
        if not np.isfinite(array).all():
            raise HybridNavError(f"{path}: dataset /{name} holds non-finite values")
    if (weights[..., 1] < 0).any() or (np.abs(weights[..., 0]) > math.pi + 1e-9).any():
        raise HybridNavError(
            f"{path}: dataset /sensory_weights: alpha must lie in [-pi, pi] and d >= 0"
        )
    models = [
        EkmModel(
            settings=settings,
            lattice=lattice.copy(),
            sensory_weights=np.ascontiguousarray(weights[i]),
            control_matrices=np.ascontiguousarray(matrices[i]),
            direct_outputs=np.ascontiguousarray(outputs[i]),
            updates=int(updates[i]),
        )
        for i in range(r)
    ]
    curve = None
    if "curve" in f:
        g = f["curve"]
        steps = read_dataset(g, "steps", path)
        eps = read_dataset(g, "epsilons_m", path)
        if steps.ndim != 1 or eps.ndim != 1:
            raise HybridNavError(f"{path}: dataset /curve/steps and /curve/epsilons_m must be 1-D")
        t, k = len(steps), len(eps)
        parts = {name: read_array(g, name, path, (r, t)) for name in _CURVE_2D}
        parts |= {name: read_array(g, name, path, (r, t, k)) for name in _CURVE_3D}
        curve = Curve(steps=steps.astype(np.int64), epsilons_m=eps.astype(float), **parts)
    attrs = {key: (v.decode() if isinstance(v, bytes) else v) for key, v in f.attrs.items()}
    return ModelFile(path=path, settings=settings, models=models, curve=curve, attrs=attrs)
