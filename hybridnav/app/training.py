"""``hnav train`` and ``hnav eval``: the §3.1 protocol from a config to its files.

``train(cfg)`` runs the trials (in parallel), checkpointing each after every test, and
writes ``ekm.h5`` (every trial's map and training curve) and ``metrics.json`` (the final
test of every trial next to the oracles on the same targets).  ``evaluate_model(cfg)``
writes ``metrics.json`` for a saved model.
"""

from __future__ import annotations

import hashlib
import math
import shutil
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import yaml
from omegaconf import DictConfig, OmegaConf

from hybridnav.app.build import (
    as_run,
    build_robot,
    build_settings,
    build_slot,
    build_world,
    check_model_trial,
    model_file,
    model_path,
)
from hybridnav.app.config import check_seed, models_dir, node, output_dir, resolved_yaml
from hybridnav.control.ekm import EkmModel, EkmSettings
from hybridnav.errors import HybridNavError
from hybridnav.io.files import atomic_copy, make_folder
from hybridnav.io.metrics import ReachingFigures, TrainingMetrics, TrialFigures, epsilon_key
from hybridnav.io.models import check_name, check_name_free, keep_model
from hybridnav.progress import progress_display
from hybridnav.robot.spec import RobotSpec
from hybridnav.trials.arena import Arena
from hybridnav.trials.assessment import Evaluation, ReachingMetrics, evaluation_of
from hybridnav.trials.backend import OnBackend, refuse_resume
from hybridnav.trials.checkpoint import checkpoint_origin
from hybridnav.trials.compiled import CompiledKinematic
from hybridnav.trials.engine import Testbed, TrialJob, TrialOutcome, evaluate, run_trials
from hybridnav.trials.protocol import ProtocolSettings
from hybridnav.world.model import World

_NOT_SETTINGS = ("name", "init_seed")
UNTRAINED_WANDER_M = 15.0
"""How far from the origin an untrained map drove in 20,000 steps (13 m, kinematic, 5 trials)."""


def build_protocol(cfg: DictConfig) -> ProtocolSettings:
    """The §3.1 rules from ``cfg.protocol``."""
    return ProtocolSettings.from_mapping(node(cfg, "protocol"))


def build_ekm_settings(cfg: DictConfig) -> EkmSettings:
    """The EKM hyperparameters from ``cfg.reacher`` (which must be ``ekm``)."""
    params = node(cfg, "reacher")
    if params.get("name") != "ekm":
        raise HybridNavError(
            f"reacher.name: the §3.1 protocol trains the ekm reacher, got {params.get('name')!r}"
        )
    return EkmSettings.from_mapping({k: v for k, v in params.items() if k not in _NOT_SETTINGS})


def _arena_of(cfg: DictConfig, robot: RobotSpec, world: World) -> Arena:
    """Robot and training world packed for the compiled loops (the kinematic model).

    On another backend the arena still serves: the stop rule's rest point and the oracles
    predict with the kinematic model, at that backend's substep.
    """
    backend = build_slot(cfg, "sim")  # validated, with its defaults filled in
    try:
        settings = build_settings(cfg)
        return Arena.of(
            robot,
            world,
            backend.substep_ms,
            getattr(backend, "contact", "slide"),
            settings.reach_period_ms,
            settings.avoid_period_ms,
        )
    finally:
        backend.close()


def build_testbed(cfg: DictConfig) -> Testbed:
    """Where the §3.1 trials run: the compiled loops on the kinematic backend (bit for bit its
    model, and a hundred times faster), else the configured backend's own calls."""
    robot, world = build_robot(cfg), build_world(cfg)
    arena = _arena_of(cfg, robot, world)
    sim = node(cfg, "sim")
    if sim.get("name") == "kinematic":
        return CompiledKinematic(arena)
    return OnBackend(sim, robot, world, arena)


def _fingerprint(cfg: DictConfig) -> str:
    """What a checkpoint must match: everything that shapes training, not where it goes.

    The resolved settings as YAML (not a hash of them), so a refused resume can name what
    differs.
    """
    shaping = ("sim", "robot", "runtime", "reacher", "protocol", "world", "seed", "model_trial")
    keep = {k: cfg[k] for k in shaping}
    text = OmegaConf.to_yaml(
        OmegaConf.create(OmegaConf.to_container(DictConfig(keep), resolve=True))
    )
    text = "\n".join(line for line in text.splitlines() if not line.strip().startswith("workers:"))
    init = cfg.get("init_model")
    if init:
        digest = hashlib.sha256(model_path(cfg, "init_model").read_bytes()).hexdigest()
        text += f"\ninit_model_sha256: {digest}"
    return text


def _differing_keys(found: str, wanted: str) -> str:
    """The dotted keys whose values differ between two fingerprints, with both values."""

    def flat(text: str) -> dict[str, object]:
        try:
            tree = yaml.safe_load(text)
        except yaml.YAMLError:
            tree = None
        if not isinstance(tree, dict):
            return {"(settings)": "recorded by an older hybridnav"}
        out: dict[str, object] = {}
        stack: list[tuple[str, object]] = [("", tree)]
        while stack:
            prefix, value = stack.pop()
            if isinstance(value, dict) and value:
                stack += [(f"{prefix}{k}.", v) for k, v in value.items()]
            else:
                out[prefix.rstrip(".")] = value
        return out

    a, b = flat(found), flat(wanted)
    keys = sorted(k for k in a.keys() | b.keys() if a.get(k, "-") != b.get(k, "-"))
    shown = [f"{k} ({a.get(k, '-')} there, {b.get(k, '-')} now)" for k in keys[:6]]
    more = f" and {len(keys) - 6} more" if len(keys) > 6 else ""
    return ", ".join(shown) + more


def _check_resume(resume_dir: Path, fingerprint: str, n_trials: int) -> dict[int, int]:
    """Refuse a resume from another configuration before any work; the step of each trial.

    Nothing is written or moved until every checkpoint of ``resume_dir`` matches, so a refused
    folder stays as it was.
    """
    folder = resume_dir / "checkpoints"
    if not folder.is_dir():
        raise HybridNavError(f"resume: {resume_dir} has no checkpoints/ folder to resume from")
    steps: dict[int, int] = {}
    for r in range(n_trials):
        path = folder / f"trial_{r}.h5"
        if not path.is_file():
            continue
        found, step = checkpoint_origin(path)
        if found != fingerprint:
            raise HybridNavError(
                f"resume: {path} is from another configuration or seed; it differs in "
                f"{_differing_keys(found, fingerprint)} (nothing was changed there)"
            )
        steps[r] = step
    return steps


def train(cfg: DictConfig) -> Path:
    """The §3.1 training trials (``hnav train``); returns the path of ``ekm.h5``."""
    seed = check_seed(cfg.seed)
    protocol = build_protocol(cfg)
    testbed = build_testbed(cfg)
    settings = build_ekm_settings(cfg)
    init_model: EkmModel | None = None
    check_model_trial(cfg, "init_model")
    if cfg.get("init_model"):
        init_model = model_file(cfg, "init_model").trial_model(cfg.get("model_trial"))
        settings = init_model.settings
    name = cfg.get("name")
    if name is not None:
        check_name_free(check_name(name), models_dir(cfg))
    resume_dir = Path(str(cfg.resume)) if cfg.get("resume") else None
    if resume_dir is not None and isinstance(testbed, OnBackend):
        refuse_resume(testbed.sim)
    out = output_dir(cfg)
    path = _train_trials(cfg, testbed, protocol, settings, init_model, seed, out, resume_dir)
    if name is not None:
        kept = keep_model(out, name, models_dir(cfg))
        print(f"kept the model as {name!r}: {kept} (use model={name})")
    return path


def _train_trials(
    cfg: DictConfig,
    testbed: Testbed,
    protocol: ProtocolSettings,
    settings: EkmSettings,
    init_model: EkmModel | None,
    seed: int,
    out: Path,
    resume_dir: Path | None,
) -> Path:
    """The trials, each checkpointed after every test where the testbed keeps checkpoints."""
    checkpointed = isinstance(testbed, CompiledKinematic)
    fingerprint = _fingerprint(cfg) if checkpointed else ""
    if resume_dir is not None:
        steps = _check_resume(resume_dir, fingerprint, protocol.n_trials)
        kept = ", ".join(f"trial {r} at step {s:,}" for r, s in sorted(steps.items()))
        print(
            f"resuming {resume_dir}: {kept or 'no trial had a checkpoint'}; "
            f"{protocol.n_trials - len(steps)} trial(s) start at step 0",
            flush=True,
        )
    checkpoints = out / "checkpoints"
    if checkpointed:
        make_folder(checkpoints, "checkpoints folder")
    jobs = []
    for r in range(protocol.n_trials):
        checkpoint = checkpoints / f"trial_{r}.h5"
        if resume_dir is not None and resume_dir.resolve() != out.resolve():
            previous = resume_dir / "checkpoints" / f"trial_{r}.h5"
            if previous.is_file():
                atomic_copy(previous, checkpoint, "checkpoint")
        jobs.append(
            TrialJob(
                testbed=testbed,
                settings=settings,
                protocol=protocol,
                seed=seed,
                trial=r,
                init_model=init_model,
                checkpoint=str(checkpoint) if checkpointed else None,
                fingerprint=fingerprint,
                resume=resume_dir is not None,
                final_evaluation=True,
            )
        )
    start = time.perf_counter()
    _announce(testbed, protocol, settings, init_model)
    with progress_display():
        outcomes = run_trials(jobs, protocol.n_workers())
    path = _write_training(
        cfg, out, outcomes, protocol, settings, seed, time.perf_counter() - start
    )
    # the model is written: the checkpoints (and any a kill left half-written) have served
    shutil.rmtree(checkpoints, ignore_errors=True)
    return path


def _announce(
    testbed: Testbed,
    protocol: ProtocolSettings,
    settings: EkmSettings,
    init_model: EkmModel | None,
) -> None:
    """What is about to run; on a physics backend near walls, where to train instead."""
    if not isinstance(testbed, OnBackend):
        print(
            f"training {protocol.n_trials} {settings.mapping} trial(s) of "
            f"{protocol.train_steps} steps on {protocol.n_workers()} process(es)",
            flush=True,
        )
        if isinstance(testbed, CompiledKinematic) and testbed.compiles_first():
            print(
                "note: first run: numba compiles the training kernels before the first step "
                "(once; later runs load them from its cache)",
                flush=True,
            )
        return
    what = "fine-tuning" if init_model is not None else "training"
    print(
        f"{what} {protocol.n_trials} {settings.mapping} trial(s) for {protocol.train_steps} steps "
        f"on the {testbed.sim} backend, {protocol.n_workers()} process(es)",
        flush=True,
    )
    b = testbed.world.bounds
    reach_m = min(-b.x_min_m, -b.y_min_m, b.x_max_m, b.y_max_m)
    if init_model is None and reach_m < UNTRAINED_WANDER_M:
        print(
            f"note: an untrained map wanders up to about {UNTRAINED_WANDER_M:.0f} m from the "
            f"origin and the walls of {testbed.world.name} are {reach_m:g} m away; a physical "
            "robot pushing a wall can stay pinned there (world=open_field_large avoids it)",
            flush=True,
        )


def _write_training(
    cfg: DictConfig,
    out: Path,
    outcomes: list[TrialOutcome],
    protocol: ProtocolSettings,
    settings: EkmSettings,
    seed: int,
    train_wall_s: float,
) -> Path:
    """``ekm.h5`` and ``metrics.json`` of finished trials; returns the model's path."""
    from hybridnav.io.ekm_file import Curve, write_model
    from hybridnav.io.provenance import provenance

    models = [o.model for o in outcomes]
    curve = Curve.of(outcomes[0].curve_steps, protocol.epsilons_m, [o.curve for o in outcomes])
    prov = provenance(resolved_yaml(as_run(cfg, "init_model")), seed)
    path = write_model(
        out / "ekm.h5",
        models,
        prov,
        training_steps=protocol.train_steps,
        curve=curve,
        protocol=asdict(protocol),
    )
    evaluation = evaluation_of([o.final for o in outcomes if o.final is not None], models)
    timing = {
        "train_wall_s": train_wall_s,
        "trial_train_s": [o.train_s for o in outcomes],
        "trial_test_s": [o.test_s for o in outcomes],
    }
    sim = str(node(cfg, "sim")["name"])
    training_metrics(evaluation, protocol, settings, prov, str(path), timing, sim).write(
        out / "metrics.json"
    )
    print(summary(evaluation, protocol, settings.mapping, sim))
    print(f"wrote {out / 'metrics.json'}")
    return path


def evaluate_model(cfg: DictConfig) -> Path:
    """The §3.1 test of a saved model (``hnav eval``); returns the path of ``metrics.json``."""
    from hybridnav.io.provenance import provenance

    seed = check_seed(cfg.seed)
    protocol = build_protocol(cfg)
    models = model_file(cfg)
    print(
        f"testing {len(models.models)} trial(s) of {models.path} on "
        f"{protocol.test_targets} targets each, and the oracles",
        flush=True,
    )
    with progress_display():
        evaluation = evaluate(models.models, build_testbed(cfg), protocol, seed)
    prov = provenance(resolved_yaml(cfg), seed)
    path = output_dir(cfg) / "metrics.json"
    sim = str(node(cfg, "sim")["name"])
    doc = training_metrics(evaluation, protocol, models.settings, prov, str(models.path), {}, sim)
    doc.write(path)
    print(summary(evaluation, protocol, models.settings.mapping, sim))
    return path


def _by_epsilon(values: tuple[float, ...], epsilons: tuple[float, ...]) -> dict[str, float | None]:
    return {
        epsilon_key(e): (None if math.isnan(v) else v)
        for e, v in zip(epsilons, values, strict=True)
    }


def _figures(m: ReachingMetrics, epsilons: tuple[float, ...]) -> ReachingFigures:
    return ReachingFigures(
        mean_positioning_error_m=m.mean_positioning_error_m,
        median_positioning_error_m=m.median_positioning_error_m,
        reach_probability=_by_epsilon(m.reach_probability, epsilons),
        time_to_target_steps_per_m=_by_epsilon(m.time_to_target_steps_per_m, epsilons),
        capped_fraction=m.capped_fraction,
    )


def training_metrics(
    evaluation: Evaluation,
    protocol: ProtocolSettings,
    settings: EkmSettings,
    provenance: dict[str, Any],
    model_path: str,
    timing: dict[str, Any],
    sim: str = "kinematic",
) -> TrainingMetrics:
    """The ``metrics.json`` of a §3.1 evaluation (``sim``: the backend the tests ran on)."""
    eps = protocol.epsilons_m
    pooled = _figures(evaluation.pooled, eps)
    oracle = _figures(evaluation.oracle, eps)
    ratio = {
        key: (None if v is None or o is None else v / o)
        for (key, v), o in zip(
            pooled.time_to_target_steps_per_m.items(),
            oracle.time_to_target_steps_per_m.values(),
            strict=True,
        )
    }
    per_trial = [
        TrialFigures(r, _figures(m, eps), evaluation.max_distance_m[r], _figures(o, eps))
        for r, (m, o) in enumerate(
            zip(evaluation.per_trial, evaluation.oracle_per_trial, strict=True)
        )
    ]
    return TrainingMetrics(
        provenance=provenance,
        model=model_path,
        sim=sim,
        mapping=settings.mapping,
        n_trials=len(evaluation.per_trial),
        n_targets=protocol.test_targets,
        test_targets={
            "distribution": "uniform over a disc around the origin, visited in sequence from it",
            "radius_m": protocol.test_disc_radius_m,
            "mean_leg_m": evaluation.mean_leg_m,
        },
        stop_rule=protocol.stop_rule,
        stop_radius_m=protocol.stop_radius_m,
        test_step_cap=protocol.test_step_cap,
        pooled=pooled,
        time_to_target_ratio_to_oracle=ratio,
        max_sensory_distance_m=max(evaluation.max_distance_m),
        mean_max_sensory_distance_m=sum(evaluation.max_distance_m) / len(evaluation.max_distance_m),
        oracle=oracle,
        oracle_forward_only=_figures(evaluation.oracle_forward, eps),
        per_trial=per_trial,
        timing=timing,
        time_to_target_by_leg={
            f"{low:g}-{high:g}": {
                "ekm": _by_epsilon(ekm, eps),
                "oracle": _by_epsilon(oracle_t, eps),
            }
            for (low, high), (ekm, oracle_t) in evaluation.by_leg.items()
        },
        map_shape={
            "sector_edges_rad": list(evaluation.shape.sector_edges_rad),
            "neurons_per_sector": list(evaluation.shape.neurons_per_sector),
            "behind": evaluation.shape.behind,
            "behind_with_mirror_images": evaluation.shape.behind_with_mirror_images,
            "max_distance_m": evaluation.shape.max_distance_m,
        },
    )


def summary(
    evaluation: Evaluation, protocol: ProtocolSettings, mapping: str, sim: str = "kinematic"
) -> str:
    """A few lines for the terminal: E, P, T against the oracle."""
    eps = protocol.epsilons_m
    lines = [
        f"{mapping} mapping, {len(evaluation.per_trial)} trial(s) x {protocol.test_targets} "
        f"targets on the {sim} backend:"
    ]
    m, o = evaluation.pooled, evaluation.oracle
    lines.append(
        f"  E = {1000 * m.mean_positioning_error_m:.2f} mm (oracle {1000 * o.mean_positioning_error_m:.2f} mm), "
        f"capped {m.capped_fraction:.0%}"
    )
    for target in (0.005, 0.01, 0.025):
        if target in eps:
            k = eps.index(target)
            lines.append(
                f"  eps {1000 * target:>4.0f} mm: P = {m.reach_probability[k]:.3f}  "
                f"T = {m.time_to_target_steps_per_m[k]:.2f} steps/m "
                f"(oracle {o.time_to_target_steps_per_m[k]:.2f}, "
                f"x{m.time_to_target_steps_per_m[k] / o.time_to_target_steps_per_m[k]:.2f})"
            )
    if 0.025 in eps:
        k = eps.index(0.025)
        legs = ", ".join(
            f"{low:g}-{high:g} m {ekm[k]:.2f} (oracle {oracle[k]:.2f})"
            for (low, high), (ekm, oracle) in evaluation.by_leg.items()
        )
        lines.append(f"  T(25 mm) by leg: {legs}")
    shape = evaluation.shape
    behind = f"{shape.behind:.1f}"
    if shape.behind_with_mirror_images != shape.behind:
        behind += f" ({shape.behind_with_mirror_images:.1f} with the mirror images)"
    lines.append(
        f"  map: largest d_i {1000 * shape.max_distance_m:.0f} mm; neurons at |alpha| >= 2.9 rad "
        f"and d >= 50 mm: {behind}; per 45 deg sector: "
        + " ".join(f"{c:.0f}" for c in shape.neurons_per_sector)
    )
    return "\n".join(lines)
