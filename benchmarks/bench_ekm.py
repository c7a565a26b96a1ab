"""EKM training speed: the §3.1 protocol's figures as JSON lines (one object per line).

* one 100,000-step training trial on one core (compiled loop, caches warm), indirect and
  direct mapping, without and with its 11 tests;
* the same training driven through the runtime (the Python reference), per step;
* ``ekm.first_calls.cold_cache`` / ``.warm_cache``: the first call of every compiled trial
  kernel (a 2-step trial, its test, both oracles' tests) in a fresh process, with an empty
  numba cache (the kernels compile) and with the cache as it is (they load); interpreter
  start-up and imports are off the clock;
* the whole protocol, 5 trials x 2 mappings x 100,000 steps with every test and the
  final evaluation against the oracles, on every core: ``whole_protocol.fresh_process_cold_cache``
  is the wall time of a new interpreter with an empty cache, start-up, imports and compiling
  included (what a first ``hnav train`` pays); ``whole_protocol_warm`` runs in this process.

    python benchmarks/bench_ekm.py [--steps 100000] [--skip-cold] [--out FILE]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

from common import REPORT, emit, parse_args

from hybridnav.control.ekm import EkmModel, EkmSettings
from hybridnav.robot.spec import RobotSpec
from hybridnav.trials.arena import Arena
from hybridnav.trials.assessment import evaluation_of
from hybridnav.trials.backend import train_in_runtime
from hybridnav.trials.compiled import CompiledKinematic, run_test, train_until
from hybridnav.trials.engine import TrialJob, run_trial, run_trials
from hybridnav.trials.protocol import ProtocolSettings, TrialStreams, training_targets
from hybridnav.trials.state import start_trial
from hybridnav.world.files import load_world, resolve_world


def arena() -> Arena:
    return Arena.of(RobotSpec(), load_world(resolve_world("open_field")), 8, "slide", 1024, 128)


def fresh(settings: EkmSettings, streams: TrialStreams) -> EkmModel:
    return EkmModel.initial(settings, streams.generator("init"))


def single_trial(mapping: str, steps: int) -> None:
    protocol = ProtocolSettings(n_trials=1, train_steps=steps)
    settings = EkmSettings() if mapping == "indirect" else DIRECT
    streams = TrialStreams.of(0, 0)
    trial = start_trial(fresh(settings, streams), arena(), streams)
    targets = training_targets(streams, protocol)
    train_until(trial, 10, targets, arena(), protocol)  # loads the compiled code
    run_test(trial.model, arena(), ProtocolSettings(test_targets=1), streams)
    trial = start_trial(fresh(settings, streams), arena(), streams)
    start = time.perf_counter()
    train_until(trial, steps, targets, arena(), protocol)
    emit(f"train_trial_{mapping}_{steps}_steps", time.perf_counter() - start, "s", cores=1)
    start = time.perf_counter()
    run_trial(TrialJob(CompiledKinematic(arena()), settings, protocol, seed=0, trial=0))
    emit(f"train_trial_{mapping}_{steps}_steps_with_tests", time.perf_counter() - start, "s")


def runtime_training(steps: int) -> None:
    """The same training through Runtime + KinematicBackend + EKMReacher (Python events)."""
    world = load_world(resolve_world("open_field"))
    protocol = ProtocolSettings(n_trials=1, train_steps=steps)
    streams = TrialStreams.of(0, 0)
    model = fresh(EkmSettings(), streams)
    start = time.perf_counter()
    train_in_runtime(model, RobotSpec(), world, protocol, streams, steps)
    per_step = (time.perf_counter() - start) / steps
    emit("runtime_training_per_step", per_step * 1e6, "us")
    emit("runtime_training_100k_steps_estimate", per_step * 100_000, "s")


DIRECT = EkmSettings(  # conf/reacher/ekm_direct.yaml
    mapping="direct",
    direction_band_rad=0.3,
    exploration_initial_mps=0.03,
    exploration_final_mps=0.03,
)


def whole_protocol(steps: int) -> float:
    """What ``hnav train`` does for both mappings, as one pool of 10 trial jobs."""
    protocol = ProtocolSettings(train_steps=steps)
    start = time.perf_counter()
    jobs = [
        TrialJob(CompiledKinematic(arena()), settings, protocol, 0, r, final_evaluation=True)
        for settings in (EkmSettings(), DIRECT)
        for r in range(protocol.n_trials)
    ]
    outcomes = run_trials(jobs, protocol.n_workers(), progress=False)
    for first in (0, protocol.n_trials):
        part = outcomes[first : first + protocol.n_trials]
        evaluation_of([o.final for o in part if o.final], [o.model for o in part])
    return time.perf_counter() - start


def in_fresh_process(code: str, cold: bool) -> tuple[float, str]:
    """Wall time of ``code`` in a new interpreter (an empty numba cache if ``cold``) and the
    last line it printed."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache) if cold else dict(os.environ)
        start = time.perf_counter()
        done = subprocess.run(
            [sys.executable, "-c", code], check=True, env=env, capture_output=True, text=True
        )
        return time.perf_counter() - start, (done.stdout.strip().splitlines() or [""])[-1]


FIRST_CALLS = """
from hybridnav.control.ekm import EkmSettings
from hybridnav.trials.arena import Arena
from hybridnav.trials.compiled import CompiledKinematic
from hybridnav.trials.engine import TrialJob, run_trial
from hybridnav.trials.protocol import ProtocolSettings
from hybridnav.robot.spec import RobotSpec
from hybridnav.world.files import load_world, resolve_world
import time
import hybridnav.trials._kernel  # numba, and the kernels' definitions (compiled when called)
arena = Arena.of(RobotSpec(), load_world(resolve_world("open_field")), 8, "slide", 1024, 128)
protocol = ProtocolSettings(n_trials=1, train_steps=2, test_targets=1, test_step_cap=1)
start = time.perf_counter()
run_trial(TrialJob(CompiledKinematic(arena), EkmSettings(), protocol, 0, 0, final_evaluation=True))
print(time.perf_counter() - start)
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--skip-cold", action="store_true", help="skip the cold-cache runs")
    args = parse_args(parser)
    for mapping in ("indirect", "direct"):
        single_trial(mapping, args.steps)
    runtime_training(3000)
    in_fresh_process(FIRST_CALLS, cold=False)  # fill the cache, if it is empty
    emit("ekm.first_calls.warm_cache", float(in_fresh_process(FIRST_CALLS, cold=False)[1]), "s")
    if not args.skip_cold:
        emit("ekm.first_calls.cold_cache", float(in_fresh_process(FIRST_CALLS, cold=True)[1]), "s")
        here = os.path.dirname(os.path.abspath(__file__))
        code = (
            f"import sys; sys.path.insert(0, {here!r}); import bench_ekm; "
            f"bench_ekm.whole_protocol({args.steps})"
        )
        wall, _ = in_fresh_process(code, cold=True)
        emit("whole_protocol.fresh_process_cold_cache", wall, "s", cores=os.cpu_count())
    emit("whole_protocol_warm", whole_protocol(args.steps), "s", cores=os.cpu_count())
    REPORT.close()


if __name__ == "__main__":
    main()
