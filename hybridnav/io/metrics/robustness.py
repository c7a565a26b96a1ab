"""``robustness.json`` of ``hnav robustness``: each scenario over many seeds."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, ClassVar

from hybridnav.io.metrics.fields import Document, plain_row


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
    mean_reversing_s: float | None = None
    """Simulated time per run the fused command drove backwards (None: not measured)."""
    contacts_reversing: int | None = None
    """Contacts, over every run, that began while it did."""
    worlds: int | None = None
    """Distinct worlds among the runs (a generated suite's rows cover many)."""
    mean_stalls: float | None = None
    """Stalls per run (``runtime.stall_ms`` without moving ``runtime.stall_distance_m``)."""
    runs_with_stall: int | None = None
    """Runs that stalled at least once."""
    mean_recoveries: float | None = None
    """Recovery behaviours run per run."""


@dataclass(frozen=True, slots=True)
class RobustnessDoc(Document):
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

    @classmethod
    def read(cls, path: str | Path) -> RobustnessDoc:
        """Read and check a ``robustness.json``."""
        f = cls.open_fields(path)
        return cls(
            seeds=f.integer("seeds"),
            variants=[str(v) for v in f.rows("variants")],
            wall_s=f.number("wall_s"),
            simulated_s=f.number("simulated_s"),
            table=[
                plain_row(RobustnessRow, row, path, f"table[{i}]")
                for i, row in enumerate(f.rows("table"))
            ],
        )
