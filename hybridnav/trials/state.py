"""A compiled trial's state: the map, the loop's state vector, the noise drawn ahead."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hybridnav.control.ekm import EkmModel
from hybridnav.signals import FloatArray
from hybridnav.sim.noise import NoiseRows
from hybridnav.trials.arena import Arena
from hybridnav.trials.assessment import ReachingMetrics
from hybridnav.trials.protocol import TrialStreams


@dataclass(slots=True, eq=False)
class TrialState:
    """Everything a training trial needs to continue: what a checkpoint stores.

    Attributes:
        model: the map so far.
        kernel_state: the compiled loop's state vector (pose, wheels, tick bookkeeping).
        steps_done: training steps so far.
        motor_rows: the simulator noise stream, as :meth:`NoiseRows.state` gives it.
        sense_rng, sense_pending: the sensing noise generator and the draws taken ahead
            of use; explore_rng, explore_pending: the same for exploration noise.
        curve: one :class:`ReachingMetrics` per test so far, with the step it ran at.
    """

    model: EkmModel
    kernel_state: FloatArray
    steps_done: int
    motor_rows: NoiseRows
    sense_rng: np.random.Generator
    sense_pending: FloatArray
    explore_rng: np.random.Generator
    explore_pending: FloatArray
    curve_steps: list[int] = field(default_factory=list)
    curve: list[ReachingMetrics] = field(default_factory=list)


def start_trial(model: EkmModel, arena: Arena, streams: TrialStreams) -> TrialState:
    """A trial at step 0 that trains ``model`` in place, the robot at the origin."""
    from hybridnav.trials import _kernel as kernel

    sim_rng, sense_rng = streams.generator("run").spawn(2)
    rows = NoiseRows(sim_rng, 2, arena.n_ir)
    rows.take()  # the backend's reset reads the IR sensors once
    state = np.zeros(kernel.N_STATE)
    state[kernel.S_UPDATES] = float(model.updates)
    return TrialState(
        model=model,
        kernel_state=state,
        steps_done=0,
        motor_rows=rows,
        sense_rng=sense_rng,
        sense_pending=np.empty((0, 2)),
        explore_rng=streams.generator("explore"),
        explore_pending=np.empty((0, 2)),
    )
