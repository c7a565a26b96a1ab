"""What every result document shares: checked fields, the schema check, the JSON layout."""

from __future__ import annotations

import json
from dataclasses import MISSING, fields
from pathlib import Path
from typing import Any, ClassVar, TypeVar

from hybridnav.errors import HybridNavError
from hybridnav.io.files import atomic_write_text, read_json_object

T = TypeVar("T")
Provenance = dict[str, Any]
"""``config_yaml``, ``seed``, ``hybridnav_version``, ``git_commit``, ``created_utc``."""
PROVENANCE_KEYS = ("config_yaml", "seed", "hybridnav_version", "git_commit", "created_utc")


def epsilon_key(epsilon_m: float) -> str:
    """How an epsilon [m] names its entry in a document: ``0.005`` -> ``"0.005"``."""
    return f"{epsilon_m:g}"


def dumps(doc: dict[str, Any]) -> str:
    return json.dumps(doc, indent=2, allow_nan=False) + "\n"


class Fields:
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

    def nested(self, key: str) -> Fields:
        return Fields(self.mapping(key), self.path, f"{self.prefix}{key}.")


def checked_schema(path: Path | str, doc: dict[str, Any], schema: str, version: int) -> None:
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


def provenance_of(f: Fields) -> Provenance:
    return {key: f.get(key) for key in PROVENANCE_KEYS}


def plain_row(kind: type[T], row: object, path: Path | str, where: str) -> T:
    """A dataclass of plain fields from a JSON object: every field present but those with a
    default, which a document from before they existed lacks."""
    if not isinstance(row, dict):
        raise HybridNavError(f"{path}: {where}: must be an object")
    specs = fields(kind)  # type: ignore[arg-type]
    required = [s.name for s in specs if s.default is MISSING and s.default_factory is MISSING]
    missing = [n for n in required if n not in row]
    if missing:
        raise HybridNavError(f"{path}: {where}.{missing[0]}: missing")
    return kind(**{s.name: row[s.name] for s in specs if s.name in row})


class Document:
    """What each document type shares: its schema, its atomic writer and its checked opening.

    A subclass is a frozen dataclass with ``SCHEMA``, ``VERSION`` and ``to_dict``, and reads
    itself in ``read`` from :meth:`open_fields`.
    """

    __slots__ = ()
    SCHEMA: ClassVar[str]
    VERSION: ClassVar[int]

    def to_dict(self) -> dict[str, Any]:
        """The document as JSON data, in its documented key order."""
        raise NotImplementedError

    def write(self, path: str | Path, *, parents: bool = True) -> Path:
        """Write the document atomically (a failure is a :class:`~hybridnav.errors.WriteError`).

        ``parents``: make missing parent folders; with False, a missing folder is an error.
        """
        return atomic_write_text(path, dumps(self.to_dict()), parents=parents)

    @classmethod
    def open_fields(cls, path: str | Path) -> Fields:
        """The fields of the JSON file at ``path``, its schema and version checked."""
        doc = read_json_object(path)
        checked_schema(path, doc, cls.SCHEMA, cls.VERSION)
        return Fields(doc, path)
