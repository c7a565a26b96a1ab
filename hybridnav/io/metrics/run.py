"""``metrics.json`` of ``hnav run``: one navigation run's figures."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, ClassVar

from hybridnav.io.metrics.fields import (
    Document,
    Fields,
    Provenance,
    provenance_of,
)
from hybridnav.runtime.metrics import RunMetrics


@dataclass(frozen=True, slots=True)
class RunDocument(Document):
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

    @classmethod
    def read(cls, path: str | Path) -> RunDocument:
        """Read and check a run's ``metrics.json``."""
        f = cls.open_fields(path)
        return cls(run_metrics_of(f), provenance_of(f.nested("provenance")))


_RUN_TEXT = ("outcome",)
_RUN_INTEGERS = (
    "contacts",
    "replans",
    "plan_changes",
    "checkpoints_reached",
    "checkpoints_planned",
)
_RUN_OPTIONAL = ("time_to_goal_s", "shortest_path_m", "path_ratio")


def run_metrics_of(f: Fields) -> RunMetrics:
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
