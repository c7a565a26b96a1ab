"""``results/paper/metrics.json`` of ``hnav reproduce``."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, ClassVar, Self

from hybridnav.io.metrics.fields import (
    Document,
    Fields,
    Provenance,
    plain_row,
    provenance_of,
)
from hybridnav.io.metrics.robustness import RobustnessRow
from hybridnav.io.metrics.run import RunDocument, run_metrics_of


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
    T_25mm_short_legs: float | None = None
    """T(25 mm) over the legs of 0.1-0.2 m (None in a document from before it was kept)."""
    oracle_T_25mm_short_legs: float | None = None
    T_25mm_long_legs: float | None = None
    """... over the legs of 0.4-0.5 m."""
    oracle_T_25mm_long_legs: float | None = None
    neurons_behind: float | None = None
    """Neurons at |alpha_i| >= 2.9 rad and d_i >= 0.05 m, the mean over the trials."""
    neurons_behind_with_mirror_images: float | None = None
    neurons_per_sector: list[float] | None = None
    """Neurons per 45 deg sector of alpha from -pi, the mean over the trials."""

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
class Reproduction(Document):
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

    @classmethod
    def read(cls, path: str | Path) -> Self:
        """Read and check a reproduction's ``metrics.json``."""
        f = cls.open_fields(path)
        scenarios = {}
        for name, run in f.mapping("scenarios").items():
            s = Fields(run, path, f"scenarios.{name}.")
            scenarios[name] = ScenarioResult(
                RunDocument(run_metrics_of(s), provenance_of(s.nested("provenance"))),
                s.text("paper"),
            )
        return cls(
            provenance=provenance_of(f),
            scale=f.text("scale"),
            scenario_sim=f.text("scenario_sim"),
            train_sim=f.text("train_sim"),
            versions=f.mapping("versions"),
            machine=f.mapping("machine"),
            reaching={
                m: plain_row(ReachingSummary, r, path, f"reaching.{m}")
                for m, r in f.mapping("reaching").items()
            },
            paper_comparison=[
                plain_row(PaperRow, r, path, f"paper_comparison[{i}]")
                for i, r in enumerate(f.rows("paper_comparison"))
            ],
            scenarios=scenarios,
            robustness=[
                plain_row(RobustnessRow, r, path, f"robustness[{i}]")
                for i, r in enumerate(f.rows("robustness"))
            ],
            files=f.mapping("files"),
            stage_wall_s=f.mapping("stage_wall_s"),
            wall_s=f.number("wall_s"),
        )
