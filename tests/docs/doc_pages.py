"""The README's and the documentation pages' fenced blocks, with the test directives before them.

A directive is an HTML comment on its own line right before a block (blank lines and other
directives may come between): ``<!-- test: append train,eval protocol=smoke -->``.  Blocks
inside a generated region (``<!-- generated: ... -->`` ... ``<!-- /generated -->``) are copies
of files tested elsewhere and are left out.  ``docs/development.md`` lists the directives.
"""

from __future__ import annotations

import re
import shlex
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DIRECTIVE = re.compile(r"^<!-- test: (?P<body>.*?) -->\s*$")
FENCE = re.compile(r"^(?P<fence>`{3,})(?P<info>[^`]*)$")
GENERATED = re.compile(r"(?<!`)<!-- generated: .*? -->(?P<body>.*?)<!-- /generated -->", re.S)
KNOWN = {
    "append", "replace", "compose", "env", "before", "in-repo", "install", "ci", "write",
    "requires",
}  # fmt: skip


@dataclass(frozen=True)
class Directive:
    """One ``<!-- test: NAME ARGS -->``: its name and its shell-split arguments."""

    name: str
    args: tuple[str, ...]


@dataclass
class Block:
    """A fenced block of a page: its language, its text, where it starts, its directives."""

    page: Path
    line: int
    lang: str
    text: str
    directives: list[Directive] = field(default_factory=list)

    @property
    def where(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"

    def has(self, name: str) -> bool:
        return any(d.name == name for d in self.directives)

    def get(self, name: str) -> list[Directive]:
        return [d for d in self.directives if d.name == name]


def pages() -> list[Path]:
    """README.md and every page of docs/."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def _generated_lines(text: str) -> set[int]:
    """The (1-based) line numbers inside generated regions."""
    inside: set[int] = set()
    for m in GENERATED.finditer(text):
        first = text.count("\n", 0, m.start("body")) + 1
        last = text.count("\n", 0, m.end("body")) + 1
        inside.update(range(first, last + 1))
    return inside


def parse_directive(body: str, where: str) -> Directive:
    words = shlex.split(body)
    if not words or words[0] not in KNOWN:
        raise ValueError(f"{where}: unknown test directive {body!r}; known: {sorted(KNOWN)}")
    return Directive(words[0], tuple(words[1:]))


def blocks(page: Path) -> list[Block]:
    """Every fenced block of ``page`` outside generated regions, in order."""
    text = page.read_text()
    lines = text.split("\n")
    skip = _generated_lines(text)
    found: list[Block] = []
    pending: list[Directive] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        m = DIRECTIVE.match(line)
        if m:
            pending.append(parse_directive(m.group("body"), f"{page}:{i + 1}"))
            i += 1
            continue
        fence = FENCE.match(line)
        if fence:
            closing = fence.group("fence")
            j = i + 1
            while j < len(lines) and lines[j].rstrip() != closing:
                j += 1
            if i + 1 not in skip:
                info = fence.group("info").strip().split()
                found.append(
                    Block(page, i + 1, info[0] if info else "", "\n".join(lines[i + 1 : j]) + "\n",
                          pending)
                )  # fmt: skip
            pending = []
            i = j + 1
            continue
        if line.strip() and not line.lstrip().startswith("<!--"):
            pending = []  # a directive applies only to the block right after it
        i += 1
    return found


def logical_lines(script: str) -> list[str]:
    """A shell script's lines with backslash continuations joined."""
    return script.replace("\\\n", " ").splitlines()
