"""The command line's rough edges, each pinned: an output folder per invocation, keys nothing
reads refused, start and goal from the command line, --version, short verb help, --video,
where named models are looked for, a closed pipe, and Ctrl-C."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from cli_helpers import TINY_TRAINING, hnav
from typer.testing import CliRunner

from hybridnav import __version__
from hybridnav.app.build import build_reacher
from hybridnav.app.config import compose, fresh_folder
from hybridnav.app.overrides import check_overrides
from hybridnav.cli import app
from hybridnav.errors import EXIT_BROKEN_PIPE, EXIT_INTERRUPTED, HybridNavError
from hybridnav.io.trajectory import read_trajectory

runner = CliRunner()


def _start(*args: str, cwd: Path, stdout: int | None = None) -> subprocess.Popen[str]:
    """``hnav ARGS`` in a session of its own, so a Ctrl-C can reach it and its workers.

    Its stdout goes to a file unless asked for (an unread pipe fills and blocks it).
    """
    sink = stdout
    if stdout is None:
        sink = os.open(cwd / f"stdout-{time.monotonic_ns()}.txt", os.O_WRONLY | os.O_CREAT)
    try:
        return subprocess.Popen(
            [sys.executable, "-m", "hybridnav", *args],
            cwd=cwd,
            stdout=sink,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
    finally:
        if stdout is None:
            os.close(sink)  # the child has its own copy


def _lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.strip()]


# -- 1. every invocation its own folder ----------------------------------------------------------


def test_a_fresh_folder_is_never_shared(tmp_path: Path) -> None:
    first, second = fresh_folder(tmp_path / "stamp"), fresh_folder(tmp_path / "stamp")
    assert (first.name, second.name) == ("stamp", "stamp-2")
    assert first.is_dir()
    assert second.is_dir()


def test_two_runs_started_at_once_keep_both_and_touch_no_earlier_folder(tmp_path: Path) -> None:
    # earlier folders hold every stamp of the next minute: each run must make one of its own
    now = time.time()
    taken = [
        tmp_path / "results" / "run" / time.strftime("%Y-%m-%d_%H-%M-%S", time.localtime(now + k))
        for k in range(60)
    ]
    for folder in taken:
        folder.mkdir(parents=True)
        (folder / "mine.txt").write_text("an earlier run's\n")
    runs = [
        _start("run", "debug=smoke", f"seed={s}", cwd=tmp_path, stdout=subprocess.PIPE)
        for s in (1, 2)
    ]
    outs = [p.communicate(timeout=300) for p in runs]
    assert [p.returncode for p in runs] == [0, 0], outs
    written = [
        Path(line.split()[1])
        for out, _ in outs
        for line in out.splitlines()
        if "trajectory.h5" in line
    ]
    folders = {w.parent for w in written}
    assert len(folders) == 2
    assert not folders & set(taken)
    assert {read_trajectory(w).attrs["seed"] for w in written} == {1, 2}
    for folder in taken:
        assert [p.name for p in folder.iterdir()] == ["mine.txt"]


def test_a_sweep_claims_its_folder_too(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from hybridnav.app.config import claim_output_folder

    def claim(verb: str, args: list[str]) -> list[str]:
        return claim_output_folder(verb, args, check_overrides(verb, args))

    monkeypatch.chdir(tmp_path)
    claimed = [claim("train", ["-m", "seed=0,1"]) for _ in range(2)]
    folders = [a[-1].split("=", 1)[1] for a in claimed]
    assert all(a[-1].startswith("hydra.sweep.dir=") for a in claimed)
    assert folders[0] != folders[1]
    assert all(Path(f).is_dir() and "/multirun/" in f for f in folders)
    assert claim("run", ["hydra.run.dir=x"]) == ["hydra.run.dir=x"]
    assert claim("run", ["--cfg", "job"]) == ["--cfg", "job"]
    assert claim("plan", []) == []


# -- 3. keys nothing reads; start and goal --------------------------------------------------------


@pytest.mark.parametrize(
    ("verb", "override", "named"),
    [
        ("plan", "+goal=[1.2,0.4]", r"\+goal: hnav plan reads no key goal \(did you mean 'goal_m'"),
        ("run", "+worl=three_rooms", r"\+worl: hnav run reads no key worl \(did you mean 'world'"),
        ("run", "+paths.scratch=1", r"\+paths.scratch: hnav run reads no key"),
        ("train", "++stop_early=1", r"\+stop_early: hnav train reads no key"),
    ],
)
def test_a_new_key_nothing_reads_is_refused(verb: str, override: str, named: str) -> None:
    with pytest.raises(HybridNavError, match=named):
        check_overrides(verb, [override])


def test_new_keys_that_mean_something_pass() -> None:
    check_overrides("run", ["+hydra.job.env_set.X=1"])  # Hydra's own
    cfg = compose("run", ["+reacher.bogus=1"])
    with pytest.raises(HybridNavError, match=r"not a parameter of reacher 'classic'"):
        build_reacher(cfg)  # the plugin checks its own


def test_the_plus_hint_is_given_only_for_a_plugins_key() -> None:
    with pytest.raises(HybridNavError) as err:
        check_overrides("run", ["worl=three_rooms"])
    assert "+worl" not in str(err.value)
    with pytest.raises(HybridNavError, match=r"goes in with \+reacher.bogus=") as err:
        check_overrides("run", ["reacher.bogus=1"])


def test_plan_takes_start_and_goal_from_the_command_line(tmp_path: Path) -> None:
    result = hnav("plan", "start=[0.3,0.3]", "goal_m=[1.2,0.4]", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "goal: (1.200, 0.400) m" in result.stdout
    refused = hnav("plan", "goal_m=[0.5,0.2]", cwd=tmp_path)  # inside the wall at x = 0.5
    assert refused.returncode == 2
    assert re.fullmatch(
        r"hnav: error: .*goal_m: expected a point in free space.*\n", refused.stderr
    )


def test_run_takes_start_and_goal_and_its_trajectory_keeps_them(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = hnav(
        "run", "start=[0.2,0.3,1.0]", "goal_m=[0.9,0.35]", f"hydra.run.dir={out}", cwd=tmp_path
    )
    assert result.returncode == 0, result.stderr
    record = read_trajectory(out / "trajectory.h5")
    world = record.world()
    assert (world.start.x_m, world.start.y_m, world.start.heading_rad) == (0.2, 0.3, 1.0)
    assert list(world.goal_m) == [0.9, 0.35]
    first = record.events.pose[0]
    assert tuple(first[:2]) == pytest.approx((0.2, 0.3), abs=1e-9)
    assert record.attrs["outcome"] == "reached"
    final = record.events.pose[-1]
    assert ((final[0] - 0.9) ** 2 + (final[1] - 0.35) ** 2) ** 0.5 < 0.02


# -- 11-13. --version, verb help, --video, the models folder --------------------------------------


def test_version_prints_the_version_and_commit() -> None:
    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0
    assert re.fullmatch(
        rf"hnav {re.escape(__version__)} \(commit [0-9a-f]{{40}}(-dirty)?\)\n|"
        rf"hnav {re.escape(__version__)} \(commit unknown\)\n",
        result.output,
    )


@pytest.mark.parametrize(
    ("verb", "composed", "absent"),
    [
        ("run", ("sim", "planner", "reacher", "avoider", "fusion"), ("protocol",)),
        ("plan", ("robot", "planner"), ("sim", "reacher", "avoider", "protocol")),
        ("train", ("sim", "reacher", "protocol"), ("planner", "avoider", "fusion")),
        ("eval", ("sim", "protocol"), ("reacher", "planner", "avoider")),
    ],
)
def test_verb_help_is_short_with_examples_outputs_and_its_own_groups(
    verb: str, composed: tuple[str, ...], absent: tuple[str, ...]
) -> None:
    result = runner.invoke(app, [verb, "--help"])
    assert result.exit_code == 0
    text = result.output
    assert len(text.splitlines()) <= 45
    assert "Examples:" in text
    assert "Outputs:" in text
    groups = text.split("Config groups")[1].split("Settings")[0]
    listed = {line.split()[0] for line in groups.splitlines()[1:] if line.strip()}
    assert set(composed) <= listed
    assert not set(absent) & listed
    assert "_target_" not in text
    assert "hydra:" not in text  # no config dump


def test_video_implies_animate(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert hnav("run", "debug=smoke", f"hydra.run.dir={out}", cwd=tmp_path).returncode == 0
    result = runner.invoke(
        app, ["replay", str(out / "trajectory.h5"), "--video", "gif", "--fps", "2"]
    )
    assert result.exit_code == 0, result.output
    assert (out / "replay.gif").stat().st_size > 0
    bad = runner.invoke(app, ["replay", str(out / "trajectory.h5"), "--video", "avi"])
    assert bad.exit_code == 2


def test_a_missing_named_model_says_where_it_looked_and_how_to_move_it(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != "HNAV_MODELS_DIR"}
    result = subprocess.run(
        [sys.executable, "-m", "hybridnav", "run", "reacher=ekm", "model=ekm16"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert result.returncode == 2
    assert f"in {(tmp_path / 'models').resolve()}/" in result.stderr
    assert "HNAV_MODELS_DIR=DIR" in result.stderr


# -- 9. a closed pipe ----------------------------------------------------------------------------


def test_a_reader_that_goes_away_ends_hnav_quietly(tmp_path: Path) -> None:
    proc = _start(
        "run",
        "debug=smoke",
        f"hydra.run.dir={tmp_path / 'run'}",
        cwd=tmp_path,
        stdout=subprocess.PIPE,
    )
    assert proc.stdout is not None
    proc.stdout.readline()  # `| head -1`
    proc.stdout.close()
    _, err = proc.communicate(timeout=300)
    assert "Traceback" not in err
    assert "BrokenPipeError" not in err
    assert proc.returncode in (0, -signal.SIGPIPE, EXIT_BROKEN_PIPE)


# -- 6. Ctrl-C -----------------------------------------------------------------------------------


def _interrupt_when(proc: subprocess.Popen[str], *ready: Path, settle_s: float = 0.0) -> None:
    """Ctrl-C ``settle_s`` after every ``ready`` path exists."""
    timeout_s = 240.0
    deadline = time.monotonic() + timeout_s
    try:
        while not all(path.exists() for path in ready):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, f"{ready} did not appear"
            time.sleep(0.2)
    except BaseException:
        os.killpg(proc.pid, signal.SIGKILL)
        raise
    time.sleep(settle_s)
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole group


def test_ctrl_c_in_train_keeps_the_checkpoints_and_says_how_to_resume(tmp_path: Path) -> None:
    out = tmp_path / "train"
    long = [
        a for a in TINY_TRAINING if not a.startswith(("protocol.train_steps", "protocol.n_trials"))
    ]
    proc = _start(
        "train",
        *long,
        "protocol.train_steps=2000000",
        "protocol.n_trials=2",
        "protocol.workers=2",
        f"hydra.run.dir={out}",
        cwd=tmp_path,
    )
    _interrupt_when(proc, out / "checkpoints" / "trial_0.h5", out / "checkpoints" / "trial_1.h5")
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == EXIT_INTERRUPTED
    assert "Traceback" not in err
    assert "KeyboardInterrupt" not in err
    assert _lines(err) == [
        f"hnav: interrupted: kept the checkpoints of 2 trial(s) in {out / 'checkpoints'}; "
        f"continue with: hnav train resume={out}"
    ]
    assert not (out / "ekm.h5").exists()
    assert '"status": "interrupted"' in (out / "job_status.json").read_text()


def test_ctrl_c_in_run_writes_nothing_final(tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = _start(
        "run", "fusion.beta=0", "horizon_ms=36000000", f"hydra.run.dir={out}", cwd=tmp_path
    )
    # into the run itself (or, on a loaded machine, just before it)
    _interrupt_when(proc, out / "run.log", settle_s=2.0)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == EXIT_INTERRUPTED
    (line,) = _lines(err)
    assert line.startswith("hnav: interrupted: ")
    assert f"nothing final was written in {out}" in line
    assert not (out / "trajectory.h5").exists()
    assert not [p.name for p in out.iterdir() if ".tmp" in p.name]


def test_ctrl_c_in_a_sweep_says_which_jobs_completed(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    proc = _start(
        "run",
        "-m",
        "fusion.beta=0",
        "horizon_ms=36000000",
        "seed=0,1",
        f"hydra.sweep.dir={out}",
        cwd=tmp_path,
    )
    # both jobs have begun (a second more: Hydra's own set-up in each is done)
    _interrupt_when(proc, out / "0" / "run.log", out / "1" / "run.log", settle_s=1.0)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == EXIT_INTERRUPTED
    assert "Traceback" not in err
    assert _lines(err)[-1] == (
        f"hnav: interrupted: 0 of 2 job(s) of the sweep in {out} completed, their files whole; "
        "the others wrote nothing final"
    )


def test_exit_codes_are_distinct() -> None:
    assert len({2, 3, 4, EXIT_INTERRUPTED, EXIT_BROKEN_PIPE}) == 5


def test_model_trial_without_a_model_is_refused(tmp_path: Path) -> None:
    from hybridnav.app.training import train

    with pytest.raises(HybridNavError, match=r"^model_trial: not used without model="):
        build_reacher(compose("run", ["model_trial=1"]))
    cfg = compose("train", [*TINY_TRAINING, "model_trial=1", f"paths.output_dir={tmp_path}"])
    with pytest.raises(HybridNavError, match=r"^model_trial: not used without init_model="):
        train(cfg)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize(
    "args",
    [
        ["replay", "any.h5", "--fps", "0"],
        ["robustness", "--workers", "-3"],
        ["robustness", "--seeds", "0"],
    ],
)
def test_option_values_that_would_be_ignored_or_misread_are_refused(args: list[str]) -> None:
    result = runner.invoke(app, args)
    assert result.exit_code == 2
    assert "Invalid value" in result.output
