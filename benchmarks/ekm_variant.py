"""Quick §3.1 experiment: python exp.py NAME '{"ekm":..}' '{"protocol":..}' [trials] [steps]"""
import contextlib, io, json, math, sys, time
from dataclasses import replace
import numpy as np
from hybridnav.control.ekm import EkmSettings
from hybridnav.robot.spec import RobotSpec
from hybridnav.trials.arena import Arena
from hybridnav.trials.assessment import ReachingMetrics
from hybridnav.trials.compiled import CompiledKinematic
from hybridnav.trials.engine import TrialJob, run_trials, _evaluate_trial
from hybridnav.trials.protocol import ProtocolSettings
from hybridnav.workers import parallel_map
from hybridnav.world.files import load_world, resolve_world

SEED = int(__import__("os").environ.get("SEED", "0"))

def main():
    name = sys.argv[1]
    ekm = json.loads(sys.argv[2]) if len(sys.argv) > 2 else {}
    proto = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
    trials = int(sys.argv[4]) if len(sys.argv) > 4 else 2
    steps = int(sys.argv[5]) if len(sys.argv) > 5 else 100000
    settings = replace(EkmSettings(), **ekm)
    rules = replace(ProtocolSettings(train_steps=steps, n_trials=trials), **proto)
    arena = Arena.of(RobotSpec(), load_world(resolve_world("open_field")), 8, "slide", 1024, 128)
    t0 = time.perf_counter()
    testbed = CompiledKinematic(arena)
    jobs = [TrialJob(testbed, settings, rules, SEED, r) for r in range(rules.n_trials)]
    with contextlib.redirect_stdout(io.StringIO()):
        outcomes = run_trials(jobs, rules.n_workers())
        models = [o.model for o in outcomes]
        done = parallel_map(_evaluate_trial, [(testbed, m, rules, SEED, r) for r, m in enumerate(models)], rules.n_workers())
    eps = rules.epsilons_m; k5, k25 = eps.index(0.005), eps.index(0.025)
    def metr(rs):
        return ReachingMetrics.of(rs)
    ekm_o = [d[0] for d in done]; orc = [d[1] for d in done]
    m, o = metr(ekm_o), metr(orc)
    def legT(rs, lo, hi):
        first = np.concatenate([r.first_steps[:, k25] for r in rs]); legs = np.concatenate([r.legs_m for r in rs])
        sel = (legs >= lo) & (legs < hi) & np.isfinite(first)
        return float(np.mean(first[sel] / legs[sel])) if sel.any() else math.nan
    w = np.concatenate([mm.sensory_weights for mm in models])
    a, d = w[:, 0], w[:, 1]
    n_models = len(models)
    back = int(np.sum((np.abs(a) >= 2.9) & (d >= 0.05))) / n_models
    sectors = np.histogram(a, bins=np.linspace(-math.pi, math.pi, 9))[0] / n_models
    out = dict(
        name=name, E_mm=round(1000*m.mean_positioning_error_m, 3), medE=round(1000*m.median_positioning_error_m, 3),
        P5=round(m.reach_probability[k5], 3), T25=round(m.time_to_target_steps_per_m[k25], 3),
        oT25=round(o.time_to_target_steps_per_m[k25], 3),
        ratio=round(m.time_to_target_steps_per_m[k25]/o.time_to_target_steps_per_m[k25], 3),
        capped=round(m.capped_fraction, 3),
        T_short=round(legT(ekm_o, .1, .2), 2), oT_short=round(legT(orc, .1, .2), 2),
        T_long=round(legT(ekm_o, .4, .5), 2), oT_long=round(legT(orc, .4, .5), 2),
        back=back, maxd=round(float(max(mm.sensory_weights[:,1].max() for mm in models)), 3),
        sectors=[round(float(s), 1) for s in sectors],
        perE=[round(1000*metr([r]).mean_positioning_error_m, 2) for r in ekm_o],
        wall=round(time.perf_counter()-t0, 1))
    print(json.dumps(out))
    if len(sys.argv) > 6:
        np.save(sys.argv[6], np.stack([mm.sensory_weights for mm in models]))


if __name__ == "__main__":
    main()
