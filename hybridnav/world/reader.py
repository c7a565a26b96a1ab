"""Reading a YAML file field by field, with one-line errors naming the file and field path.

:func:`load_yaml` parses with :class:`StrictLoader`: PyYAML's safe loader (libyaml's C parser
when PyYAML was built with it) that also rejects a key given twice in one mapping (plain PyYAML
lets the second silently win), reads ``1e-3`` as a number, and refuses a document whose aliases
expand past a bound (a "billion laughs" file) or nest too deep.
:class:`FieldReader` walks a mapping with a field-path prefix (``walls[2].thickness_m``) and
offers typed getters, so every section of a file is parsed in a few uniform lines.  Every value
a message shows goes through :func:`show`, which renders at most :data:`SHOW_CHARS` characters
whatever the value's size.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable, Iterator, Mapping, Set
from typing import Any

import numpy as np
import yaml
from yaml.constructor import ConstructorError, SafeConstructor
from yaml.resolver import Resolver

from hybridnav.errors import HybridNavError, closest
from hybridnav.signals import FloatArray

REQUIRED: Any = object()
"""Default of a getter whose field must be present."""

SHOW_CHARS = 80
"""The most characters of a value that an error message shows."""

MAX_YAML_DEPTH = 32
"""The deepest nesting of lists and mappings a file may have (a world file needs 6)."""


class _Rules(SafeConstructor, Resolver):
    """What both loaders add to PyYAML's safe loader (first among their bases)."""

    def __init__(self, stream: str) -> None:
        self._plain_tags: dict[str, str] = {}
        super().__init__(stream)  # type: ignore[call-arg]  # the loader's, which takes the text

    def resolve(self, kind: type[yaml.Node], value: str, implicit: tuple[bool, bool]) -> str:
        """The tag of a scalar; a plain one's depends on its text alone (this loader has no
        path resolvers), and a world file repeats its keys and numbers: one regex search per
        distinct text instead of one per scalar."""
        resolve: Callable[..., str] = super().resolve  # untyped in types-PyYAML
        if kind is yaml.ScalarNode and implicit[0]:
            tag = self._plain_tags.get(value)
            if tag is None:
                tag = self._plain_tags[value] = resolve(kind, value, implicit)
            return tag
        return resolve(kind, value, implicit)

    def construct_object(self, node: yaml.Node, deep: bool = False) -> Any:
        """A value, or a YAML error at its line (``!!bool maybe``, ``2002-13-01``, an integer of
        5000 digits), where PyYAML raises a plain ``ValueError`` or ``KeyError``."""
        try:
            return super().construct_object(node, deep=deep)
        except (ValueError, KeyError, OverflowError) as err:
            kind = node.tag.rsplit(":", 1)[-1]
            problem = f"cannot read {show(node.value)} as {kind} ({_cut(str(err))})"
            raise ConstructorError(problem=problem, problem_mark=node.start_mark) from None


class PyStrictLoader(_Rules, yaml.SafeLoader):
    """Safe YAML that rejects duplicate keys and reads ``1e-3`` as a number, not a string."""

    _depth = 0

    def compose_node(self, parent: yaml.Node | None, index: int) -> yaml.Node | None:
        """The next node; past :data:`MAX_YAML_DEPTH` levels, :class:`_TooDeep` (this composer
        recurses per level, and stopping at Python's recursion limit takes seconds)."""
        self._depth += 1
        try:
            if self._depth > MAX_YAML_DEPTH:
                peek: Callable[[], Any] = self.peek_event  # untyped in types-PyYAML
                raise _TooDeep(peek().start_mark.line + 1)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


class _TooDeep(Exception):
    """Nesting past :data:`MAX_YAML_DEPTH`, at a line (1-based)."""

    def __init__(self, line: int) -> None:
        super().__init__(line)
        self.line = line


if yaml.__with_libyaml__:

    class CStrictLoader(_Rules, yaml.CSafeLoader):
        """:class:`PyStrictLoader` on libyaml's C parser: the same rules, many times faster.

        ``CSafeLoader`` is the C scanner, parser and composer under PyYAML's own safe
        constructor and resolver, so it builds exactly the types ``SafeLoader`` does (no
        ``!!python/...`` objects).
        """

    StrictLoader: type[PyStrictLoader] | type[CStrictLoader] = CStrictLoader
else:  # pragma: no cover - PyYAML built without libyaml
    StrictLoader = PyStrictLoader
"""The loader :func:`load_yaml` uses: the C one when PyYAML has libyaml, else the Python one."""


def _unique_mapping(
    loader: yaml.SafeLoader | yaml.CSafeLoader, node: yaml.MappingNode
) -> Iterator[dict[Any, Any]]:
    # a generator, as SafeConstructor's own mapping constructor: nested mappings are then built
    # one after another instead of recursively, and a recursive alias still gets its object
    data: dict[Any, Any] = {}
    yield data
    seen: set[Any] = set()
    for key_node, _ in node.value:
        if key_node.tag == _MERGE:
            continue  # `<<: *defaults` keys may be overridden on purpose
        key = loader.construct_object(key_node)
        # a second `walls:` would otherwise silently replace the first
        if isinstance(key, str) and key in seen:
            raise _duplicate(key, key_node)
        if isinstance(key, str):
            seen.add(key)
    data.update(loader.construct_mapping(node))


def _duplicate(key: str, node: yaml.Node) -> yaml.MarkedYAMLError:
    return yaml.MarkedYAMLError(problem=f"duplicate key {show(key)}", problem_mark=node.start_mark)


_EXPONENT_FLOAT = re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$")
for _loader in {PyStrictLoader, StrictLoader}:
    _loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _unique_mapping)
    # YAML 1.1 needs a dot in a float; SI files are full of 1e-3
    _loader.add_implicit_resolver("tag:yaml.org,2002:float", _EXPONENT_FLOAT, list("-+0123456789"))


def load_yaml(text: str, source: str, max_values: int, loader: type[_Rules] | None = None) -> Any:
    """Parse ``text`` with :data:`StrictLoader` (or ``loader``): the document's Python value.

    Aliases and merge keys work: an anchored value is built once and shared by its aliases.
    But a document whose values, counted with every alias expanded, number more than
    ``max_values`` is refused before anything is built, and so is one nested deeper than
    :data:`MAX_YAML_DEPTH` or whose alias contains itself.

    Raises:
        HybridNavError: ``<source>: line <n>: malformed YAML (<problem>)`` for a YAML error
            (``top level`` when the error has no line); ``<source>: line <n>: ...`` naming the
            bound for a document past one.
    """
    parser: Any = None
    try:
        parser = (loader or StrictLoader)(text)  # the Python one checks the characters here
        node = parser.get_single_node()
        if node is None:
            return None
        try:
            data, count = _build_plain(parser, node)
        except _NotPlain:
            _check_expansion(node, source, max_values)
            return parser.construct_document(node)
        if count > max_values:
            _count_expanded(node, source, max_values)
        return data
    except _TooDeep as err:
        raise HybridNavError(
            f"{source}: line {err.line}: YAML nested deeper than {MAX_YAML_DEPTH} levels"
        ) from None
    except yaml.YAMLError as err:
        where, problem = _where_and_problem(err, text)
        raise HybridNavError(f"{source}: {where}: malformed YAML ({problem})") from None
    except RecursionError:  # pragma: no cover - every recursion is bounded above; a safety net
        raise HybridNavError(
            f"{source}: top level: YAML nested deeper than {MAX_YAML_DEPTH} levels"
        ) from None
    finally:
        if parser is not None:
            parser.dispose()


def _where_and_problem(err: yaml.YAMLError, text: str) -> tuple[str, str]:
    """``("line <n>" or "top level", what is wrong)`` of a YAML error, on one line."""
    if isinstance(err, yaml.reader.ReaderError) and isinstance(err.character, int):
        # a character YAML refuses (a NUL, a control character); the C and Python readers
        # count its position differently, but it is the first of its kind in the text
        index = text.find(chr(err.character))
        where = f"line {text.count(chr(10), 0, index) + 1}" if index >= 0 else "top level"
        return where, f"character #x{err.character:04x}: {err.reason}"
    mark = getattr(err, "problem_mark", None)
    where = f"line {mark.line + 1}" if mark is not None else "top level"
    problem = " ".join(str(getattr(err, "problem", None) or err).split())
    return where, _cut(problem, 3 * SHOW_CHARS)  # it may quote an alias or a tag of any length


_CORE = "tag:yaml.org,2002:"
_STR, _INT, _FLOAT, _NULL = _CORE + "str", _CORE + "int", _CORE + "float", _CORE + "null"
_SEQ, _MAP, _MERGE = _CORE + "seq", _CORE + "map", _CORE + "merge"


class _NotPlain(Exception):
    """The document uses what only PyYAML's constructor builds: an alias, a merge key, a tag
    beyond str/int/float/bool/null/seq/map, a key that is not a scalar, or deep nesting."""


def _build_plain(loader: _Rules, root: yaml.Node) -> tuple[Any, int]:
    """The value of a plain document and its number of nodes, built straight from the nodes.

    What ``construct_document`` builds, the same values and the same duplicate-key error, in a
    quarter of the time: no memo, no generators, a fast path for decimal numbers (others, and
    booleans, go through the constructor).  Recursive, which :data:`MAX_YAML_DEPTH` keeps
    shallow.

    Raises:
        _NotPlain: the document needs ``construct_document`` (and the alias checks).
    """
    seen: set[int] = set()

    def build(node: yaml.Node, depth: int) -> Any:
        if id(node) in seen or depth > MAX_YAML_DEPTH:
            raise _NotPlain
        seen.add(id(node))
        tag, kind = node.tag, type(node)
        if kind is yaml.ScalarNode:
            return _plain_scalar(loader, node)
        if kind is yaml.SequenceNode and tag == _SEQ:
            return [build(child, depth + 1) for child in node.value]
        if kind is yaml.MappingNode and tag == _MAP:
            keys, names = [], set()
            for key_node, _ in node.value:
                if type(key_node) is not yaml.ScalarNode or key_node.tag == _MERGE:
                    raise _NotPlain
                key = build(key_node, depth + 1)
                if isinstance(key, str):
                    if key in names:
                        raise _duplicate(key, key_node)
                    names.add(key)
                keys.append(key)
            return {
                key: build(value_node, depth + 1)
                for key, (_, value_node) in zip(keys, node.value, strict=True)
            }
        raise _NotPlain

    return build(root, 1), len(seen)


def _plain_scalar(loader: _Rules, node: yaml.Node) -> Any:
    """A scalar's value, as the loader's constructor would build it."""
    tag, value = node.tag, node.value
    if tag == _STR:
        return value
    if tag == _FLOAT:
        try:
            return float(value)  # whatever float() reads, SafeConstructor reads alike
        except ValueError:
            pass  # 1__0.5, .inf, 1:30.0: the constructor's own rules
    elif tag == _INT and value.isascii() and value.isdigit() and value[0] != "0":
        if len(value) < 4000:  # Python's limit for int() of text is 4300 digits
            return int(value)
    elif tag == _NULL:
        return None
    return loader.construct_object(node)


def _check_expansion(root: yaml.Node, source: str, max_values: int) -> None:
    """Refuse a composed document nested too deep, or holding more than ``max_values`` values
    with every alias expanded (without expanding: the composer shares one node between an
    anchor and its aliases).

    One quick pass counts the nodes; only a document that shares a node (has an alias) or is
    over the bound needs :func:`_count_expanded`, which names the value at fault.
    """
    seen: set[int] = set()
    stack = [(root, 1)]
    while stack:
        node, depth = stack.pop()
        if id(node) in seen:
            break  # an alias
        seen.add(id(node))
        if depth > MAX_YAML_DEPTH:
            raise HybridNavError(
                f"{source}: line {node.start_mark.line + 1}: YAML nested deeper than "
                f"{MAX_YAML_DEPTH} levels"
            )
        if isinstance(node, yaml.MappingNode):
            stack.extend((child, depth + 1) for pair in node.value for child in pair)
        elif isinstance(node, yaml.SequenceNode):
            stack.extend((child, depth + 1) for child in node.value)
    else:
        if len(seen) <= max_values:
            return
    _count_expanded(root, source, max_values)


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [child for pair in node.value for child in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def _count_expanded(root: yaml.Node, source: str, max_values: int) -> None:
    """The expanded size of every distinct node, children first: 1 + its children's sizes.

    Raises:
        HybridNavError: at the first node past ``max_values`` (so the innermost such value),
            at an alias inside its own anchor's value, or nested past :data:`MAX_YAML_DEPTH`.
    """
    sizes: dict[int, int] = {}
    open_nodes: set[int] = set()
    stack: list[tuple[yaml.Node, int, bool]] = [(root, 1, False)]
    while stack:
        node, depth, finished = stack.pop()
        key = id(node)
        where = f"{source}: line {node.start_mark.line + 1}"
        if finished:
            open_nodes.discard(key)
            size = 1 + sum(sizes[id(child)] for child in _children(node))
            if size > max_values:
                raise HybridNavError(
                    f"{where}: this value holds more than {max_values} values with its YAML "
                    "aliases expanded, the most a file may hold (see Limits in docs/worlds.md)"
                )
            sizes[key] = size
            continue
        if key in sizes:
            continue  # an alias of a node already counted
        if key in open_nodes:
            raise HybridNavError(f"{where}: a YAML alias inside the value it refers to")
        if depth > MAX_YAML_DEPTH:
            raise HybridNavError(f"{where}: YAML nested deeper than {MAX_YAML_DEPTH} levels")
        open_nodes.add(key)
        stack.append((node, depth, True))
        stack.extend((child, depth + 1, False) for child in reversed(_children(node)))


def _cut(text: str, limit: int = SHOW_CHARS) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def show(value: Any, limit: int = SHOW_CHARS) -> str:
    """A value as the user wrote it, in at most ``limit`` characters however big it is.

    Only as much of a list as fits is rendered, so a value of a million items (or a recursive
    one) costs no more than a short one.
    """
    return _cut(_render(value, limit + 1), limit)


def _render(value: Any, budget: int) -> str:
    """``value`` as text, stopping once ``budget`` characters are reached."""
    if value is None:
        return "null"
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, float | np.floating):
        return repr(float(value))
    if isinstance(value, str):
        return repr(value[:budget])
    if isinstance(value, Mapping):
        return "a mapping"
    if isinstance(value, int | np.integer):
        digits = int(value).bit_length() * 0.30103
        return str(int(value)) if digits < 1000 else f"an integer of about {digits:.0f} digits"
    if isinstance(value, np.ndarray) and value.ndim == 0:
        return _render(value.item(), budget)
    if isinstance(value, bytes | bytearray):
        return repr(bytes(value[:budget]))
    if isinstance(value, list | tuple | np.ndarray | Set):
        opening, closing = ("{", "}") if isinstance(value, Set) else ("[", "]")
        parts: list[str] = []
        used = 1
        for item in value:
            if used > budget:
                break
            parts.append(_render(item, budget - used))
            used += len(parts[-1]) + 2
        return opening + ", ".join(parts) + closing
    return str(value)[:budget]


def key_text(key: Any) -> str:
    """A mapping key for a field path: as it is if short and printable, else cut like
    :func:`show`."""
    plain = isinstance(key, str) and key.isprintable()
    return _cut(key if plain else _render(key, SHOW_CHARS + 1))


def suggest(word: Any, choices: Iterable[str]) -> str:
    """:func:`closest`'s hint for a string of reasonable length, else ``""`` (difflib's
    cost grows with the length of the word, and no long word is a typo of a key)."""
    return closest(word, choices) if isinstance(word, str) and len(word) <= SHOW_CHARS else ""


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def is_finite_number(value: Any) -> bool:
    """An int or float (not a bool), finite: an integer of 400 digits is not a float either."""
    if not _is_number(value):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # an int past the float range
        return False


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
                    message = f"not used by {kind} (it takes {', '.join(allowed)})"
                    raise self.error(message, key_text(key))
                hint = suggest(key, allowed) or f" (expected one of {', '.join(allowed)})"
                raise self.error(f"unknown key{hint}", key_text(key))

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
            return is_finite_number(v) and low < v <= high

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
            hint = suggest(value, choices)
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
    if not isinstance(value, list | tuple) or len(value) != 2:
        return False
    x, y = value
    return is_finite_number(x) and is_finite_number(y) and (not positive or (x > 0 and y > 0))
