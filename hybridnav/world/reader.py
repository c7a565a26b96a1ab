"""Reading a YAML file field by field, with one-line errors naming the file and field path.

:class:`StrictLoader` is PyYAML's safe loader that also rejects a key given twice in one
mapping (plain PyYAML lets the second silently win) and reads ``1e-3`` as a number.
:class:`FieldReader` walks a mapping with a field-path prefix (``walls[2].thickness_m``) and
offers typed getters, so every section of a file is parsed in a few uniform lines.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np
import yaml

from hybridnav.errors import HybridNavError, closest
from hybridnav.signals import FloatArray

REQUIRED: Any = object()
"""Default of a getter whose field must be present."""


class StrictLoader(yaml.SafeLoader):
    """Safe YAML that rejects duplicate keys and reads ``1e-3`` as a number, not a string."""


def _unique_mapping(loader: StrictLoader, node: yaml.MappingNode) -> dict[Any, Any]:
    seen: set[Any] = set()
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":
            continue  # `<<: *defaults` keys may be overridden on purpose
        key = loader.construct_object(key_node)
        # a second `walls:` would otherwise silently replace the first
        if isinstance(key, str) and key in seen:
            raise yaml.MarkedYAMLError(
                problem=f"duplicate key {key!r}", problem_mark=key_node.start_mark
            )
        if isinstance(key, str):
            seen.add(key)
    return loader.construct_mapping(node)


StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _unique_mapping)
# YAML 1.1 needs a dot in a float; SI files are full of 1e-3
StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def show(value: Any) -> str:
    """A value as the user wrote it, short enough for a one-line message."""
    if value is None:
        text = "null"
    elif isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, float | np.floating):
        text = repr(float(value))
    elif isinstance(value, str):
        text = repr(value)
    elif isinstance(value, Mapping):
        text = "a mapping"
    elif isinstance(value, list | tuple | np.ndarray):
        text = "[" + ", ".join(show(v) for v in value) + "]"
    else:
        text = str(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


class FieldReader:
    """One mapping of a world file, with the field path that prefixes its error messages."""

    def __init__(self, data: Any, path: str, source: str) -> None:
        self.path, self.source = path, source
        if not isinstance(data, Mapping):
            raise self.error(f"expected a mapping, got {show(data)}")
        self.data: Mapping[Any, Any] = data

    def __contains__(self, key: str) -> bool:
        return key in self.data

    def field(self, key: str | None) -> str:
        """The field path of ``key`` (of this mapping itself for ``None``)."""
        if key is None:
            return self.path or "top level"
        return f"{self.path}.{key}" if self.path else key

    def error(self, message: str, key: str | None = None) -> HybridNavError:
        """The one-line error for ``key``."""
        return HybridNavError(f"{self.source}: {self.field(key)}: {message}")

    def check_keys(self, allowed: Iterable[str], kind: str = "") -> None:
        """Reject keys outside ``allowed``; ``kind`` says whose keys they are (e.g. a box)."""
        allowed = tuple(allowed)
        for key in self.data:
            if key not in allowed:
                if kind:
                    raise self.error(f"not used by {kind} (it takes {', '.join(allowed)})", key)
                hint = closest(str(key), allowed) or f" (expected one of {', '.join(allowed)})"
                raise self.error(f"unknown key{hint}", str(key))

    def _get(self, key: str, default: Any, expected: str, ok: Callable[[Any], bool]) -> Any:
        """The value at ``key`` if ``ok`` accepts it, else ``default`` if the key is absent."""
        if key not in self.data:
            if default is REQUIRED:
                raise self.error(f"missing required field (expected {expected})", key)
            return default
        value = self.data[key]
        if not ok(value):
            raise self.error(f"expected {expected}, got {show(value)}", key)
        return value

    def number(
        self, key: str, default: Any = REQUIRED, *, positive: bool = False, unit: bool = False
    ) -> float:
        """A finite number; ``positive``: > 0; ``unit``: in (0, 1] (a reflectance)."""
        expected = "a reflectance in (0, 1]" if unit else "a finite number"
        expected += " > 0" if positive and not unit else ""
        low = 0.0 if positive or unit else -math.inf
        high = 1.0 if unit else math.inf

        def ok(v: Any) -> bool:
            return _is_number(v) and math.isfinite(v) and low < v <= high

        return float(self._get(key, default, expected, ok))

    def integer(self, key: str, default: Any = REQUIRED, *, expected: str = "an integer") -> int:
        """An integer (not a float, not a boolean)."""
        return int(self._get(key, default, expected, lambda v: type(v) is int))

    def boolean(self, key: str, default: Any = REQUIRED) -> bool:
        """``true`` or ``false``."""
        return bool(self._get(key, default, "true or false", lambda v: isinstance(v, bool)))

    def string(self, key: str, default: Any = REQUIRED) -> str:
        """A non-empty string."""
        return str(self._get(key, default, "a non-empty string", _is_text))

    def choice(self, key: str, choices: tuple[str, ...], default: Any = REQUIRED) -> str:
        """One of ``choices`` (the message suggests the nearest)."""
        expected = "one of " + ", ".join(repr(c) for c in choices)
        value = self._get(key, default, expected, lambda v: True)
        if value not in choices:
            hint = closest(str(value), choices)
            raise self.error(f"expected {expected}, got {show(value)}{hint}", key)
        return str(value)

    def point(self, key: str, default: Any = REQUIRED, *, positive: bool = False) -> FloatArray:
        """Exactly two finite numbers ``[x, y]`` (each > 0 for a ``positive`` size)."""
        expected = "a size [w, h] of 2 finite numbers > 0" if positive else "a point [x, y]"
        expected += "" if positive else " of 2 finite numbers"
        value = self._get(key, default, expected, lambda v: _is_point(v, positive))
        return np.asarray(value, dtype=np.float64).reshape(2)

    def points(self, key: str, default: Any = REQUIRED, *, minimum: int = 0) -> FloatArray:
        """A list of at least ``minimum`` points ``[[x, y], ...]``, as ``(N, 2)``."""

        def ok(v: Any) -> bool:
            return isinstance(v, list) and len(v) >= minimum and all(_is_point(p) for p in v)

        expected = f"a list of at least {minimum} points [x, y]" if minimum else "a list of points"
        return np.asarray(self._get(key, default, expected, ok), dtype=np.float64).reshape(-1, 2)

    def child(self, key: str) -> FieldReader:
        """The required mapping at ``key``."""
        value = self._get(key, REQUIRED, "a mapping", lambda v: True)
        return FieldReader(value, self.field(key), self.source)

    def items(self, key: str) -> list[FieldReader]:
        """The optional list of mappings at ``key`` (absent or null: none)."""
        value = self._get(key, [], "a list", lambda v: v is None or isinstance(v, list)) or []
        return [FieldReader(v, f"{self.field(key)}[{i}]", self.source) for i, v in enumerate(value)]


def _is_text(value: Any) -> bool:
    return isinstance(value, str) and value != ""


def _is_point(value: Any, positive: bool = False) -> bool:
    return (
        isinstance(value, list | tuple)
        and len(value) == 2
        and all(_is_number(v) and math.isfinite(v) and (v > 0 or not positive) for v in value)
    )
