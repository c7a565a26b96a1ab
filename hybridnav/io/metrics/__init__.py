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

from hybridnav.io.metrics.fields import PROVENANCE_KEYS, Provenance, epsilon_key
from hybridnav.io.metrics.jobs import JobStatus
from hybridnav.io.metrics.reproduction import (
    PaperRow,
    ReachingSummary,
    Reproduction,
    ScenarioResult,
)
from hybridnav.io.metrics.robustness import RobustnessDoc, RobustnessRow
from hybridnav.io.metrics.run import RunDocument, run_metrics_of
from hybridnav.io.metrics.training import ReachingFigures, TrainingMetrics, TrialFigures

__all__ = [
    "PROVENANCE_KEYS",
    "JobStatus",
    "PaperRow",
    "Provenance",
    "ReachingFigures",
    "ReachingSummary",
    "Reproduction",
    "RobustnessDoc",
    "RobustnessRow",
    "RunDocument",
    "ScenarioResult",
    "TrainingMetrics",
    "TrialFigures",
    "epsilon_key",
    "run_metrics_of",
]
