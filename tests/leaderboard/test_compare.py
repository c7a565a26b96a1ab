"""hnav compare: every controller on every task, one table, files that say what made them."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hybridnav.app.config import compose
from hybridnav.errors import HybridNavError
from hybridnav.leaderboard.compare import compare, task_specs
from hybridnav.leaderboard.controllers import Context, controllers
from hybridnav.leaderboard.tasks import TaskSpec, run_task, summarise

CLASSIC = ["ekm_indirect", "ekm_direct", "classic", "oracle", "dwa"]


@pytest.fixture(scope="module")
def smoke_board(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("compare")
    cfg = compose("compare", ["leaderboard=smoke", f"out_dir={out}", f"run=[{','.join(CLASSIC)}]"])
    compare(cfg)
    return out, json.loads((out / "results.json").read_text())


def test_the_smoke_board_has_a_row_per_controller_and_task(
    smoke_board: tuple[Path, dict[str, Any]],
) -> None:
    out, document = smoke_board
    rows = {(r["controller"], r["task"]) for r in document["rows"]}
    assert rows == {(c, t) for c in CLASSIC for t in ("reaching", "scenarios", "suite")}
    for name in ("REPORT.md", "results.json", "runs.jsonl", "compare.png"):
        assert (out / name).stat().st_size > 0
    report = (out / "REPORT.md").read_text()
    for c in CLASSIC:
        assert f"`{c}`" in report
    # every result file says what made it
    assert document["schema"] == "hybridnav.compare"
    assert document["seed"] == 0
    assert (
        "leaderboard" not in document["config_yaml"] or "task_settings" in document["config_yaml"]
    )
    assert document["git_commit"]


def test_rows_are_computed_from_the_episodes(smoke_board: tuple[Path, dict[str, Any]]) -> None:
    out, document = smoke_board
    records = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    for row in document["rows"]:
        mine = [
            r for r in records if r["controller"] == row["controller"] and r["task"] == row["task"]
        ]
        assert mine
        if row["task"] == "reaching":
            final = np.concatenate([r["final_m"] for r in mine])
            assert row["E_mm"] == pytest.approx(1000 * final.mean())
            assert row["success"] == pytest.approx(np.mean(final < 0.005))
        else:
            assert row["success"] == pytest.approx(
                np.mean([r["outcome"] == "reached" for r in mine])
            )
            assert row["contacts"] == pytest.approx(np.mean([r["contacts"] for r in mine]))


def test_kept_models_are_reused(smoke_board: tuple[Path, dict[str, Any]]) -> None:
    out, document = smoke_board
    ekm = next(r for r in document["rows"] if r["controller"] == "ekm_indirect")
    assert ekm["training_sim_hours"] == pytest.approx(2 * 3000 * 1.024 / 3600)  # smoke protocol
    cfg = compose(
        "compare", ["leaderboard=smoke", f"out_dir={out}", "run=[ekm_indirect]", "tasks=[reaching]"]
    )
    before = (out / "models" / "ekm_indirect" / "ekm.h5").stat().st_mtime_ns
    compare(cfg)
    again = json.loads((out / "results.json").read_text())
    (row,) = again["rows"]
    assert row["training_source"].startswith("kept model")
    assert (out / "models" / "ekm_indirect" / "ekm.h5").stat().st_mtime_ns == before
    assert row["E_mm"] == pytest.approx(ekm["E_mm"])  # the same model, seed and targets


def test_the_oracle_rests_closer_than_a_5_mm_tolerance_on_the_protocols_targets() -> None:
    context = Context(models_dir=Path("unused"))
    oracle = controllers.create({"name": "oracle"})
    oracle.prepare(context)
    row = summarise("reaching", run_task(TaskSpec("reaching", 1, targets=10), oracle, 0))
    assert row["E_mm"] < 3.0
    assert row["P_5mm"] == 1.0
    assert row["capped"] == 0.0
    assert 6.0 < row["T_25mm"] < 10.0  # hnav eval's oracle: 7.66 steps/m


def test_dwa_reaches_the_paper_worlds_without_a_trained_model() -> None:
    dwa = controllers.create({"name": "dwa"})
    records = run_task(TaskSpec("scenarios", 2, worlds=("three_rooms_static_obstacle",)), dwa, 0)
    assert [r["outcome"] for r in records] == ["reached", "reached"]
    assert all(r["path_m"] >= r["shortest_m"] for r in records)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["tasks=[reachin]"], "tasks: unknown task 'reachin'"),
        (["run=[nobody]"], "run: no controller 'nobody'"),
        (["controllers.ekm_indirect.mapping=sideways"], "controller.mapping"),
        (["controllers.ppo_1s_10k.algorithm=dqn"], "controller.algorithm"),
        (
            ["+controllers.dwa.speed=3"],
            "controllers.dwa.speed: not a parameter of controller 'dwa'",
        ),
    ],
)
def test_bad_leaderboard_configs_are_one_line_errors(
    overrides: list[str], message: str, tmp_path: Path
) -> None:
    with pytest.raises(HybridNavError, match=message):
        compare(compose("compare", ["leaderboard=smoke", f"out_dir={tmp_path}", *overrides]))
    assert not (tmp_path / "results.json").exists()


def test_task_specs_follow_the_config() -> None:
    specs = task_specs(compose("compare", []))
    assert [s.name for s in specs] == ["reaching", "scenarios", "suite"]
    assert specs[0].episodes == 5
    assert specs[0].targets == 50
    assert specs[2].count == 50


def test_a_kept_ekm_trained_otherwise_is_trained_again(
    smoke_board: tuple[Path, dict[str, Any]],
) -> None:
    out, _ = smoke_board
    kept = out / "models" / "ekm_direct" / "ekm.h5"
    before = kept.read_bytes()
    cfg = compose(
        "compare",
        ["leaderboard=smoke", f"out_dir={out}", "run=[ekm_direct]", "tasks=[reaching]", "seed=1"],
    )
    compare(cfg)
    (row,) = json.loads((out / "results.json").read_text())["rows"]
    assert row["training_source"] == "trained here"  # seed 0's model is not seed 1's
    assert kept.read_bytes() != before
