"""The File formats page against files the code writes: every name it documents is in them,
and every name they hold is documented.

The files come from the real writers at a tiny scale: ``hnav train``, ``hnav eval``, ``hnav
run`` and ``hnav robustness`` in subprocesses, a training checkpoint written by
:func:`~hybridnav.trials.checkpoint.write_checkpoint`, the reproduction document as
:class:`~hybridnav.io.metrics.Reproduction` writes the committed ``results/paper/metrics.json``,
and a benchmark's ``--out`` file.  The page tags each table with ``<!-- format: NAME -->``;
the first column's code spans are the names (``@attr``, ``/group/dataset@attr``,
``key.sub``, ``list[].key``; ``<...>`` stands for a key that varies).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from collections.abc import Iterable
from pathlib import Path

import h5py
import pytest
from doc_pages import ROOT

PAGE = ROOT / "docs" / "file-formats.md"
BIN = Path(sys.executable).parent
TINY = ("protocol=smoke", "protocol.workers=1", "protocol.n_trials=1", "protocol.train_steps=200",
        "protocol.test_interval_steps=100", "protocol.test_targets=3")  # fmt: skip


def documented() -> dict[str, set[str]]:
    """The names each ``<!-- format: NAME -->`` table of the page lists, by format."""
    names: dict[str, set[str]] = {}
    current: str | None = None
    for line in PAGE.read_text().splitlines():
        m = re.match(r"^<!-- format: (.+?) -->$", line)
        if m:
            current = m.group(1)
            names.setdefault(current, set())
            continue
        if current is None:
            continue
        if line.startswith("|"):
            first = line.split("|")[1]
            if set(first.strip()) <= {"-", " "} or first.strip() in ("name", "key", "file"):
                continue
            names[current].update(re.findall(r"`([^`]+)`", first))
        elif line.strip():
            current = None
    return names


def _pattern(name: str) -> re.Pattern[str]:
    parts = re.split(r"(<[a-z_]+>)", name)
    return re.compile("".join("[^.@/]+" if p.startswith("<") else re.escape(p) for p in parts))


def h5_names(path: Path) -> set[str]:
    """``@attr``, ``/path`` and ``/path@attr`` of an HDF5 file."""
    out: set[str] = set()
    with h5py.File(path, "r") as f:
        out.update(f"@{k}" for k in f.attrs)

        def visit(name: str, obj: object) -> None:
            out.add(f"/{name}")
            out.update(f"/{name}@{k}" for k in obj.attrs)  # type: ignore[attr-defined]

        f.visititems(visit)
    return out


def json_names(doc: object, prefix: str = "") -> set[str]:
    """Dotted leaf keys of a JSON document (``list[].key``; numeric keys are ``<epsilon>``)."""
    out: set[str] = set()
    if isinstance(doc, dict):
        if not doc and prefix:
            out.add(prefix)
        for key, value in doc.items():
            key = "<epsilon>" if re.fullmatch(r"[0-9.]+", key) else key
            path = f"{prefix}.{key}" if prefix else key
            out |= json_names(value, path) or {path}
    elif isinstance(doc, list) and any(isinstance(item, dict) for item in doc):
        for item in doc:
            out |= json_names(item, f"{prefix}[]")
    elif prefix:
        out.add(prefix)
    return out


def compare(fmt: str, found: Iterable[str]) -> list[str]:
    """What the page documents that the files lack, and what the files hold undocumented."""
    names = documented()[fmt]
    found = set(found)
    patterns = {n: _pattern(n) for n in names}
    problems = [
        f"{fmt}: documents {n!r}, which no file written here holds"
        for n, p in sorted(patterns.items())
        if not any(p.fullmatch(f) for f in found)
    ]
    problems += [
        f"{fmt}: the code writes {f!r}, which the page does not document"
        for f in sorted(found)
        if not any(p.fullmatch(f) for p in patterns.values())
        and not any(n.startswith(f + ".") for n in names)  # an empty object (eval's timing)
    ]
    return problems


def hnav(cwd: Path, *args: str) -> None:
    env = {k: v for k, v in os.environ.items() if k != "HNAV_MODELS_DIR"}
    env.update(PATH=f"{BIN}{os.pathsep}{env.get('PATH', '')}", CI="1", MPLBACKEND="Agg")
    done = subprocess.run(
        [str(BIN / "hnav"), *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, f"hnav {' '.join(args)}: {done.stderr[-2000:]}"


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder of files written by the verbs at a tiny scale."""
    folder = tmp_path_factory.mktemp("formats")
    hnav(folder, "train", *TINY, "name=tiny", "hydra.run.dir=train")
    hnav(folder, "eval", *TINY, "model=tiny", "hydra.run.dir=eval")
    hnav(folder, "run", "debug=smoke", "experiment=fig9_changed_environment", "model=tiny",
         "hydra.run.dir=run")  # fmt: skip
    hnav(folder, "robustness", "reacher=classic", "--seeds", "1", "--workers", "1",
         "--scenarios", "fig7_static_obstacle,fig8_moving_obstacle", "-o", "robustness")  # fmt: skip
    hnav(folder, "compare", "leaderboard=smoke", "run=[classic]", "tasks=[reaching,scenarios]",
         "workers=1", "out_dir=compare")  # fmt: skip
    return folder


def test_every_format_of_the_page_is_checked() -> None:
    assert set(documented()) == {
        "trajectory.h5", "run metrics.json", "ekm.h5", "checkpoint", "training metrics.json",
        "job_status.json", "model folder", "runs.jsonl", "robustness.json",
        "reproduction metrics.json", "benchmark jsonl", "compare results.json",
        "compare runs.jsonl",
    }  # fmt: skip


def test_trajectory_file(written: Path) -> None:
    assert not compare("trajectory.h5", h5_names(written / "run" / "trajectory.h5"))


def test_run_metrics(written: Path) -> None:
    doc = json.loads((written / "run" / "metrics.json").read_text())
    assert not compare("run metrics.json", json_names(doc))


def test_model_file(written: Path) -> None:
    assert not compare("ekm.h5", h5_names(written / "train" / "ekm.h5"))


def test_training_and_eval_metrics(written: Path) -> None:
    found = set()
    for verb in ("train", "eval"):
        found |= json_names(json.loads((written / verb / "metrics.json").read_text()))
    assert not compare("training metrics.json", found)


def test_job_status(written: Path) -> None:
    found = set()
    for verb in ("train", "eval", "run"):
        found |= json_names(json.loads((written / verb / "job_status.json").read_text()))
    assert not compare("job_status.json", found)


def test_named_model_folder(written: Path) -> None:
    files = {p.name for p in (written / "models" / "tiny").iterdir()}
    assert not compare("model folder", files)


def test_robustness_files(written: Path) -> None:
    runs = set()
    for line in (written / "robustness" / "runs.jsonl").read_text().splitlines():
        runs |= json_names(json.loads(line))
    assert not compare("runs.jsonl", runs)
    doc = json.loads((written / "robustness" / "robustness.json").read_text())
    assert not compare("robustness.json", json_names(doc))


def test_leaderboard_files(written: Path) -> None:
    doc = json.loads((written / "compare" / "results.json").read_text())
    assert not compare("compare results.json", json_names(doc))
    runs = set()
    for line in (written / "compare" / "runs.jsonl").read_text().splitlines():
        runs |= json_names(json.loads(line))
    assert not compare("compare runs.jsonl", runs)


def test_checkpoint(tmp_path: Path) -> None:
    from hybridnav.control.ekm import EkmModel, EkmSettings
    from hybridnav.robot.spec import RobotSpec
    from hybridnav.trials.arena import Arena
    from hybridnav.trials.assessment import ReachingMetrics
    from hybridnav.trials.checkpoint import write_checkpoint
    from hybridnav.trials.compiled import run_test
    from hybridnav.trials.protocol import ProtocolSettings, TrialStreams
    from hybridnav.trials.state import start_trial
    from hybridnav.world.files import load_world, resolve_world

    arena = Arena.of(RobotSpec(), load_world(resolve_world("open_field")), 8, "slide", 1024, 128)
    rules = ProtocolSettings(n_trials=1, train_steps=100, test_targets=2)
    streams = TrialStreams.of(0, 0)
    state = start_trial(EkmModel.initial(EkmSettings(), streams.generator("init")), arena, streams)
    state.curve_steps.append(0)
    state.curve.append(ReachingMetrics.of([run_test(state.model, arena, rules, streams)]))
    write_checkpoint(tmp_path / "trial_0.h5", state, "fingerprint")
    assert not compare("checkpoint", h5_names(tmp_path / "trial_0.h5"))


def test_reproduction_document() -> None:
    from hybridnav.io.metrics import Reproduction

    doc = Reproduction.read(ROOT / "results" / "paper" / "metrics.json").to_dict()
    assert not compare("reproduction metrics.json", json_names(doc))


def test_benchmark_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    common = pytest.importorskip("common")  # benchmarks/common.py (pythonpath: benchmarks)
    report = common.Report(str(tmp_path / "bench.jsonl"))
    report.emit("figure", 1.0, "s")
    report.close()
    found = set()
    for line in (tmp_path / "bench.jsonl").read_text().splitlines():
        found |= json_names(json.loads(line))
    assert not compare("benchmark jsonl", found)


def test_the_notation() -> None:
    assert json_names({"a": {"0.005": 1, "b": [{"c": 1}, {"d": 2}]}, "e": {}}) == {
        "a.<epsilon>", "a.b[].c", "a.b[].d", "e",
    }  # fmt: skip
    assert _pattern("scenarios.<scenario>.paper").fullmatch("scenarios.fig7.paper")
    assert not _pattern("scenarios.<scenario>.paper").fullmatch("scenarios.a.b.paper")
