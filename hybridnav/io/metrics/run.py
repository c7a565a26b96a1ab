"""``metrics.json`` of ``hnav run``: one navigation run's figures."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, ClassVar

from hybridnav.errors import HybridNavError
from hybridnav.io.metrics.fields import (
    Document,
    Fields,
    Provenance,
    provenance_of,
)
from hybridnav.runtime.metrics import RunMetrics
from hybridnav.runtime.rules import AppliedChange, RecoveryRecord


@dataclass(frozen=True, slots=True)
class RunDocument(Document):
    """``metrics.json`` of ``hnav run``: the run's figures (:class:`RunMetrics`) and provenance.

    Version 2 measures ``shortest_path_m`` (and so ``path_ratio``) in the world at the start,
    adds ``shortest_path_final_m`` and lists the applied ``world_changes``; version 3 adds
    ``stalls`` and lists the ``recoveries``.  An older document reads without what came
    later (a version 1 document's shortest path was measured after every change), and is
    written back as it was.
    """

    SCHEMA: ClassVar[str] = "hybridnav.run_metrics"
    VERSION: ClassVar[int] = 3

    metrics: RunMetrics
    provenance: Provenance

    def to_dict(self) -> dict[str, Any]:
        """The document: the metrics at the top level, then the provenance."""
        metrics = self.metrics.as_dict()
        if self.metrics.shortest_path_final_m is None:  # read from a version 1 document
            del metrics["shortest_path_final_m"], metrics["stalls"]
            return {"schema": self.SCHEMA, "schema_version": 1, **metrics,
                    "provenance": self.provenance}  # fmt: skip
        lists: dict[str, Any] = {
            "world_changes": [c.as_dict() for c in self.metrics.changes],
            "contact_surfaces": list(self.metrics.contact_surfaces),
        }
        if self.metrics.stalls is None:  # read from a version 2 document
            del metrics["stalls"]
            return {"schema": self.SCHEMA, "schema_version": 2, **metrics, **lists,
                    "provenance": self.provenance}  # fmt: skip
        return {
            "schema": self.SCHEMA,
            "schema_version": self.VERSION,
            **metrics,
            **lists,
            "recoveries": [r.as_dict() for r in self.metrics.recoveries],
            "provenance": self.provenance,
        }

    @classmethod
    def read(cls, path: str | Path) -> RunDocument:
        """Read and check a run's ``metrics.json``."""
        f = cls.open_fields(path)
        return cls(run_metrics_of(f), provenance_of(f.nested("provenance")))


_RUN_TEXT = ("outcome",)
_RUN_INTEGERS = (
    "stalls",
    "contacts",
    "replans",
    "plan_changes",
    "checkpoints_reached",
    "checkpoints_planned",
)
_RUN_OPTIONAL = ("time_to_goal_s", "shortest_path_m", "path_ratio", "shortest_path_final_m")
_ADDED = {
    2: ("shortest_path_final_m", "changes", "contact_surfaces"),
    3: ("stalls", "recoveries"),
}
"""The fields each version added (``changes`` is the document's ``world_changes``)."""


def _changes_of(f: Fields) -> tuple[AppliedChange, ...]:
    changes = []
    for i, row in enumerate(f.rows("world_changes")):
        if not isinstance(row, dict):
            raise HybridNavError(f"{f.path}: {f.prefix}world_changes[{i}]: must be an object")
        c = Fields(row, f.path, f"{f.prefix}world_changes[{i}].")
        change = AppliedChange(c.integer("t_ms"), c.text("action"), c.text("target"),
                               c.integer("applied_t_ms"))  # fmt: skip
        if c.integer("delay_ms") != change.delay_ms:
            raise HybridNavError(
                f"{f.path}: {c.prefix}delay_ms: must be applied_t_ms - t_ms = {change.delay_ms}"
            )
        changes.append(change)
    return tuple(changes)


def _recoveries_of(f: Fields) -> tuple[RecoveryRecord, ...]:
    records = []
    for i, row in enumerate(f.rows("recoveries")):
        if not isinstance(row, dict):
            raise HybridNavError(f"{f.path}: {f.prefix}recoveries[{i}]: must be an object")
        r = Fields(row, f.path, f"{f.prefix}recoveries[{i}].")
        records.append(RecoveryRecord(r.integer("t_ms"), r.text("behaviour"),
                                      r.integer("duration_ms"), r.integer("count")))  # fmt: skip
    return tuple(records)


def _surfaces_of(f: Fields) -> tuple[str, ...]:
    surfaces = f.rows("contact_surfaces")
    for i, name in enumerate(surfaces):
        if not isinstance(name, str):
            raise HybridNavError(f"{f.path}: {f.prefix}contact_surfaces[{i}]: must be text")
    if len(surfaces) != f.integer("contacts"):
        raise HybridNavError(
            f"{f.path}: {f.prefix}contact_surfaces: must name each of the contacts"
        )
    return tuple(surfaces)


def run_metrics_of(f: Fields) -> RunMetrics:
    """A :class:`RunMetrics` from a document's fields (checked); None stays None, but a
    missing shortest path (no way to the goal) is infinite.  A version 1 document has no
    ``shortest_path_final_m`` (None: not measured) and no ``world_changes``; one older than
    version 3 no ``stalls`` (None) and no ``recoveries``."""
    values: dict[str, Any] = {}
    version = f.doc.get("schema_version", RunDocument.VERSION)
    later = {key for v, keys in _ADDED.items() if v > version for key in keys}
    for spec in fields(RunMetrics):
        key = spec.name
        if key in later:
            continue
        if key == "changes":
            values[key] = _changes_of(f)
        elif key == "recoveries":
            values[key] = _recoveries_of(f)
        elif key == "contact_surfaces":
            values[key] = _surfaces_of(f)
        elif key in _RUN_TEXT:
            values[key] = f.text(key)
        elif key in _RUN_INTEGERS:
            values[key] = f.integer(key)
        else:
            values[key] = f.number(key, optional=key in _RUN_OPTIONAL)
    for key in ("shortest_path_m", "shortest_path_final_m"):
        if key in values and values[key] is None:
            values[key] = math.inf
    return RunMetrics(**values)
