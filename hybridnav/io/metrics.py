"""The JSON result documents, typed: one writer and one reader each, schema and version checked.

========================  ==============================  ===================================
document                  file                            written by
========================  ==============================  ===================================
:class:`TrainingMetrics`  ``metrics.json`` (train, eval)  ``hnav train``, ``hnav eval``
:class:`RunDocument`      ``metrics.json`` (run)          ``hnav run``
:class:`RobustnessDoc`    ``robustness.json``             ``hnav robustness``
:class:`Reproduction`     ``results/paper/metrics.json``  ``hnav reproduce``
:class:`JobStatus`        ``job_status.json``             every Hydra job
========================  ==============================  ===================================

Every document is plain data (numbers, strings, dicts), so the layers that measure (trials,
runtime) can fill one in and the verbs can read one back without knowing its keys: the headline
figures are properties (``E_mm``, ``P_5mm``, ``T_25mm``...).  ``read`` checks the schema, the
version and every field it uses, and names the file and the field when one is wrong; ``write``
writes atomically, the same bytes for the same content.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, ClassVar, Self, TypeVar

from hybridnav.errors import HybridNavError
from hybridnav.io.files import atomic_write_text, read_json_object
from hybridnav.runtime.metrics import RunMetrics

T = TypeVar("T")
Provenance = dict[str, Any]
"""``config_yaml``, ``seed``, ``hybridnav_version``, ``git_commit``, ``created_utc``."""
PROVENANCE_KEYS = ("config_yaml", "seed", "hybridnav_version", "git_commit", "created_utc")


def epsilon_key(epsilon_m: float) -> str:
    """How an epsilon [m] names its entry in a document: ``0.005`` -> ``"0.005"``."""
    return f"{epsilon_m:g}"


def _dumps(doc: dict[str, Any]) -> str:
    return json.dumps(doc, indent=2, allow_nan=False) + "\n"


class _Fields:
    """A document's fields, each read with its type checked and a one-line error naming it."""

    def __init__(self, doc: dict[str, Any], path: Path | str, prefix: str = "") -> None:
        self.doc, self.path, self.prefix = doc, path, prefix

    def _error(self, key: str, what: str) -> HybridNavError:
        return HybridNavError(f"{self.path}: {self.prefix}{key}: {what}")

    def get(self, key: str) -> Any:
        if key not in self.doc:
            raise self._error(key, "missing")
        return self.doc[key]

    def number(self, key: str, optional: bool = False) -> Any:
        value = self.get(key)
        if value is None and optional:
            return None
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self._error(key, f"must be a number, got {value!r}")
        return value

    def integer(self, key: str) -> int:
        value = self.get(key)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self._error(key, f"must be an integer, got {value!r}")
        return value

    def text(self, key: str) -> str:
        value = self.get(key)
        if not isinstance(value, str):
            raise self._error(key, f"must be text, got {value!r}")
        return value

    def mapping(self, key: str) -> dict[str, Any]:
        value = self.get(key)
        if not isinstance(value, dict):
            raise self._error(key, f"must be an object, got {value!r}")
        return value

    def rows(self, key: str) -> list[Any]:
        value = self.get(key)
        if not isinstance(value, list):
            raise self._error(key, f"must be a list, got {value!r}")
        return value

    def by_epsilon(self, key: str) -> dict[str, float | None]:
        value = self.mapping(key)
        for eps, v in value.items():
            if v is not None and (isinstance(v, bool) or not isinstance(v, int | float)):
                raise self._error(f"{key}.{eps}", f"must be a number or null, got {v!r}")
        return dict(value)

    def nested(self, key: str) -> _Fields:
        return _Fields(self.mapping(key), self.path, f"{self.prefix}{key}.")


def _checked_schema(path: Path | str, doc: dict[str, Any], schema: str, version: int) -> None:
    found = doc.get("schema")
    if found != schema:
        raise HybridNavError(f"{path}: schema: expected {schema}, got {found or 'none'}")
    found_version = doc.get("schema_version")
    if isinstance(found_version, bool) or not isinstance(found_version, int):
        raise HybridNavError(f"{path}: schema_version: missing or not an integer")
    if found_version > version:
        raise HybridNavError(
            f"{path}: schema {schema} v{found_version} is newer than this hybridnav reads "
            f"(v{version})"
        )


def _provenance(f: _Fields) -> Provenance:
    return {key: f.get(key) for key in PROVENANCE_KEYS}


# -- §3.1: train and eval ------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ReachingFigures:
    """E, P(epsilon) and T(epsilon) of one pool of test targets (Eqs. 11, 12).

    ``reach_probability`` and ``time_to_target_steps_per_m`` are keyed by
    :func:`epsilon_key`; a T is None where no target was reached within that epsilon.
    """

    mean_positioning_error_m: float
    median_positioning_error_m: float
    reach_probability: dict[str, float | None]
    time_to_target_steps_per_m: dict[str, float | None]
    capped_fraction: float

    def P(self, epsilon_m: float) -> float | None:
        """P(epsilon): the fraction of targets approached closer than ``epsilon_m``."""
        return self.reach_probability.get(epsilon_key(epsilon_m))

    def T(self, epsilon_m: float) -> float | None:
        """T(epsilon) [steps/m] (Eq. 12); None if no target was reached within it."""
        return self.time_to_target_steps_per_m.get(epsilon_key(epsilon_m))

    @property
    def E_mm(self) -> float:
        """E (Eq. 11) [mm]."""
        return 1000.0 * self.mean_positioning_error_m

    def to_dict(self) -> dict[str, Any]:
        """The JSON fields, in the documented order."""
        return {
            "mean_positioning_error_m": self.mean_positioning_error_m,
            "median_positioning_error_m": self.median_positioning_error_m,
            "reach_probability": self.reach_probability,
            "time_to_target_steps_per_m": self.time_to_target_steps_per_m,
            "capped_fraction": self.capped_fraction,
        }

    @classmethod
    def read_fields(cls, f: _Fields) -> ReachingFigures:
        """From a document's fields (checked)."""
        return cls(
            mean_positioning_error_m=f.number("mean_positioning_error_m"),
            median_positioning_error_m=f.number("median_positioning_error_m"),
            reach_probability=f.by_epsilon("reach_probability"),
            time_to_target_steps_per_m=f.by_epsilon("time_to_target_steps_per_m"),
            capped_fraction=f.number("capped_fraction"),
        )


@dataclass(frozen=True, slots=True)
class TrialFigures:
    """One trial's final test, its largest d_i, and the oracle's test on the same targets."""

    trial: int
    figures: ReachingFigures
    max_sensory_distance_m: float
    oracle: ReachingFigures

    def to_dict(self) -> dict[str, Any]:
        """The JSON fields, in the documented order."""
        return {
            "trial": self.trial,
            **self.figures.to_dict(),
            "max_sensory_distance_m": self.max_sensory_distance_m,
            "oracle": self.oracle.to_dict(),
        }


@dataclass(frozen=True, slots=True)
class TrainingMetrics:
    """``metrics.json`` of ``hnav train`` and ``hnav eval``: the §3.1 test of every trial.

    Attributes:
        provenance: what made it (the resolved config, seed, version, commit, time).
        model: the model file tested.
        sim: the backend the tests ran on.
        mapping: ``indirect`` or ``direct``.
        n_trials, n_targets: trials tested, targets per test.
        test_targets: ``distribution``, ``radius_m``, ``mean_leg_m``.
        stop_rule, stop_radius_m, test_step_cap: the test's rules.
        pooled: the figures over every trial's targets.
        time_to_target_ratio_to_oracle: T / the oracle's T, by epsilon.
        max_sensory_distance_m, mean_max_sensory_distance_m: the largest d_i (Fig. 6).
        oracle, oracle_forward_only: the oracles' figures on the same targets.
        per_trial: each trial's figures.
        timing: ``train_wall_s``, ``trial_train_s``, ``trial_test_s`` (training only).
    """

    SCHEMA: ClassVar[str] = "hybridnav.metrics"
    VERSION: ClassVar[int] = 1

    provenance: Provenance
    model: str
    sim: str
    mapping: str
    n_trials: int
    n_targets: int
    test_targets: dict[str, Any]
    stop_rule: str
    stop_radius_m: float
    test_step_cap: int
    pooled: ReachingFigures
    time_to_target_ratio_to_oracle: dict[str, float | None]
    max_sensory_distance_m: float
    mean_max_sensory_distance_m: float
    oracle: ReachingFigures
    oracle_forward_only: ReachingFigures
    per_trial: list[TrialFigures]
    timing: dict[str, Any] = field(default_factory=dict)

    @property
    def E_mm(self) -> float:
        """E [mm], pooled over the trials."""
        return self.pooled.E_mm

    @property
    def P_5mm(self) -> float | None:
        """P(5 mm)."""
        return self.pooled.P(0.005)

    @property
    def P_25mm(self) -> float | None:
        """P(25 mm)."""
        return self.pooled.P(0.025)

    @property
    def T_5mm(self) -> float | None:
        """T(5 mm) [steps/m]."""
        return self.pooled.T(0.005)

    @property
    def T_25mm(self) -> float | None:
        """T(25 mm) [steps/m]."""
        return self.pooled.T(0.025)

    def to_dict(self) -> dict[str, Any]:
        """The document, in the documented key order."""
        return {
            "schema": self.SCHEMA,
            "schema_version": self.VERSION,
            **self.provenance,
            "model": self.model,
            "sim": self.sim,
            "mapping": self.mapping,
            "n_trials": self.n_trials,
            "n_targets": self.n_targets,
            "test_targets": self.test_targets,
            "stop_rule": self.stop_rule,
            "stop_radius_m": self.stop_radius_m,
            "test_step_cap": self.test_step_cap,
            **self.pooled.to_dict(),
            "time_to_target_ratio_to_oracle": self.time_to_target_ratio_to_oracle,
            "max_sensory_distance_m": self.max_sensory_distance_m,
            "mean_max_sensory_distance_m": self.mean_max_sensory_distance_m,
            "oracle": self.oracle.to_dict(),
            "oracle_forward_only": self.oracle_forward_only.to_dict(),
            "per_trial": [t.to_dict() for t in self.per_trial],
            "timing": self.timing,
        }

    def write(self, path: str | Path) -> Path:
        """Write the document atomically."""
        return atomic_write_text(path, _dumps(self.to_dict()))

    @classmethod
    def read(cls, path: str | Path) -> TrainingMetrics:
        """Read and check a training ``metrics.json``."""
        doc = read_json_object(path)
        _checked_schema(path, doc, cls.SCHEMA, cls.VERSION)
        f = _Fields(doc, path)
        per_trial = []
        for i, row in enumerate(f.rows("per_trial")):
            if not isinstance(row, dict):
                raise HybridNavError(f"{path}: per_trial[{i}]: must be an object")
            t = _Fields(row, path, f"per_trial[{i}].")
            per_trial.append(
                TrialFigures(
                    trial=t.integer("trial"),
                    figures=ReachingFigures.read_fields(t),
                    max_sensory_distance_m=t.number("max_sensory_distance_m"),
                    oracle=ReachingFigures.read_fields(t.nested("oracle")),
                )
            )
        return cls(
            provenance=_provenance(f),
            model=f.text("model"),
            sim=f.text("sim"),
            mapping=f.text("mapping"),
            n_trials=f.integer("n_trials"),
            n_targets=f.integer("n_targets"),
            test_targets=f.mapping("test_targets"),
            stop_rule=f.text("stop_rule"),
            stop_radius_m=f.number("stop_radius_m"),
            test_step_cap=f.integer("test_step_cap"),
            pooled=ReachingFigures.read_fields(f),
            time_to_target_ratio_to_oracle=f.by_epsilon("time_to_target_ratio_to_oracle"),
            max_sensory_distance_m=f.number("max_sensory_distance_m"),
            mean_max_sensory_distance_m=f.number("mean_max_sensory_distance_m"),
            oracle=ReachingFigures.read_fields(f.nested("oracle")),
            oracle_forward_only=ReachingFigures.read_fields(f.nested("oracle_forward_only")),
            per_trial=per_trial,
            timing=f.mapping("timing"),
        )


# -- §3.2: one navigation run ---------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class RunDocument:
    """``metrics.json`` of ``hnav run``: the run's figures (:class:`RunMetrics`) and provenance."""

    SCHEMA: ClassVar[str] = "hybridnav.run_metrics"
    VERSION: ClassVar[int] = 1

    metrics: RunMetrics
    provenance: Provenance

    def to_dict(self) -> dict[str, Any]:
        """The document: the metrics at the top level, then the provenance."""
        return {
            "schema": self.SCHEMA,
            "schema_version": self.VERSION,
            **self.metrics.as_dict(),
            "provenance": self.provenance,
        }

    def write(self, path: str | Path) -> Path:
        """Write the document atomically."""
        return atomic_write_text(path, _dumps(self.to_dict()))

    @classmethod
    def read(cls, path: str | Path) -> RunDocument:
        """Read and check a run's ``metrics.json``."""
        doc = read_json_object(path)
        _checked_schema(path, doc, cls.SCHEMA, cls.VERSION)
        return cls(
            run_metrics_of(_Fields(doc, path)), _provenance(_Fields(doc, path).nested("provenance"))
        )


_RUN_TEXT = ("outcome",)
_RUN_INTEGERS = (
    "contacts",
    "replans",
    "plan_changes",
    "checkpoints_reached",
    "checkpoints_planned",
)
_RUN_OPTIONAL = ("time_to_goal_s", "shortest_path_m", "path_ratio")


def run_metrics_of(f: _Fields) -> RunMetrics:
    """A :class:`RunMetrics` from a document's fields (checked); None stays None, but a
    missing shortest path (no way to the goal) is infinite."""
    values: dict[str, Any] = {}
    for spec in fields(RunMetrics):
        key = spec.name
        if key in _RUN_TEXT:
            values[key] = f.text(key)
        elif key in _RUN_INTEGERS:
            values[key] = f.integer(key)
        else:
            values[key] = f.number(key, optional=key in _RUN_OPTIONAL)
    if values["shortest_path_m"] is None:
        values["shortest_path_m"] = math.inf
    return RunMetrics(**values)


# -- beyond the paper: the seed sweep ------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class RobustnessRow:
    """One scenario and variant of ``hnav robustness``, over its seeds."""

    scenario: str
    variant: str
    runs: int
    success_rate: float
    mean_contacts: float
    runs_with_contact: int
    mean_path_ratio: float | None
    max_path_ratio: float | None
    median_min_clearance_mm: float
    mean_time_to_goal_s: float | None
    mean_replans: float
    outcomes: dict[str, int]


@dataclass(frozen=True, slots=True)
class RobustnessDoc:
    """``robustness.json``: the sweep's table, how many seeds, and what it cost."""

    SCHEMA: ClassVar[str] = "hybridnav.robustness"
    VERSION: ClassVar[int] = 1

    seeds: int
    variants: list[str]
    wall_s: float
    simulated_s: float
    table: list[RobustnessRow]

    def to_dict(self) -> dict[str, Any]:
        """The document."""
        return {
            "schema": self.SCHEMA,
            "schema_version": self.VERSION,
            "seeds": self.seeds,
            "variants": self.variants,
            "wall_s": self.wall_s,
            "simulated_s": self.simulated_s,
            "table": [asdict(r) for r in self.table],
        }

    def write(self, path: str | Path) -> Path:
        """Write the document atomically."""
        return atomic_write_text(path, _dumps(self.to_dict()))

    @classmethod
    def read(cls, path: str | Path) -> RobustnessDoc:
        """Read and check a ``robustness.json``."""
        doc = read_json_object(path)
        _checked_schema(path, doc, cls.SCHEMA, cls.VERSION)
        f = _Fields(doc, path)
        return cls(
            seeds=f.integer("seeds"),
            variants=[str(v) for v in f.rows("variants")],
            wall_s=f.number("wall_s"),
            simulated_s=f.number("simulated_s"),
            table=[
                _row(RobustnessRow, row, path, f"table[{i}]")
                for i, row in enumerate(f.rows("table"))
            ],
        )


def _row(kind: type[T], row: object, path: Path | str, where: str) -> T:
    """A dataclass of plain fields from a JSON object, every field present."""
    if not isinstance(row, dict):
        raise HybridNavError(f"{path}: {where}: must be an object")
    names = [spec.name for spec in fields(kind)]  # type: ignore[arg-type]
    missing = [n for n in names if n not in row]
    if missing:
        raise HybridNavError(f"{path}: {where}.{missing[0]}: missing")
    return kind(**{n: row[n] for n in names})


# -- hnav reproduce ------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class ReachingSummary:
    """The §3.1 figures of one trained mapping, as the reproduction reports them."""

    mapping: str
    model: str
    n_trials: int
    n_targets: int
    train_steps: int | None
    E_mm: float
    median_E_mm: float
    trial_E_mm: list[float]
    P_5mm: float | None
    P_25mm: float | None
    T_5mm: float | None
    T_25mm: float | None
    oracle_T_25mm: float | None
    oracle_E_mm: float
    max_d_m: float
    capped_fraction: float
    stable_step: int | None
    train_wall_s: float | None

    def get(self, key: str) -> Any:
        """A figure by its name (``E_mm``, ``P_5mm``, ...)."""
        return getattr(self, key)


@dataclass(frozen=True, slots=True)
class PaperRow:
    """One figure of the paper next to the measured one (``verdict`` None: no direction)."""

    index: str
    mapping: str
    paper: str
    measured: float | None
    unit: str
    where: str
    verdict: str | None


@dataclass(frozen=True, slots=True)
class ScenarioResult:
    """One §3.2 scenario run: what the paper shows, and the run's document."""

    run: RunDocument
    paper: str

    def to_dict(self) -> dict[str, Any]:
        """The run's document with the paper's statement beside it."""
        return {**self.run.to_dict(), "paper": self.paper}


@dataclass(frozen=True, slots=True)
class Reproduction:
    """``results/paper/metrics.json``: every figure ``hnav reproduce`` measured, the paper's
    beside it, the parts' files and what made it."""

    SCHEMA: ClassVar[str] = "hybridnav.reproduction"
    VERSION: ClassVar[int] = 1

    provenance: Provenance
    scale: str
    scenario_sim: str
    train_sim: str
    versions: dict[str, str]
    machine: dict[str, Any]
    reaching: dict[str, ReachingSummary]
    paper_comparison: list[PaperRow]
    scenarios: dict[str, ScenarioResult]
    robustness: list[RobustnessRow]
    files: dict[str, dict[str, str]]
    stage_wall_s: dict[str, float]
    wall_s: float

    def to_dict(self) -> dict[str, Any]:
        """The document, in the documented key order."""
        return {
            "schema": self.SCHEMA,
            "schema_version": self.VERSION,
            **self.provenance,
            "scale": self.scale,
            "scenario_sim": self.scenario_sim,
            "train_sim": self.train_sim,
            "versions": self.versions,
            "machine": self.machine,
            "reaching": {m: asdict(s) for m, s in self.reaching.items()},
            "paper_comparison": [asdict(r) for r in self.paper_comparison],
            "scenarios": {n: s.to_dict() for n, s in self.scenarios.items()},
            "robustness": [asdict(r) for r in self.robustness],
            "files": self.files,
            "stage_wall_s": self.stage_wall_s,
            "wall_s": self.wall_s,
        }

    def write(self, path: str | Path) -> Path:
        """Write the document atomically."""
        return atomic_write_text(path, _dumps(self.to_dict()))

    @classmethod
    def read(cls, path: str | Path) -> Self:
        """Read and check a reproduction's ``metrics.json``."""
        doc = read_json_object(path)
        _checked_schema(path, doc, cls.SCHEMA, cls.VERSION)
        f = _Fields(doc, path)
        scenarios = {}
        for name, run in f.mapping("scenarios").items():
            s = _Fields(run, path, f"scenarios.{name}.")
            scenarios[name] = ScenarioResult(
                RunDocument(run_metrics_of(s), _provenance(s.nested("provenance"))), s.text("paper")
            )
        return cls(
            provenance=_provenance(f),
            scale=f.text("scale"),
            scenario_sim=f.text("scenario_sim"),
            train_sim=f.text("train_sim"),
            versions=f.mapping("versions"),
            machine=f.mapping("machine"),
            reaching={
                m: _row(ReachingSummary, r, path, f"reaching.{m}")
                for m, r in f.mapping("reaching").items()
            },
            paper_comparison=[
                _row(PaperRow, r, path, f"paper_comparison[{i}]")
                for i, r in enumerate(f.rows("paper_comparison"))
            ],
            scenarios=scenarios,
            robustness=[
                _row(RobustnessRow, r, path, f"robustness[{i}]")
                for i, r in enumerate(f.rows("robustness"))
            ],
            files=f.mapping("files"),
            stage_wall_s=f.mapping("stage_wall_s"),
            wall_s=f.number("wall_s"),
        )


# -- every Hydra job -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class JobStatus:
    """``job_status.json``: how a job ended (``completed``, ``failed`` or ``crashed``)."""

    SCHEMA: ClassVar[str] = "hybridnav.job_status"
    VERSION: ClassVar[int] = 1

    status: str
    exit_code: int
    error: str
    job_num: int | None
    finished_utc: str

    @property
    def completed(self) -> bool:
        """Whether the job finished without an error."""
        return self.status == "completed"

    def to_dict(self) -> dict[str, Any]:
        """The document."""
        return {"schema": self.SCHEMA, "schema_version": self.VERSION, **asdict(self)}

    def write(self, path: str | Path) -> Path:
        """Write the document atomically."""
        return atomic_write_text(path, json.dumps(self.to_dict(), indent=2) + "\n")

    @classmethod
    def read(cls, path: str | Path) -> JobStatus:
        """Read and check a ``job_status.json``."""
        doc = read_json_object(path)
        _checked_schema(path, doc, cls.SCHEMA, cls.VERSION)
        f = _Fields(doc, path)
        num = f.get("job_num")
        if num is not None and (isinstance(num, bool) or not isinstance(num, int)):
            raise HybridNavError(f"{path}: job_num: must be an integer or null, got {num!r}")
        return cls(
            status=f.text("status"),
            exit_code=f.integer("exit_code"),
            error=f.text("error"),
            job_num=num,
            finished_utc=f.text("finished_utc"),
        )
