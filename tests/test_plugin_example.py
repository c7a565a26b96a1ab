"""A third-party plugin package (tests/plugin_example) installs and works through ``hnav``.

The package declares a planner and a target reacher through the ``hybridnav.planners`` and
``hybridnav.reachers`` entry points, and its ``conf/`` folder through ``hybridnav.conf``.  It
is installed once into a folder that only the ``hnav`` subprocesses see (``PYTHONPATH``), so
the test session's own registries stay as shipped.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from importlib.metadata import EntryPoint
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parent / "plugin_example"


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder holding the installed example plugin (package and .dist-info)."""
    pytest.importorskip("hatchling")
    target = tmp_path_factory.mktemp("plugin_site")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            "--quiet",
            "--target",
            str(target),
            str(EXAMPLE),
        ],
        check=True,
        capture_output=True,
        timeout=120,
    )
    assert (target / "hnav_example_plugin" / "conf" / "planner" / "doorways.yaml").is_file()
    return target


def python(site: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """``python ARGS`` with the plugin importable."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(site), env.get("PYTHONPATH")) if p)
    return subprocess.run(
        [sys.executable, *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


def hnav(site: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    """``python -m hybridnav ARGS`` (the ``hnav`` command) with the plugin importable."""
    return python(site, cwd, "-m", "hybridnav", *args)


def test_plan_prints_the_plugin_planners_checkpoints(site: Path, tmp_path: Path) -> None:
    result = hnav(site, tmp_path, "plan", "planner=doorways", "world=three_rooms")
    assert result.returncode == 0, result.stderr
    assert "3 checkpoint(s) from planner doorways in three_rooms" in result.stdout
    # the west doorway, then the lower of the two east ones (the shorter way), then the goal
    assert "1: (0.500, 0.350) m" in result.stdout
    assert "2: (1.000, 0.130) m" in result.stdout
    assert "goal: (1.350, 0.150) m" in result.stdout


def test_run_with_plugin_planner_and_reacher_reaches(site: Path, tmp_path: Path) -> None:
    result = hnav(
        site,
        tmp_path,
        "run",
        "planner=doorways",
        "reacher=proportional",
        "world=three_rooms",
        "horizon_ms=60000",
        f"hydra.run.dir={tmp_path / 'out'}",
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("reached: 3 checkpoint(s)"), result.stdout
    out = tmp_path / "out"
    assert (out / "trajectory.h5").is_file()
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["outcome"] == "reached"
    assert metrics["checkpoints_reached"] == 3
    config = (out / ".hydra" / "config.yaml").read_text()
    assert "name: proportional" in config
    assert "heading_gain: 2.0" in config  # the plugin's conf file, composed


def test_unknown_names_list_the_plugins(site: Path, tmp_path: Path) -> None:
    # a conf option that exists nowhere: the plugin's conf folder is among the options
    result = hnav(site, tmp_path, "plan", "planner=doorway")
    assert result.returncode == 2
    assert "available: cells, direct, doorways, grid, waypoints" in result.stderr
    # a plugin name that exists nowhere: the entry point is among the plugins
    result = hnav(site, tmp_path, "run", "reacher.name=proportionl", f"hydra.run.dir={tmp_path}")
    assert result.returncode == 2
    assert "did you mean 'proportional'" in result.stderr
    assert "proportional" in result.stderr.split("available:")[1]


def test_plugin_conf_keys_are_its_constructor_parameters(site: Path, tmp_path: Path) -> None:
    script = (
        "import yaml\n"
        "from hybridnav.plugins import SLOTS, constructor_parameters, conf_dirs\n"
        "conf = conf_dirs()['example']\n"
        "for path in sorted(conf.glob('*/*.yaml')):\n"
        "    data = yaml.safe_load(path.read_text())\n"
        "    assert '_target_' not in data, path\n"
        "    factory = SLOTS[path.parent.name].factory(data['name'])\n"
        "    assert set(data) - {'name'} == set(constructor_parameters(factory)), path\n"
        "    print(path.parent.name, data['name'])\n"
    )
    result = python(site, tmp_path, "-c", script)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split("\n")[:2] == ["planner doorways", "reacher proportional"]


def _fake_plugin(root: Path, package: str, files: dict[str, str]) -> EntryPoint:
    for rel, text in files.items():
        path = root / package / "conf" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    (root / package / "__init__.py").write_text("raise RuntimeError('imported')\n")
    return EntryPoint(name=package, value=package, group="hybridnav.conf")


def test_conf_discovery_reads_metadata_only_and_builtins_win_a_clash(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from hydra import compose, initialize_config_dir

    from hybridnav.app.overrides import check_overrides, use_plugin_confs
    from hybridnav.plugins import conf_dirs
    from hybridnav.resources import data_dir

    ep = _fake_plugin(
        tmp_path,
        "hnav_clash_plugin",
        {"planner/grid.yaml": "name: direct\n", "planner/mine.yaml": "name: direct\n"},
    )
    missing = EntryPoint(name="gone", value="hnav_not_installed", group="hybridnav.conf")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(
        "hybridnav.plugins.entry_points",
        lambda group: [ep, missing] if group == "hybridnav.conf" else [],
    )
    # found without importing the package (its __init__ raises); a missing one is left out
    assert conf_dirs() == {"hnav_clash_plugin": tmp_path / "hnav_clash_plugin" / "conf"}
    assert "hnav_clash_plugin" not in sys.modules

    check_overrides("plan", ["planner=grid"])
    assert "planner=grid: using the planner/grid.yaml of hybridnav; the one of plugin " in (
        capsys.readouterr().err
    )
    check_overrides("plan", ["planner=mine"])
    assert capsys.readouterr().err == ""

    use_plugin_confs()
    with initialize_config_dir(config_dir=str(data_dir("conf")), version_base="1.3"):
        assert compose("plan", overrides=["planner=grid"]).planner.name == "grid"  # built-in
        assert compose("plan", overrides=["planner=mine"]).planner.name == "direct"  # plugin's
