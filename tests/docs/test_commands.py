"""Every command the README and the documentation pages show is run, so no example rots.

Each page's ``bash`` blocks run as scripts, its ``console`` blocks' ``$ `` lines as commands
whose other lines must appear in the output, and its ``python`` blocks as scripts, all in one
fresh folder per page, in order (``hnav train name=ekm15`` on a page, then ``model=ekm15``).
``.venv/bin`` comes first on PATH.  A comment before a block shrinks or redirects it (see
``docs/development.md``, "The documentation"): ``append`` adds smoke-scale overrides,
``compose`` only composes (``--cfg job``), ``install`` and ``ci`` blocks are checked against
``pyproject.toml``, ``.ci/run`` and the Makefile instead of being run.

The pages run concurrently (one thread each, a few at a time); each page's test reports the
page, the block, the command and its stderr.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time
import tomllib
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path

import pytest
from doc_pages import ROOT, Block, blocks, logical_lines, pages

BIN = Path(sys.executable).parent
TIMEOUT_S = 300
PARALLEL_PAGES = max(2, min(4, (os.cpu_count() or 2)))
RUN_LANGS = {"bash", "console", "python"}
HNAV = re.compile(r"^(?P<indent>\s*)hnav\s+(?P<verb>[a-z-]+)\b")
TRAILING_COMMENT = re.compile(r"\s+#\s.*$")


# -- turning a block into what runs ---------------------------------------------------------------


def _split_comment(line: str) -> tuple[str, str]:
    m = TRAILING_COMMENT.search(line)
    return (line[: m.start()], line[m.start() :]) if m else (line, "")


def _compose_only(command: str) -> str:
    """An ``hnav`` command that composes its config and stops: no ``-m``, each swept value
    its first, then ``--cfg job``."""
    words = shlex.split(command)
    kept = []
    for word in words:
        if word == "-m":
            continue
        key, eq, value = word.partition("=")
        if eq and "," in value and not value.startswith(("[", "{")):
            word = f"{key}={value.split(',')[0]}"
        kept.append(shlex.quote(word))
    return " ".join([*kept, "--cfg", "job"])


def shape_command(line: str, block: Block) -> str:
    """One logical line as the test runs it: the block's ``append`` and ``compose`` applied.

    ``append VERBS ARGS`` appends to every ``hnav VERB`` of the block; ``append ARGS`` (no
    verbs: the first word is an option or an override) to every command of the block.
    """
    command, comment = _split_comment(line)
    if not command.strip() or command.lstrip().startswith("#"):
        return line
    m = HNAV.match(command)
    for d in block.get("append"):
        verbs, args = d.args[0], d.args[1:]
        if "=" in verbs or verbs.startswith("-"):
            verbs, args = "", d.args
        if (not verbs) or (m and m.group("verb") in verbs.split(",")):
            command = f"{command.rstrip()} {' '.join(shlex.quote(a) for a in args)}"
    if m and block.has("compose"):
        command = m.group("indent") + _compose_only(command)
    return command + comment


def block_text(block: Block) -> str:
    text = block.text
    for d in block.get("replace"):
        old, new = d.args
        assert old in text, f"{block.where}: replace: {old!r} is not in the block"
        text = text.replace(old, new)
    return text


def bash_script(block: Block) -> str:
    lines = [shape_command(line, block) for line in logical_lines(block_text(block))]
    return "\n".join(
        [
            "set -euo pipefail",
            "trap 'echo \"docs-test: failed: $BASH_COMMAND\" >&2' ERR",
            *lines,
            "",
        ]
    )


@dataclass
class ConsoleStep:
    """A ``$ `` command of a console block and the lines its output must show."""

    command: str
    expected: list[str] = field(default_factory=list)


def console_steps(block: Block) -> list[ConsoleStep]:
    steps: list[ConsoleStep] = []
    for line in block_text(block).splitlines():
        if line.startswith("$ "):
            steps.append(ConsoleStep(shape_command(line[2:], block)))
        elif line.strip() and steps:
            steps[-1].expected.append(line)
        elif line.strip():
            raise AssertionError(f"{block.where}: output before the first '$ ' line: {line!r}")
    return steps


def shows(output: str, expected: str) -> bool:
    """Whether ``expected`` (``...`` standing for any text) is on a line of ``output``."""
    if expected.strip() == "...":
        return True
    pattern = ".*?".join(re.escape(part) for part in expected.split("..."))
    return any(re.search(pattern, line) for line in output.splitlines())


# -- running a page -------------------------------------------------------------------------------


@dataclass
class PageRun:
    """What running one page's blocks gave: failures, skipped blocks, the time per block."""

    page: Path
    failures: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    timings: list[tuple[float, str]] = field(default_factory=list)
    wall_s: float = 0.0


def base_env(folder: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("HNAV_MODELS_DIR", "PYTHONPATH")}
    env.update(
        PATH=f"{BIN}{os.pathsep}{env.get('PATH', '')}",
        CI="1",
        HNAV_PLAIN="1",
        MPLBACKEND="Agg",
        REPO=str(ROOT),
        PWD=str(folder),
        PYTHONDONTWRITEBYTECODE="1",
    )
    return env


def block_env(block: Block, folder: Path) -> dict[str, str]:
    env = base_env(folder)
    for d in block.get("env"):
        for assignment in d.args:
            key, _, value = assignment.partition("=")
            env[key] = value.replace("$PWD", str(folder)).replace("$REPO", str(ROOT))
    return env


def _run(args: list[str], cwd: Path, env: dict[str, str], merge: bool = False):  # type: ignore[no-untyped-def]
    return subprocess.run(
        args,
        cwd=cwd,
        env=env,
        capture_output=not merge,
        stdout=subprocess.PIPE if merge else None,
        stderr=subprocess.STDOUT if merge else None,
        text=True,
        timeout=TIMEOUT_S,
    )


def _tail(text: str, lines: int = 25) -> str:
    return "\n".join(text.strip().splitlines()[-lines:])


def requirement_missing(block: Block) -> str | None:
    wanted = [a for d in block.get("compose") for a in d.args]
    wanted += [f"requires={a}" for d in block.get("requires") for a in d.args]
    for arg in wanted:
        if arg.startswith("requires="):
            module = arg.removeprefix("requires=")
            try:
                found = importlib.util.find_spec(module) is not None
            except ModuleNotFoundError:
                found = False
            if not found:
                return f"{block.where}: needs {module} (not installed here)"
    return None


def run_block(block: Block, folder: Path, result: PageRun) -> None:
    cwd = ROOT if block.has("in-repo") else folder
    env = block_env(block, folder)
    for d in block.get("before"):
        done = _run(["bash", "-c", " ".join(d.args)], cwd, env)
        if done.returncode != 0:
            result.failures.append(
                f"{block.where}: before: {' '.join(d.args)}: exit {done.returncode}\n"
                f"{_tail(done.stderr)}"
            )
            return
    if block.lang == "bash":
        script = bash_script(block)
        done = _run(["bash", "-c", script], cwd, env)
        if done.returncode != 0:
            failed = [
                line.removeprefix("docs-test: failed: ")
                for line in done.stderr.splitlines()
                if line.startswith("docs-test: failed: ")
            ]
            result.failures.append(
                f"{block.where}: exit {done.returncode} from: {failed[-1] if failed else script}\n"
                f"{_tail(done.stderr)}"
            )
    elif block.lang == "console":
        for step in console_steps(block):
            done = _run(["bash", "-c", step.command], cwd, env, merge=True)
            missing = [line for line in step.expected if not shows(done.stdout, line)]
            if missing or (not step.expected and done.returncode != 0):
                result.failures.append(
                    f"{block.where}: $ {step.command} (exit {done.returncode}) did not show:\n"
                    + "\n".join(f"  {line}" for line in missing)
                    + f"\nits output:\n{_tail(done.stdout)}"
                )
    elif block.lang == "python":
        script = folder / f"_block_{block.line}.py"
        script.write_text(block_text(block))
        done = _run([str(BIN / "python"), str(script)], cwd, env)
        if done.returncode != 0:
            result.failures.append(
                f"{block.where}: the Python example exited {done.returncode}\n{_tail(done.stderr)}"
            )


def run_page(page: Path) -> PageRun:
    result = PageRun(page)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix=f"docs_{page.stem}_") as tmp:
        folder = Path(tmp)
        for block in blocks(page):
            if block.has("install") or block.has("ci"):
                continue
            if block.has("write"):
                (folder / block.get("write")[0].args[0]).write_text(block.text)
                continue
            if block.lang not in RUN_LANGS:
                continue
            missing = requirement_missing(block)
            if missing:
                result.skipped.append(missing)
                continue
            t0 = time.perf_counter()
            try:
                run_block(block, folder, result)
            except subprocess.TimeoutExpired as err:
                result.failures.append(f"{block.where}: timed out after {err.timeout} s")
            result.timings.append((time.perf_counter() - t0, block.where))
    result.wall_s = time.perf_counter() - start
    return result


@cache
def page_runs() -> dict[Path, Future[PageRun]]:
    """Every page with runnable blocks, started at once, a few at a time (the slowest first)."""
    runnable = [p for p in pages() if any(b.lang in RUN_LANGS for b in blocks(p))]
    pool = ThreadPoolExecutor(max_workers=PARALLEL_PAGES, thread_name_prefix="docs-page")
    heavy = sorted(runnable, key=lambda p: -sum(b.text.count("hnav ") for b in blocks(p)))
    return {page: pool.submit(run_page, page) for page in heavy}


def _runnable_pages() -> list[Path]:
    return [p for p in pages() if any(b.lang in RUN_LANGS for b in blocks(p))]


@pytest.mark.parametrize("page", _runnable_pages(), ids=lambda p: str(p.relative_to(ROOT)))
def test_page_commands_run(page: Path) -> None:
    result = page_runs()[page].result()
    slowest = sorted(result.timings, reverse=True)[:3]
    print(
        f"{page.relative_to(ROOT)}: {result.wall_s:.1f} s; slowest blocks: "
        + ", ".join(f"{where} {t:.1f} s" for t, where in slowest)
    )
    for skipped in result.skipped:
        print(f"skipped {skipped}")
    assert not result.failures, "\n\n".join(result.failures)


# -- blocks that are checked, not run -------------------------------------------------------------


def _commands(block: Block) -> list[str]:
    return [
        line.strip()
        for line in logical_lines(block.text)
        if line.strip() and not line.lstrip().startswith("#")
    ]


def _ci_blocks() -> list[Block]:
    return [b for p in pages() for b in blocks(p) if b.has("ci")]


def test_readme_quick_start_is_what_ci_and_the_makefile_run() -> None:
    quick = next(b for b in blocks(ROOT / "README.md") if b.has("ci"))
    commands = _commands(quick)
    assert len(commands) == 2, commands
    reproduce, tests = commands
    assert reproduce.endswith("hnav reproduce")
    ci = [line for line in (ROOT / ".ci" / "run").read_text().splitlines() if line.strip()]
    assert tests in ci, f".ci/run does not run the README's test command {tests!r}"
    assert "make docs" in ci, ".ci/run does not build the documentation site"
    makefile = (ROOT / "Makefile").read_text()
    assert f"\t{reproduce}\n" in makefile
    assert f"\t{tests}\n" in makefile


@pytest.mark.parametrize("block", _ci_blocks(), ids=lambda b: b.where)
def test_ci_blocks_repeat_the_readme(block: Block) -> None:
    quick = next(b for b in blocks(ROOT / "README.md") if b.has("ci"))
    assert set(_commands(block)) <= set(_commands(quick)), (
        f"{block.where} shows commands that are not the README's quick start"
    )


def _install_blocks() -> list[Block]:
    return [b for p in pages() for b in blocks(p) if b.has("install")]


@pytest.mark.parametrize("block", _install_blocks(), ids=lambda b: b.where)
def test_install_commands_name_declared_extras(block: Block) -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    extras = set(project["optional-dependencies"])
    for command in _commands(block):
        command = TRAILING_COMMENT.sub("", command)
        words = shlex.split(command)
        if words[:3] == ["python3", "-m", "venv"]:
            continue
        assert words[0].endswith("pip"), f"{block.where}: {command}"
        assert words[1] == "install", f"{block.where}: {command}"
        for target in words[2:]:
            if target.startswith("-"):
                continue
            m = re.fullmatch(r"\.(?:\[(?P<extras>[a-z0-9,_-]+)\])?", target)
            assert m, f"{block.where}: {command}: installs {target!r}, not this project"
            named = set((m.group("extras") or "").split(",")) - {""}
            assert named <= extras, f"{block.where}: {command}: no extra {sorted(named - extras)}"


# -- the test's own machinery ---------------------------------------------------------------------


def _block(text: str, lang: str = "bash", *directives: tuple[str, tuple[str, ...]]) -> Block:
    from doc_pages import Directive

    return Block(ROOT / "README.md", 1, lang, text, [Directive(n, a) for n, a in directives])


def test_append_goes_before_a_trailing_comment_and_only_to_its_verbs() -> None:
    block = _block("", "bash", ("append", ("train,eval", "protocol=smoke")))
    assert shape_command("hnav train name=x   # keep it", block) == (
        "hnav train name=x protocol=smoke   # keep it"
    )
    assert shape_command("hnav run model=x", block) == "hnav run model=x"
    everywhere = _block("", "bash", ("append", ("--help",)))
    assert shape_command("python benchmarks/x.py  # what", everywhere) == (
        "python benchmarks/x.py --help  # what"
    )
    assert shape_command("# a comment", everywhere) == "# a comment"


def test_compose_drops_the_sweep_and_prints_the_config() -> None:
    block = _block("", "bash", ("compose", ()))
    assert shape_command("hnav train -m a.b=1,2 seed=0,1 start=[0.3,0.2]", block) == (
        "hnav train a.b=1 seed=0 'start=[0.3,0.2]' --cfg job"
    )


def test_console_lines_match_with_ellipses() -> None:
    assert shows(
        "hnav: error: model: no file x (the models there: a)\n", "hnav: error: model: ...(...)"
    )
    assert not shows("wrote a.h5\n", "wrote b.h5")
    steps = console_steps(_block("$ hnav models\nname ...\n$ hnav plan\n", "console"))
    assert [s.command for s in steps] == ["hnav models", "hnav plan"]
    assert steps[0].expected == ["name ..."]
