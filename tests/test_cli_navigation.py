"""hnav plan / run / replay / robustness from the command line: output, files, exit codes."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from cli_helpers import hnav

ROOT = Path(__file__).resolve().parents[1]


def test_plan_prints_the_papers_three_checkpoints_and_draws_them(tmp_path: Path) -> None:
    paper = ("planner.checkpoint_margin_m=0", "planner.doorway_approach_m=0",
             "planner.portal_points=midpoint")  # fmt: skip
    result = hnav("plan", "world=three_rooms", *paper, "draw=plan.png", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    points = re.findall(r"\((\d\.\d+), (\d\.\d+)\) m", result.stdout)
    assert [(float(x), float(y)) for x, y in points] == [(0.5, 0.35), (1.0, 0.13), (1.35, 0.15)]
    assert (tmp_path / "plan.png").stat().st_size > 10_000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.png"]  # nothing else written


def test_plan_with_another_planner_and_start(tmp_path: Path) -> None:
    result = hnav("plan", "world=three_rooms", "planner=direct", "start=[0.3,0.2]", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "1 checkpoint(s) from planner direct" in result.stdout


def test_plan_of_an_unreachable_goal_says_so_in_one_line_and_exits_3(
    tmp_path: Path, sealed_world: Path
) -> None:
    result = hnav("plan", f"world={sealed_world}", cwd=tmp_path)
    assert result.returncode == 3
    lines = result.stdout.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("unreachable: planner cells finds no way")


def test_run_of_an_unreachable_goal_records_it_and_exits_3(
    tmp_path: Path, sealed_world: Path
) -> None:
    result = hnav(
        "run", f"world={sealed_world}", "reacher=classic", "paths.output_dir=out",
        cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 3, result.stderr
    doc = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert doc["outcome"] == "unreachable"
    assert (tmp_path / "out" / "trajectory.h5").is_file()


def test_run_replay_and_animate_a_scenario(tmp_path: Path) -> None:
    result = hnav(
        "run", "experiment=fig9_changed_environment", "reacher=classic", "horizon_ms=40960",
        "paths.output_dir=fig9", cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "wrote fig9/trajectory.h5" in result.stdout
    replay = hnav("replay", "fig9/trajectory.h5", "--animate", cwd=tmp_path)
    assert replay.returncode == 0, replay.stderr
    for name in ("replay.png", "replay.pdf", "replay.gif"):
        assert (tmp_path / "fig9" / name).stat().st_size > 1000, name
        assert f"wrote fig9/{name}" in replay.stdout
    elsewhere = hnav("replay", "fig9/trajectory.h5", "-o", "figs", cwd=tmp_path)
    assert elsewhere.returncode == 0
    assert (tmp_path / "figs" / "replay.png").is_file()


def test_replay_of_a_missing_or_foreign_file_is_one_line_exit_2(tmp_path: Path) -> None:
    missing = hnav("replay", "nope.h5", cwd=tmp_path)
    assert missing.returncode == 2
    assert len(missing.stderr.strip().splitlines()) == 1
    assert "nope.h5" in missing.stderr
    (tmp_path / "junk.h5").write_bytes(b"not hdf5")
    junk = hnav("replay", "junk.h5", cwd=tmp_path)
    assert junk.returncode == 2
    assert "junk.h5" in junk.stderr


def test_scenario_with_the_ekm_but_no_model_is_one_line_exit_2(tmp_path: Path) -> None:
    result = hnav("run", "experiment=fig7_static_obstacle", cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        "hnav: error: model: reacher=ekm needs a trained map: pass model=PATH (an ekm.h5 from "
        "hnav train, or a kept model's name), or run with reacher=classic"
    ]


@pytest.mark.parametrize("bad", ["experiment=fig10", "avoider.threshold=2"])
def test_bad_navigation_overrides_are_one_line_exit_2(tmp_path: Path, bad: str) -> None:
    result = hnav("run", bad, "reacher=classic", cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_robustness_writes_its_table(tmp_path: Path) -> None:
    result = hnav(
        "robustness", "reacher=classic", "horizon_ms=61440", "--seeds", "2",
        "--scenarios", "plain_three_rooms,fig8_moving_obstacle", "--workers", "1",
        "--out", "rb", cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    runs = [json.loads(line) for line in (tmp_path / "rb" / "runs.jsonl").read_text().splitlines()]
    # 2 seeds x (plain: nominal only, nothing to randomise; fig8: nominal and randomised)
    assert len(runs) == 6
    assert {(r["scenario"], r["variant"]) for r in runs} == {
        ("plain_three_rooms", "nominal"),
        ("fig8_moving_obstacle", "nominal"),
        ("fig8_moving_obstacle", "randomised"),
    }
    table = (tmp_path / "rb" / "robustness.md").read_text()
    assert "| plain_three_rooms | nominal | 2 |" in table
    doc = json.loads((tmp_path / "rb" / "robustness.json").read_text())
    assert len(doc["table"]) == 3


def test_robustness_on_the_ci_sized_generated_suite(tmp_path: Path) -> None:
    """The suite's first 10 worlds, as the cheap reacher drives them: one row for the suite."""
    result = hnav(
        "robustness", "--suite", "floorplans_ci", "--seeds", "1", "reacher=classic",
        "--out", "suite", cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    runs = [
        json.loads(line) for line in (tmp_path / "suite" / "runs.jsonl").read_text().splitlines()
    ]
    assert sorted(r["world"] for r in runs) == [f"floorplans-{i:03d}" for i in range(10)]
    (row,) = json.loads((tmp_path / "suite" / "robustness.json").read_text())["table"]
    assert (row["scenario"], row["worlds"], row["runs"]) == ("floorplans", 10, 10)
    assert row["success_rate"] >= 0.9, runs


def test_robustness_on_a_world_file_labels_its_rows_by_the_world(tmp_path: Path) -> None:
    world = tmp_path / "mine.yaml"
    world.write_text(
        (ROOT / "worlds" / "three_rooms.yaml")
        .read_text()
        .replace("name: three_rooms", "name: mine")
    )
    result = hnav(
        "robustness", "--worlds", str(world), "--seeds", "1", "reacher=classic",
        "--out", "rb", cwd=tmp_path,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "| mine | nominal | 1 |" in (tmp_path / "rb" / "robustness.md").read_text()
