"""EKM model files (``ekm.h5``) and training checkpoints: self-describing HDF5.

Model file, schema ``hybridnav.ekm`` v1 (documented in the README, "Model file"):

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
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import h5py
import numpy as np

from hybridnav.control.ekm import EkmModel, EkmSettings
from hybridnav.errors import HybridNavError
from hybridnav.io.hdf5 import atomic_h5, open_checked, read_attr, read_dataset

if TYPE_CHECKING:
    from hybridnav.trials.assessment import ReachingMetrics
    from hybridnav.trials.compiled import TrialState
    from hybridnav.trials.protocol import Arena, TrialStreams

SCHEMA = "hybridnav.ekm"
SCHEMA_VERSION = 1
CHECKPOINT_SCHEMA = "hybridnav.ekm_checkpoint"
CHECKPOINT_VERSION = 1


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
        cls, steps: list[int], epsilons_m: tuple[float, ...], per_trial: list[list[ReachingMetrics]]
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
        """Trial ``trial``'s map; None: the trial whose last test had the lowest E."""
        if trial is None:
            if self.curve is None or not len(self.curve.steps):
                return self.models[0].copy()
            final = self.curve.mean_positioning_error_m[:, -1]
            trial = int(np.nanargmin(final)) if np.isfinite(final).any() else 0
        if (
            not isinstance(trial, int)
            or isinstance(trial, bool)
            or not 0 <= trial < len(self.models)
        ):
            raise HybridNavError(
                f"reacher.trial: {self.path} has trials 0..{len(self.models) - 1}, got {trial!r}"
            )
        return self.models[trial].copy()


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


def _checked(f: h5py.Group, name: str, path: Path, shape: tuple[int, ...]) -> np.ndarray:
    array = read_dataset(f, name, path)
    where = f"{f.name.rstrip('/')}/{name}"
    if array.shape != shape:
        raise HybridNavError(f"{path}: dataset {where} has shape {array.shape}, expected {shape}")
    if not np.issubdtype(array.dtype, np.number):
        raise HybridNavError(f"{path}: dataset {where} is not numeric ({array.dtype})")
    return array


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
    lattice = _checked(f, "lattice", path, (n, 2)).astype(float)
    weights = _checked(f, "sensory_weights", path, (r, n, 2)).astype(float)
    matrices = _checked(f, "control_matrices", path, (r, n, 2, 2)).astype(float)
    outputs = _checked(f, "direct_outputs", path, (r, n, 2)).astype(float)
    updates = _checked(f, "updates", path, (r,))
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
        parts = {name: _checked(g, name, path, (r, t)) for name in _CURVE_2D}
        parts |= {name: _checked(g, name, path, (r, t, k)) for name in _CURVE_3D}
        curve = Curve(steps=steps.astype(np.int64), epsilons_m=eps.astype(float), **parts)
    attrs = {key: (v.decode() if isinstance(v, bytes) else v) for key, v in f.attrs.items()}
    return ModelFile(path=path, settings=settings, models=models, curve=curve, attrs=attrs)


# -- training checkpoints ---------------------------------------------------------------------


def write_checkpoint(path: str | Path, state: TrialState, fingerprint: str) -> None:
    """Everything to continue a training trial bit for bit, written atomically."""
    meta, normal, uniform = state.motor_rows.state()
    m = state.model
    with atomic_h5(Path(path), CHECKPOINT_SCHEMA, CHECKPOINT_VERSION, {}) as f:
        f.attrs["fingerprint"] = fingerprint
        f.attrs["steps_done"] = int(state.steps_done)
        f.attrs["updates"] = int(m.updates)
        f.attrs["motor_rows_json"] = json.dumps(meta)
        f.attrs["sense_rng_json"] = json.dumps(state.sense_rng.bit_generator.state)
        f.attrs["explore_rng_json"] = json.dumps(state.explore_rng.bit_generator.state)
        f["explore_pending"] = state.explore_pending
        f["sensory_weights"] = m.sensory_weights
        f["control_matrices"] = m.control_matrices
        f["direct_outputs"] = m.direct_outputs
        f["kernel_state"] = state.kernel_state
        f["motor_normal"] = normal
        f["motor_uniform"] = uniform
        f["sense_pending"] = state.sense_pending
        f["curve_steps"] = np.asarray(state.curve_steps, dtype=np.int64)
        k = len(state.curve[0].reach_probability) if state.curve else 0
        f["curve_scalars"] = np.array(
            [
                [c.mean_positioning_error_m, c.median_positioning_error_m, c.capped_fraction]
                for c in state.curve
            ],
            dtype=float,
        ).reshape(len(state.curve), 3)
        f["curve_reach"] = np.array(
            [c.reach_probability for c in state.curve], dtype=float
        ).reshape(len(state.curve), k)
        f["curve_time"] = np.array(
            [c.time_to_target_steps_per_m for c in state.curve], dtype=float
        ).reshape(len(state.curve), k)


def read_checkpoint(
    path: str | Path,
    fingerprint: str,
    settings: EkmSettings,
    arena: Arena,
    streams: TrialStreams,
) -> TrialState:
    """A trial state from :func:`write_checkpoint`; refuses one from another configuration."""
    path = Path(path)
    try:
        return _read_checkpoint(path, fingerprint, settings, arena, streams)
    except (OSError, RuntimeError, KeyError, ValueError, TypeError) as err:
        # ValueError includes a garbled JSON attribute (json.JSONDecodeError)
        raise HybridNavError(f"{path}: unreadable checkpoint ({err})") from err


def _read_checkpoint(
    path: Path,
    fingerprint: str,
    settings: EkmSettings,
    arena: Arena,
    streams: TrialStreams,
) -> TrialState:
    from hybridnav.trials.assessment import ReachingMetrics
    from hybridnav.trials.compiled import start_trial

    with open_checked(path, CHECKPOINT_SCHEMA, CHECKPOINT_VERSION) as f:
        found = read_attr(f, "fingerprint", path)
        if found != fingerprint:
            raise HybridNavError(
                f"{path}: fingerprint: this checkpoint is from another configuration or seed"
            )
        state = start_trial(settings, arena, streams)
        n = settings.n_neurons
        m = state.model
        m.sensory_weights[:] = _checked(f, "sensory_weights", path, (n, 2))
        m.control_matrices[:] = _checked(f, "control_matrices", path, (n, 2, 2))
        m.direct_outputs[:] = _checked(f, "direct_outputs", path, (n, 2))
        m.updates = int(read_attr(f, "updates", path))
        state.kernel_state[:] = _checked(f, "kernel_state", path, state.kernel_state.shape)
        state.steps_done = int(read_attr(f, "steps_done", path))
        meta = json.loads(read_attr(f, "motor_rows_json", path))
        state.motor_rows.restore(
            meta, read_dataset(f, "motor_normal", path), read_dataset(f, "motor_uniform", path)
        )
        state.sense_rng.bit_generator.state = json.loads(read_attr(f, "sense_rng_json", path))
        state.sense_pending = read_dataset(f, "sense_pending", path).reshape(-1, 2)
        state.explore_rng.bit_generator.state = json.loads(read_attr(f, "explore_rng_json", path))
        state.explore_pending = read_dataset(f, "explore_pending", path).reshape(-1, 2)
        steps = read_dataset(f, "curve_steps", path)
        scalars = read_dataset(f, "curve_scalars", path).reshape(-1, 3)
        reach = read_dataset(f, "curve_reach", path)
        times = read_dataset(f, "curve_time", path)
        state.curve_steps = [int(s) for s in steps]
        state.curve = [
            ReachingMetrics(
                mean_positioning_error_m=float(scalars[i, 0]),
                median_positioning_error_m=float(scalars[i, 1]),
                reach_probability=tuple(float(x) for x in reach[i]),
                time_to_target_steps_per_m=tuple(float(x) for x in times[i]),
                capped_fraction=float(scalars[i, 2]),
            )
            for i in range(len(steps))
        ]
    return state
