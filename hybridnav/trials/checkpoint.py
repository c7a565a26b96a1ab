"""Training checkpoints: a compiled trial's whole state, kept after every test, continued bit
for bit (``hnav train resume=RUN_DIR``).  Schema ``hybridnav.ekm_checkpoint``."""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from hybridnav.control.ekm import EkmModel, EkmSettings
from hybridnav.errors import HybridNavError
from hybridnav.io.hdf5 import atomic_h5, open_checked, read_array, read_attr, read_dataset
from hybridnav.trials.arena import Arena
from hybridnav.trials.assessment import ReachingMetrics
from hybridnav.trials.protocol import TrialStreams
from hybridnav.trials.state import TrialState, start_trial

CHECKPOINT_SCHEMA = "hybridnav.ekm_checkpoint"
CHECKPOINT_VERSION = 1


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
    with _readable(path):
        return _read_checkpoint(path, fingerprint, settings, arena, streams)


@contextmanager
def _readable(path: Path) -> Iterator[None]:
    """A damaged checkpoint's error as one line naming the file."""
    try:
        yield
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
    with open_checked(path, CHECKPOINT_SCHEMA, CHECKPOINT_VERSION) as f:
        found = read_attr(f, "fingerprint", path)
        if found != fingerprint:
            raise HybridNavError(
                f"{path}: fingerprint: this checkpoint is from another configuration or seed"
            )
        state = start_trial(EkmModel.initial(settings, streams.generator("init")), arena, streams)
        n = settings.n_neurons
        m = state.model
        m.sensory_weights[:] = read_array(f, "sensory_weights", path, (n, 2))
        m.control_matrices[:] = read_array(f, "control_matrices", path, (n, 2, 2))
        m.direct_outputs[:] = read_array(f, "direct_outputs", path, (n, 2))
        m.updates = int(read_attr(f, "updates", path))
        state.kernel_state[:] = read_array(f, "kernel_state", path, state.kernel_state.shape)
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


def checkpoint_origin(path: str | Path) -> tuple[str, int]:
    """A checkpoint's fingerprint (the settings it was trained with) and its step, read cheaply
    so a resume is checked before any work."""
    path = Path(path)
    with _readable(path), open_checked(path, CHECKPOINT_SCHEMA, CHECKPOINT_VERSION) as f:
        return str(read_attr(f, "fingerprint", path)), int(read_attr(f, "steps_done", path))
