"""``job_status.json``: how a Hydra job ended."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, ClassVar

from hybridnav.errors import HybridNavError
from hybridnav.io.metrics.fields import Document


@dataclass(frozen=True, slots=True)
class JobStatus(Document):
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

    @classmethod
    def read(cls, path: str | Path) -> JobStatus:
        """Read and check a ``job_status.json``."""
        f = cls.open_fields(path)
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
