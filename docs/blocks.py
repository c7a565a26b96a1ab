"""The generated blocks of the README and the documentation pages: numbers come from files.

A generated block is the text between two HTML comments::

    <!-- generated: paper-table -->
    ...rendered from results/paper/metrics.json...
    <!-- /generated -->

and a generated value is the same thing inside a line, ``E is <!-- generated: value paper
reaching/indirect/E_mm fmt=.2f -->1.38<!-- /generated --> mm``.  The comment names a renderer
and its arguments; the renderer reads a result file (``results/paper/``, ``results/pybullet/``,
``results/benchmarks/<script>.jsonl``), a conf file or the code, and returns the text.  A result
file that is not there yet renders as "(not yet measured: run ...)", naming what makes it.
A value must not begin a line (Markdown would end the paragraph at the comment): the check
refuses one that does.

    python docs/blocks.py            # rewrite every block of README.md and docs/**/*.md in place
    python docs/blocks.py --check    # exit 1, naming each block whose text is stale
    python docs/blocks.py --list     # every block and the file it comes from

Renderers reuse the project's own code where it exists (``paper_table``, ``scenario_table``,
``markdown_table`` of the robustness sweep, ``parity_table``, the typed documents of
``hybridnav.io.metrics``), so a table here says exactly what the verb that wrote it says.
"""

from __future__ import annotations

import argparse
import fnmatch
import json
import math
import re
import shlex
import sys
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PAPER = "results/paper/metrics.json"
BENCHMARKS = "results/benchmarks"
BLOCK = re.compile(r"(?<!`)<!-- generated: (?P<spec>.*?) -->(?P<body>.*?)<!-- /generated -->", re.S)
"""A generated block (not one quoted in inline code: `<!-- generated: ... -->`)."""


class Missing(Exception):
    """A source file is not there yet; the message says what makes it."""


Renderer = Callable[[list[str], dict[str, str]], str]
RENDERERS: dict[str, Renderer] = {}
SOURCES: dict[str, Callable[[list[str], dict[str, str]], list[str]]] = {}


def renderer(
    name: str, sources: Callable[[list[str], dict[str, str]], list[str]] | None = None
) -> Callable[[Renderer], Renderer]:
    """Register a renderer under ``name`` (and what it reads, for ``--list``)."""

    def register(fn: Renderer) -> Renderer:
        RENDERERS[name] = fn
        if sources is not None:
            SOURCES[name] = sources
        return fn

    return register


# -- reading sources ------------------------------------------------------------------------------


def pages() -> list[Path]:
    """README.md and every page of docs/, in a stable order."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def source_path(ref: str) -> Path:
    """``paper`` (the reproduction), ``bench:SCRIPT`` (a benchmark's JSON lines) or a path."""
    if ref == "paper":
        return ROOT / PAPER
    if ref.startswith("bench:"):
        return ROOT / BENCHMARKS / f"{ref.removeprefix('bench:')}.jsonl"
    return ROOT / ref


def make_hint(ref: str, opts: dict[str, str]) -> str:
    """The command that makes a missing source."""
    if "make" in opts:
        return opts["make"]
    if ref == "paper" or ref.startswith("results/paper"):
        return "hnav reproduce"
    if ref.startswith("bench:"):
        script = ref.removeprefix("bench:")
        return f"python benchmarks/{script}.py --out {BENCHMARKS}/{script}.jsonl"
    if ref.startswith("results/pybullet"):
        return "python benchmarks/pybullet_results.py"
    if ref.startswith("results/compare"):
        return "make compare"
    return f"what writes {ref}"


def require(ref: str, opts: dict[str, str]) -> Path:
    """The source file ``ref`` names, or :class:`Missing` saying what makes it."""
    path = source_path(ref)
    if not path.exists():
        raise Missing(f"(not yet measured: run `{make_hint(ref, opts)}`)")
    return path


def bench_rows(script: str, opts: dict[str, str]) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """A benchmark file's figures and its ``run`` line (machine, commit, date)."""
    path = require(f"bench:{script}", opts)
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    run = next((r for r in rows if r.get("name") == "run"), {})
    return [r for r in rows if r.get("name") != "run"], run


def json_source(ref: str, opts: dict[str, str]) -> Any:
    """A JSON document, or a benchmark's rows as ``{name: row}``."""
    if ref.startswith("bench:"):
        rows, run = bench_rows(ref.removeprefix("bench:"), opts)
        return {**{r["name"]: r for r in rows}, "run": run}
    path = require(ref, opts)
    if path.is_dir():
        path = path / "metrics.json"
        if not path.exists():
            raise Missing(f"(not yet measured: run `{make_hint(ref, opts)}`)")
    return json.loads(path.read_text())


def lookup(doc: Any, pointer: str, where: str) -> Any:
    """``a/b/0/c`` into a JSON document (keys may hold dots: ``reach_probability/0.025``);
    ``[key=value,...]`` picks the first list item with those values."""
    value = doc
    for part in pointer.split("/"):
        if isinstance(value, list) and part.startswith("["):
            wanted = dict(kv.split("=", 1) for kv in part.strip("[]").split(","))
            matches = [v for v in value if all(str(v.get(k)) == w for k, w in wanted.items())]
            if not matches:
                raise KeyError(f"{where}: no item {part} in {pointer!r}")
            value = matches[0]
        elif isinstance(value, list):
            value = value[int(part)]
        elif isinstance(value, dict) and part in value:
            value = value[part]
        else:
            raise KeyError(f"{where}: no {pointer!r} (stopped at {part!r})")
    return value


def number(value: Any, spec: str) -> str:
    """A value in a format spec; ``None`` is a dash."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    if spec:
        return format(value, spec)
    return str(value)


def table(header: list[str], rows: Iterable[list[str]]) -> str:
    """Markdown table lines."""
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def measured_line(run: dict[str, Any], script: str) -> str:
    """Where and when a benchmark file was measured."""
    if not run:
        return f"Measured by `benchmarks/{script}.py`."
    argv = " ".join(
        str(Path(a).relative_to(ROOT)) if a.startswith(f"{ROOT}/") else a
        for a in run.get("argv") or []
    )
    command = f"python benchmarks/{script}.py {argv}".strip()
    commit = str(run.get("commit", "unknown"))[:8]
    return (
        f"Measured by `{command}` on {run.get('cpus', '?')} core(s), Python "
        f"{run.get('python', '?')}, commit `{commit}`, {run.get('date_utc', '?')}."
    )


# -- the reproduction (results/paper/) -----------------------------------------------------------


def reproduction() -> Any:
    from hybridnav.io.metrics import Reproduction

    return Reproduction.read(require("paper", {}))


def relink(text: str, prefix: str) -> str:
    """Prefix every relative Markdown link and image target with ``prefix``."""
    if not prefix:
        return text

    def fix(match: re.Match[str]) -> str:
        target = match.group(2)
        if re.match(r"^[a-z]+:|^/|^#", target):
            return match.group(0)
        return f"{match.group(1)}({prefix}{target})"

    return re.sub(r"(!?\[[^\]]*\])\(([^)\s]+)\)", fix, text)


@renderer("paper-table", lambda a, o: [PAPER])
def paper_table(args: list[str], opts: dict[str, str]) -> str:
    """The paper's §3.1 figures beside the measured ones (REPORT.md's first table)."""
    from hybridnav.app.paper_report import paper_table

    return "\n".join(paper_table(reproduction()))


@renderer("scenario-table", lambda a, o: [PAPER])
def scenario_table(args: list[str], opts: dict[str, str]) -> str:
    """The §3.2 scenarios of the reproduction; ``links=`` prefixes the figure links."""
    from hybridnav.app.paper_report import scenario_table

    return relink("\n".join(scenario_table(reproduction())), opts.get("links", ""))


@renderer("include", lambda a, o: [a[0]])
def include(args: list[str], opts: dict[str, str]) -> str:
    """A file's text: ``lang=`` fences it; ``from=``/``to=`` (regexes) cut it; ``shift=N``
    demotes Markdown headings; ``drop-title`` drops a leading ``# title``; ``links=``
    prefixes relative links."""
    path = require(args[0], opts)
    text = path.read_text()
    lines = text.splitlines()
    if "from" in opts:
        start = next(i for i, line in enumerate(lines) if re.search(opts["from"], line))
        lines = lines[start:]
    if "to" in opts:
        end = next(i for i, line in enumerate(lines) if re.search(opts["to"], line))
        lines = lines[: end + 1]
    if "drop-title" in opts and lines and lines[0].startswith("# "):
        lines = lines[1:]
        while lines and not lines[0].strip():
            lines = lines[1:]
    if "lang" in opts:
        fence = "````" if any(line.startswith("```") for line in lines) else "```"
        return "\n".join([f"{fence}{opts['lang']}", *lines, fence])
    shift = int(opts.get("shift", "0"))
    out, fenced = [], False
    for line in lines:
        if line.startswith("```"):
            fenced = not fenced
        if shift and not fenced and re.match(r"^#{1,5} ", line):
            line = "#" * shift + line
        out.append(line)
    return relink("\n".join(out).strip("\n"), opts.get("links", ""))


# -- result documents -----------------------------------------------------------------------------


@renderer("value", lambda a, o: [str(source_path(a[0]).relative_to(ROOT))])
def value(args: list[str], opts: dict[str, str]) -> str:
    """One number: ``value SOURCE POINTER [fmt=SPEC] [scale=K] [div=POINTER] [unit=TEXT]``.

    SOURCE is ``paper``, ``bench:SCRIPT`` (POINTER starts with a figure's name) or a path.
    """
    ref, pointer = args[0], args[1]
    doc = json_source(ref, opts)
    x = lookup(doc, pointer, ref)
    if "div" in opts:
        x = x / lookup(doc, opts["div"], ref)
    if "scale" in opts:
        x = x * float(opts["scale"])
    return number(x, opts.get("fmt", "")) + opts.get("unit", "")


@renderer("robustness", lambda a, o: [a[0]])
def robustness(args: list[str], opts: dict[str, str]) -> str:
    """A ``robustness.json`` as ``hnav robustness`` tabulates it (``robustness.md``)."""
    from hybridnav.app.robustness import markdown_table
    from hybridnav.io.metrics import RobustnessDoc

    path = require(args[0], opts)
    doc = RobustnessDoc.read(path)
    line = (
        f"{doc.seeds} seed(s) per scenario and variant; {len(doc.table)} row(s), "
        f"{doc.simulated_s:,.0f} s simulated in {doc.wall_s:.1f} s wall."
    )
    return markdown_table(doc.table).rstrip("\n") + "\n\n" + line


TRAINING_COLUMNS: dict[str, tuple[str, Callable[[Any], str]]] = {
    "sim": ("tested on", lambda m: f"`{m.sim}`"),
    "trials": ("trials × targets", lambda m: f"{m.n_trials} × {m.n_targets}"),
    "E": ("E", lambda m: f"{m.E_mm:.2f} mm"),
    "median_E": ("median E", lambda m: f"{1000 * m.pooled.median_positioning_error_m:.2f} mm"),
    "trial_E": (
        "E of the trials",
        lambda m: (
            ", ".join(f"{1000 * t.figures.mean_positioning_error_m:.2f}" for t in m.per_trial)
            + " mm"
        ),
    ),
    "P5": ("P(5 mm)", lambda m: number(m.P_5mm, ".3f")),
    "P10": ("P(10 mm)", lambda m: number(m.pooled.P(0.01), ".3f")),
    "P25": ("P(25 mm)", lambda m: number(m.P_25mm, ".3f")),
    "T5": ("T(5 mm) [steps/m]", lambda m: number(m.T_5mm, ".2f")),
    "T25": ("T(25 mm) [steps/m]", lambda m: number(m.T_25mm, ".2f")),
    "oracle_T25": ("oracle's T(25 mm)", lambda m: number(m.oracle.T(0.025), ".2f")),
    "forward_T25": (
        "forward-only oracle's T(25 mm)",
        lambda m: number(m.oracle_forward_only.T(0.025), ".2f"),
    ),
    "ratio25": (
        "T(25 mm) ÷ oracle",
        lambda m: number(m.time_to_target_ratio_to_oracle.get("0.025"), ".2f"),
    ),
    "forward_ratio25": (
        "÷ forward-only oracle",
        lambda m: number(
            None
            if m.T_25mm is None or m.oracle_forward_only.T(0.025) is None
            else m.T_25mm / m.oracle_forward_only.T(0.025),
            ".2f",
        ),
    ),
    "oracle_E": ("oracle's E", lambda m: f"{m.oracle.E_mm:.2f} mm"),
    "max_d": ("largest d_i", lambda m: f"{m.max_sensory_distance_m:.3f} m"),
    "mean_max_d": (
        "mean of the trials' largest d_i",
        lambda m: f"{m.mean_max_sensory_distance_m:.3f} m",
    ),
    "capped": ("capped", lambda m: f"{m.pooled.capped_fraction:.1%}"),
}


@renderer("training-table", lambda a, o: [x.split("=", 1)[1] for x in a])
def training_table(args: list[str], opts: dict[str, str]) -> str:
    """Rows of §3.1 test figures, one per ``LABEL=FOLDER`` (a train or eval run folder).

    ``cols=`` picks the columns (:data:`TRAINING_COLUMNS`); ``transpose`` makes the documents
    the columns instead.  A missing folder is a row that says what makes it.
    """
    from hybridnav.io.metrics import TrainingMetrics

    cols = opts.get("cols", "E,median_E,P5,P10,T5,T25,oracle_E,capped").split(",")
    docs: list[tuple[str, Any]] = []
    for arg in args:
        label, folder = arg.split("=", 1)
        path = ROOT / folder / "metrics.json"
        if path.exists():
            docs.append((label, TrainingMetrics.read(path)))
        else:
            docs.append((label, Missing(f"not yet measured: run `{make_hint(folder, opts)}`")))
    if "transpose" in opts:
        header = ["", *[label for label, _ in docs]]
        rows = [
            [TRAINING_COLUMNS[c][0]]
            + [f"({m})" if isinstance(m, Missing) else TRAINING_COLUMNS[c][1](m) for _, m in docs]
            for c in cols
        ]
        return table(header, rows)
    header = [opts.get("label", ""), *[TRAINING_COLUMNS[c][0] for c in cols]]
    rows = []
    for label, m in docs:
        if isinstance(m, Missing):
            rows.append([label, f"({m})", *[""] * (len(cols) - 1)])
        else:
            rows.append([label, *[TRAINING_COLUMNS[c][1](m) for c in cols]])
    return table(header, rows)


# -- benchmarks -----------------------------------------------------------------------------------


def _figure(value: Any) -> str:
    """A benchmark figure, to the precision that means something (three significant digits)."""
    if value is None:
        return "—"
    if isinstance(value, bool) or not isinstance(value, int | float):
        return str(value)
    if isinstance(value, int) or abs(value) >= 100:
        return f"{value:,.0f}"
    return f"{value:.3g}"


def _format_bench_value(row: dict[str, Any]) -> str:
    return _figure(row.get("value"))


@renderer("bench", lambda a, o: [f"{BENCHMARKS}/{a[0]}.jsonl"])
def bench(args: list[str], opts: dict[str, str]) -> str:
    """A benchmark's figures: ``bench SCRIPT [match=GLOB,...] [extra=KEY,...]``."""
    script = args[0]
    rows, run = bench_rows(script, opts)
    patterns = opts.get("match", "*").split(",")
    rows = [r for r in rows if any(fnmatch.fnmatch(r["name"], p) for p in patterns)]
    extras = [e for e in opts.get("extra", "").split(",") if e]
    header = ["figure", "value", "unit", *extras]
    body = [
        [f"`{r['name']}`", _format_bench_value(r), str(r.get("unit", "")),
         *[_figure(r.get(e)) for e in extras]]
        for r in rows
    ]  # fmt: skip
    return table(header, body) + "\n\n" + measured_line(run, script)


@renderer("bench-doc", lambda a, o: [f"benchmarks/{a[0]}.py"])
def bench_doc(args: list[str], opts: dict[str, str]) -> str:
    """What a benchmark measures: its script's docstring, as Markdown."""
    import ast

    source = (ROOT / "benchmarks" / f"{args[0]}.py").read_text()
    doc = ast.get_docstring(ast.parse(source)) or ""
    out: list[str] = []
    usage: list[str] = []
    for line in doc.splitlines():
        if line.startswith("    ") and line.lstrip().startswith("python "):
            usage.append(line.strip())
            continue
        if usage and line.startswith("        "):
            usage.append(line.strip())
            continue
        if usage:
            out += ["```text", *usage, "```", ""]
            usage = []
        out.append(_markdown_of_rst(line))
    if usage:
        out += ["```text", *usage, "```"]
    return "\n".join(out).strip()


DEPARTURE_COLUMNS = (
    ("E_mm", "E [mm]"),
    ("median_E_mm", "median E"),
    ("P_5mm", "P(5 mm)"),
    ("P_25mm", "P(25 mm)"),
    ("T_25mm_steps_per_m", "T(25 mm) [steps/m]"),
    ("T_25mm_ratio_to_oracle", "÷ oracle"),
    ("capped", "capped"),
    ("T_25mm_legs_0.1_0.2", "T(25 mm), legs 0.1-0.2 m"),
    ("T_25mm_legs_0.4_0.5", "legs 0.4-0.5 m"),
    ("neurons_behind", "neurons behind"),
    ("max_d_m", "max d_i [m]"),
)


@renderer("nav-reversing", lambda a, o: [f"{BENCHMARKS}/nav_reversing.jsonl"])
def nav_reversing(args: list[str], opts: dict[str, str]) -> str:
    """``benchmarks/nav_reversing.py``: Figs. 7-9 over many seeds, reversing or not."""
    rows, run = bench_rows("nav_reversing", opts)

    def fmt(v: Any, spec: str) -> str:
        return "—" if v is None else format(v, spec)

    body = [
        [
            str(r["variant"]),
            str(r["scenario"]),
            str(r["world"]),
            f"{100 * r['success_rate']:.0f} %",
            fmt(r["value"], ".2f"),
            fmt(r.get("contacts_reversing"), "d"),
            fmt(r.get("mean_reversing_s"), ".1f") + " s",
        ]
        for r in rows
    ]
    header = ["variant", "scenario", "world", "reached", "contacts per run",
              "contacts begun reversing", "reversing per run"]  # fmt: skip
    return table(header, body) + "\n\n" + measured_line(run, "nav_reversing")


@renderer("departures", lambda a, o: [f"{BENCHMARKS}/{o.get('file', 'ekm_departures')}.jsonl"])
def departures(args: list[str], opts: dict[str, str]) -> str:
    """``benchmarks/ekm_departures.py``: the §3.1 figures with one setting changed per row."""
    rows, run = bench_rows(opts.get("file", "ekm_departures"), opts)

    def cell(v: Any) -> str:
        return "—" if v is None else f"{v:g}"

    body = []
    for r in rows:
        figures = r.get("figures", r)
        body.append(
            [
                str(r.get("variant", r["name"])),
                *[cell(figures.get(k)) for k, _ in DEPARTURE_COLUMNS],
            ]
        )
    return (
        table(["variant", *[h for _, h in DEPARTURE_COLUMNS]], body)
        + "\n\n"
        + measured_line(run, "ekm_departures")
    )


@renderer("parity", lambda a, o: [f"{BENCHMARKS}/bench_bullet.jsonl"])
def parity(args: list[str], opts: dict[str, str]) -> str:
    """The parity rows of ``bench_bullet.py --parity``, as ``benchmarks/parity.py`` tabulates them."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from dataclasses import fields

    import parity as parity_module  # benchmarks/parity.py

    make = f"python benchmarks/bench_bullet.py --parity --out {BENCHMARKS}/bench_bullet.jsonl"
    rows, run = bench_rows("bench_bullet", {"make": make, **opts})
    names = [f.name for f in fields(parity_module.ParityRow)]
    parity_rows = [
        parity_module.ParityRow(**{k: r[k] for k in names})
        for r in rows
        if r["name"].startswith("parity.")
    ]
    if not parity_rows:
        raise Missing(f"(not yet measured: run `{make}`)")
    return parity_module.parity_table(parity_rows) + "\n\n" + measured_line(run, "bench_bullet")


# -- configs and code -----------------------------------------------------------------------------


def _yaml_entries(path: Path) -> list[tuple[str, str, str]]:
    """The top-level keys of a conf file: (key, value as written, its comment)."""
    import yaml

    data = yaml.safe_load(path.read_text()) or {}
    comments: dict[str, str] = {}
    for line in path.read_text().splitlines():
        m = re.match(r"^([A-Za-z_][A-Za-z0-9_]*):(.*?)(?:\s+#\s*(.*))?$", line)
        if m and m.group(3):
            comments[m.group(1)] = m.group(3).strip()
    entries = []
    for key, v in data.items():
        if key == "defaults":
            continue
        if isinstance(v, list) and len(v) > 10 and all(not isinstance(x, list) for x in v):
            shown = f"[{v[0]}, {v[1]}, …, {v[-1]}] ({len(v)} values)"
        elif isinstance(v, list | dict):
            shown = json.dumps(v)
        elif v is None:
            shown = "null"
        elif isinstance(v, bool):
            shown = str(v).lower()
        else:
            shown = str(v)
        entries.append((key, shown, comments.get(key, "")))
    return entries


def documented_fields(ref: str) -> dict[str, str]:
    """The ``Attributes:`` (or ``Args:``) of a class's Google-style docstring, by name."""
    import importlib
    import inspect

    module, _, name = ref.partition(":")
    doc = inspect.getdoc(getattr(importlib.import_module(module), name)) or ""
    found: dict[str, str] = {}
    section = False
    names: list[str] = []
    for line in doc.splitlines():
        if line.strip() in ("Attributes:", "Args:"):
            section = True
            continue
        if section and line and not line.startswith(" "):
            section = False
        if not section or not line.strip():
            continue
        m = re.match(r"^    ([a-z_][a-z0-9_, ]*):\s*(.*)$", line)
        if m:
            names = [n.strip() for n in m.group(1).split(",")]
            for n in names:
                found[n] = m.group(2).strip()
        elif line.startswith("        "):
            for n in names:
                found[n] += " " + line.strip()
    return {n: _markdown_of_rst(text).strip().rstrip(".") for n, text in found.items()}


def _markdown_of_rst(text: str) -> str:
    """A docstring's inline reST as Markdown: roles and double backticks become code spans."""
    text = re.sub(r":[a-z]+:`~?([^`]+)`", lambda m: f"`{m.group(1).split('.')[-1]}`", text)
    return text.replace("``", "`")


@renderer("conf", lambda a, o: [f"conf/{a[0]}", *([o["doc"]] if "doc" in o else [])])
def conf(args: list[str], opts: dict[str, str]) -> str:
    """A conf file's keys, values and comments: ``conf SLOT/OPTION.yaml [keys=a,b]
    [doc=MODULE:CLASS]``; a key without a comment takes its meaning from the class's
    docstring."""
    path = ROOT / "conf" / args[0]
    keys = [k for k in opts.get("keys", "").split(",") if k]
    docs = documented_fields(opts["doc"]) if "doc" in opts else {}
    rows = [
        [f"`{k}`", f"`{v}`", (c or docs.get(k, "")).replace("|", "\\|")]
        for k, v, c in _yaml_entries(path)
        if not keys or k in keys
    ]
    return table(["key", "default", "meaning"], rows)


@renderer("conf-value", lambda a, o: [f"conf/{a[0]}"])
def conf_value(args: list[str], opts: dict[str, str]) -> str:
    """One value of a conf file: ``conf-value SLOT/OPTION.yaml KEY [scale=K] [fmt=SPEC]``."""
    import yaml

    data = yaml.safe_load((ROOT / "conf" / args[0]).read_text())
    x = data
    for part in args[1].split("/"):
        x = x[part]
    if "scale" in opts:
        x = x * float(opts["scale"])
    return number(x, opts.get("fmt", "")) + opts.get("unit", "")


@renderer("worlds", lambda a, o: ["worlds/*.yaml"])
def worlds(args: list[str], opts: dict[str, str]) -> str:
    """The shipped worlds and their descriptions (``hnav worlds list``)."""
    from hybridnav.world.files import list_worlds, load_world

    rows = []
    for path in list_worlds():
        world = load_world(path)
        rows.append([f"`{path.stem}`", " ".join(world.description.split())])
    return table(["world", "what it is"], rows)


@renderer("cli", lambda a, o: ["hybridnav/cli.py"])
def cli(args: list[str], opts: dict[str, str]) -> str:
    """Every ``hnav`` verb with its arguments and the first line of its help."""
    import typer

    from hybridnav.cli import app

    group = typer.main.get_command(app)
    context = type(group.make_context("hnav", [], resilient_parsing=True))
    root = context(group, info_name="hnav")
    rows = []

    def add(prefix: str, name: str, cmd: Any, parent: Any) -> None:
        ctx = context(cmd, info_name=name, parent=parent)
        if hasattr(cmd, "commands"):
            for sub_name, sub in cmd.commands.items():
                add(f"{prefix}{name} ", sub_name, sub, ctx)
            return
        pieces = [
            re.sub(r"\{(\w+)\}", lambda m: m.group(1).upper(), p)
            for p in cmd.collect_usage_pieces(ctx)
        ]
        if cmd.context_settings.get("allow_extra_args"):
            hydra = cmd.context_settings.get("help_option_names") == []
            pieces = [p for p in pieces if p != "[OPTIONS]" or not hydra] + ["[OVERRIDES...]"]
        usage = " ".join(["hnav", f"{prefix}{name}", *pieces])
        summary = (cmd.help or "").strip().splitlines()[0]
        rows.append([f"`{usage}`", summary])

    for name, cmd in group.commands.items():  # type: ignore[attr-defined]
        add("", name, cmd, root)
    return table(["command", "what it does"], rows)


@renderer("slots", lambda a, o: ["hybridnav/plugins.py", "conf/"])
def slots(args: list[str], opts: dict[str, str]) -> str:
    """Each plugin slot: its conf options, its registered plugins and its entry-point group."""
    from hybridnav import plugins

    rows = []
    for registry in (plugins.sims, plugins.planners, plugins.reachers, plugins.avoiders,
                     plugins.fusions):  # fmt: skip
        options = sorted(p.stem for p in (ROOT / "conf" / registry.slot).glob("*.yaml"))
        rows.append(
            [f"`{registry.slot}`", ", ".join(f"`{o}`" for o in options),
             ", ".join(f"`{n}`" for n in registry.names()), f"`{registry.group}`"]
        )  # fmt: skip
    return table(["slot", "conf options", "plugins", "entry-point group"], rows)


def code_object(ref: str) -> Any:
    """The object ``MODULE:NAME`` names (``NAME`` may be dotted: ``Class.attribute``)."""
    import importlib

    module, _, name = ref.partition(":")
    x: Any = importlib.import_module(module)
    for part in name.split("."):
        x = getattr(x, part)
    return x


def code_source(args: list[str], opts: dict[str, str]) -> list[str]:
    """The module file a ``MODULE:NAME`` block is rendered from."""
    return [args[0].split(":")[0].replace(".", "/") + ".py"]


@renderer("attr", code_source)
def attr(args: list[str], opts: dict[str, str]) -> str:
    """A constant of the code: ``attr MODULE:NAME [fmt=SPEC]``."""
    return number(code_object(args[0]), opts.get("fmt", ""))


@renderer("labels", code_source)
def labels(args: list[str], opts: dict[str, str]) -> str:
    """A list constant of the code as ``0 first, 1 second, ...``: ``labels MODULE:NAME``."""
    return ", ".join(f"{i} {label}" for i, label in enumerate(code_object(args[0])))


@renderer("signature", code_source)
def signature(args: list[str], opts: dict[str, str]) -> str:
    """A callable's keyword parameters and their defaults: ``signature MODULE:NAME``."""
    import inspect

    x = code_object(args[0])
    rows = []
    for p in inspect.signature(x).parameters.values():
        if p.name == "self" or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        default = "required" if p.default is p.empty else f"`{p.default!r}`"
        rows.append([f"`{p.name}`", default])
    return table(["parameter", "default"], rows)


@renderer("gym-ids", lambda a, o: ["hybridnav/envs/__init__.py"])
def gym_ids(args: list[str], opts: dict[str, str]) -> str:
    """The gymnasium ids ``hybridnav.envs`` registers, with their worlds."""
    from hybridnav.envs import ENVS

    rows = []
    for env_id, (entry_point, kwargs) in ENVS.items():
        extra = ", ".join(f"`{k}={v!r}`" for k, v in kwargs.items() if k != "world")
        rows.append(
            [f"`{env_id}`", f"`{entry_point.rsplit(':', 1)[1]}`", f"`{kwargs['world']}`", extra]
        )
    return table(["id", "class", "world", "set"], rows)


@renderer(
    "gym-spaces",
    lambda a, o: [
        "hybridnav/envs/navigation.py",
        "hybridnav/envs/reaching.py",
        "hybridnav/envs/spaces.py",
    ],
)
def gym_spaces(args: list[str], opts: dict[str, str]) -> str:
    """The spaces of an env made with its defaults (``gym-spaces ID``)."""
    import gymnasium as gym
    import numpy as np

    import hybridnav.envs  # noqa: F401  (registers the ids)

    def box(space: Any) -> str:
        def values(a: Any) -> str:
            return np.array2string(np.asarray(a), precision=3, separator=", ", max_line_width=400)

        return (
            f"`Box` of shape `{space.shape}`, `{space.dtype}`: from `{values(space.low)}` "
            f"to `{values(space.high)}`"
        )

    env = gym.make(args[0])
    try:
        unwrapped = env.unwrapped
        rows = [
            ["observation space", box(env.observation_space)],
            ["action space", box(env.action_space)],
            ["step", f"{unwrapped.step_ms} ms"],  # type: ignore[attr-defined]
        ]
        horizon_ms = getattr(unwrapped, "horizon_ms", None)
        if horizon_ms is not None:
            rows.append(["horizon", f"{horizon_ms} ms"])
    finally:
        env.close()
    return table(["", f"`{args[0]}`"], rows)


@renderer("gym-info", lambda a, o: ["hybridnav/envs/navigation.py", "hybridnav/envs/reaching.py"])
def gym_info(args: list[str], opts: dict[str, str]) -> str:
    """The keys of an env's per-step info, with their types and shapes (``gym-info ID``)."""
    import gymnasium as gym
    import numpy as np

    import hybridnav.envs  # noqa: F401  (registers the ids)

    env = gym.make(args[0])
    try:
        _, info = env.reset(seed=0)
    finally:
        env.close()
    rows = [
        [f"`{k}`", f"`{type(v).__name__}`", f"`{np.shape(v)}`" if np.shape(v) else "scalar"]
        for k, v in info.items()
    ]
    return table(["key", "type", "shape"], rows)


@renderer("compare-summary", lambda a, o: ["results/compare/results.json"])
def compare_summary(args: list[str], opts: dict[str, str]) -> str:
    """The leaderboard in one table: each controller's key figure on each task."""
    doc = json.loads(require("results/compare/results.json", opts).read_text())
    by = {(r["controller"], r["task"]): r for r in doc["rows"]}
    names = list(dict.fromkeys(r["controller"] for r in doc["rows"]))

    def pct(row: dict[str, Any] | None) -> str:
        return "–" if row is None or row.get("success") is None else f"{100 * row['success']:.1f}%"

    def num(row: dict[str, Any] | None, key: str, fmt: str) -> str:
        return "–" if row is None or row.get(key) is None else format(row[key], fmt)

    rows = []
    for n in names:
        reach = by.get((n, "reaching"))
        any_row = next(r for r in doc["rows"] if r["controller"] == n)
        rows.append(
            [
                f"`{n}`",
                num(reach, "E_mm", ".2f"),
                num(reach, "T_25mm", ".2f"),
                pct(by.get((n, "scenarios"))),
                num(by.get((n, "scenarios")), "contacts", ".2f"),
                pct(by.get((n, "suite"))),
                num(any_row, "training_sim_hours", ".1f"),
            ]
        )
    header = ["controller", "reaching E [mm]", "T(25 mm)", "scenarios reached", "scenario contacts per run",
              "suite reached", "training [sim h]"]  # fmt: skip
    return (
        table(header, rows)
        + f"\n\n(`hnav compare`, {doc['created_utc']}, commit `{doc['git_commit'][:8]}`)"
    )


def _folders_with(root: str, name: str) -> list[Path]:
    base = ROOT / root
    return sorted(p.parent for p in base.rglob(name)) if base.is_dir() else []


@renderer("training-dir", lambda a, o: [a[0]])
def training_dir(args: list[str], opts: dict[str, str]) -> str:
    """:func:`training_table` of every train or eval folder under a folder (one row each)."""
    from hybridnav.io.metrics import TrainingMetrics

    folders = []
    for folder in _folders_with(args[0], "metrics.json"):
        try:
            TrainingMetrics.read(folder / "metrics.json")
        except Exception:  # another document (a run's, a reproduction's): not a row here
            continue
        folders.append(folder)
    if not folders:
        raise Missing(f"(not yet measured: run `{make_hint(args[0], opts)}`)")
    labels = [
        f"`{f.relative_to(ROOT / args[0]).as_posix()}`={f.relative_to(ROOT)}" for f in folders
    ]
    return training_table(labels, {**opts, "label": opts.get("label", "folder")})


@renderer("robustness-dir", lambda a, o: [a[0]])
def robustness_dir(args: list[str], opts: dict[str, str]) -> str:
    """:func:`robustness` of every ``robustness.json`` under a folder, each under its name."""
    found = _folders_with(args[0], "robustness.json")
    if not found:
        raise Missing(f"(not yet measured: run `{make_hint(args[0], opts)}`)")
    parts = []
    for folder in found:
        label = folder.relative_to(ROOT).as_posix()
        parts.append(f"`{label}`:\n\n" + robustness([f"{label}/robustness.json"], opts))
    return "\n\n".join(parts)


@renderer("layers", lambda a, o: ["pyproject.toml"])
def layers(args: list[str], opts: dict[str, str]) -> str:
    """The import-linter layers of ``pyproject.toml``, top first, and the other contracts."""
    import tomllib

    contracts = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"][
        "contracts"
    ]
    rows, others = [], []
    for contract in contracts:
        if contract["type"] == "layers":
            for layer in contract["layers"]:
                rows.append([" · ".join(f"`{m.strip()}`" for m in layer.split("|"))])
        else:
            others.append(f"- {contract['name']} (`{contract['type']}`)")
    return table(["layer (top first)"], rows) + "\n\n" + "\n".join(others)


@renderer("make-targets", lambda a, o: ["Makefile"])
def make_targets(args: list[str], opts: dict[str, str]) -> str:
    """The Makefile's targets and their ``##`` comments (``make help``)."""
    rows = []
    for line in (ROOT / "Makefile").read_text().splitlines():
        m = re.match(r"^([a-z-]+):.*?## (.*)$", line)
        if m:
            rows.append([f"`make {m.group(1)}`", m.group(2)])
    return table(["target", "what it does"], rows)


# -- the engine -----------------------------------------------------------------------------------


@dataclass
class Block:
    """One generated block of a page."""

    path: Path
    line: int
    spec: str
    body: str
    start: int
    end: int
    inline: bool

    @property
    def where(self) -> str:
        path = self.path.relative_to(ROOT) if self.path.is_relative_to(ROOT) else self.path
        return f"{path}:{self.line}"


def blocks(path: Path, text: str) -> list[Block]:
    """The generated blocks of a page."""
    found = []
    for m in BLOCK.finditer(text):
        line_start = text.rfind("\n", 0, m.start()) + 1
        line_end = text.find("\n", m.end())
        before = text[line_start : m.start()]
        after = text[m.end() : len(text) if line_end < 0 else line_end]
        found.append(
            Block(path, text.count("\n", 0, m.start()) + 1, m.group("spec"), m.group("body"),
                  m.start("body"), m.end("body"), bool(before.strip() or after.strip()))
        )  # fmt: skip
    return found


INLINE = {"value", "conf-value", "attr", "labels"}
"""Renderers of one value: their blocks are always within a line."""

OPTIONS = {"fmt", "scale", "div", "unit", "links", "shift", "from", "to", "lang", "match",
           "extra", "cols", "label", "keys", "make", "doc", "file"}  # fmt: skip
"""The option names of a spec (``KEY=VALUE``); any other word is an argument."""


def parse_spec(spec: str) -> tuple[str, list[str], dict[str, str]]:
    """``NAME ARG... KEY=VALUE...`` (shell quoting); a bare ``transpose`` is a flag."""
    words = shlex.split(spec)
    if not words:
        raise ValueError("empty generated spec")
    args, opts = [], {}
    for word in words[1:]:
        key, eq, val = word.partition("=")
        if eq and key in OPTIONS:
            opts[key] = val
        elif word in ("transpose", "drop-title"):
            opts[word] = ""
        else:
            args.append(word)
    return words[0], args, opts


def render(spec: str, inline: bool) -> str:
    """The body of a block: inline for a value within a line, else padded by blank lines."""
    name, args, opts = parse_spec(spec)
    if name not in RENDERERS:
        raise ValueError(f"unknown renderer {name!r}; known: {', '.join(sorted(RENDERERS))}")
    try:
        text = RENDERERS[name](args, opts)
    except Missing as missing:
        text = str(missing)
    return text if inline else f"\n\n{text.strip()}\n\n"


def rewrite(path: Path) -> tuple[str, str, list[Block]]:
    """The page's text, its text with every block rendered, and the stale blocks."""
    text = path.read_text()
    out, pos, stale = [], 0, []
    for block in blocks(path, text):
        inline = block.inline or parse_spec(block.spec)[0] in INLINE
        line_start = text.rfind("\n", 0, block.start) + 1
        if inline and not text[line_start : text.rfind("<!--", 0, block.start)].strip():
            raise ValueError(
                f"{block.where}: a value's block begins its line; Markdown would end the "
                "paragraph there: join it to the line before"
            )
        body = render(block.spec, inline)
        if body != block.body:
            stale.append(block)
        out += [text[pos : block.start], body]
        pos = block.end
    out.append(text[pos:])
    return text, "".join(out), stale


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if any block is stale")
    parser.add_argument("--list", action="store_true", help="list every block and its source")
    parser.add_argument("pages", nargs="*", type=Path, help="default: README.md and docs/")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    targets = [p.resolve() for p in args.pages] or pages()
    if args.list:
        for path in targets:
            for block in blocks(path, path.read_text()):
                name, a, o = parse_spec(block.spec)
                sources = SOURCES.get(name, lambda a, o: [])(a, o)
                print(f"{block.where}: {block.spec}  <-  {', '.join(sources)}")
        return 0
    stale_all = []
    for path in targets:
        old, new, stale = rewrite(path)
        stale_all += stale
        if args.check:
            for block in stale:
                print(f"{block.where}: stale generated block '{block.spec}'", file=sys.stderr)
        elif new != old:
            path.write_text(new)
            shown = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
            print(f"rewrote {len(stale)} block(s) of {shown}")
    if args.check and stale_all:
        print(f"{len(stale_all)} stale block(s): run python docs/blocks.py", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
