"""A resume is checked before any work: another seed or config is refused, naming what differs,
and the refused folder stays as it was; an accepted one says from which steps it continues."""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import pytest
from hydra import compose, initialize_config_dir

from hybridnav.app import training
from hybridnav.app.training import (
    _fingerprint,
    build_ekm_settings,
    build_protocol,
    build_testbed,
    train,
)
from hybridnav.errors import HybridNavError
from hybridnav.resources import data_dir
from hybridnav.trials.engine import TrialJob, run_trial

TINY = (
    "protocol=smoke",
    "protocol.n_trials=3",
    "protocol.train_steps=400",
    "protocol.test_interval_steps=200",
    "protocol.test_targets=5",
    "protocol.workers=1",
)


def _compose(out: Path, *overrides: str) -> Any:
    with initialize_config_dir(config_dir=str(data_dir("conf")), version_base="1.3"):
        return compose("train", overrides=[*TINY, *overrides, f"paths.output_dir={out}"])


def _killed_run(out: Path, trials: tuple[int, ...]) -> None:
    """What a killed ``train`` leaves: checkpoints at step 200 of some of its trials."""
    cfg = _compose(out)
    settings, testbed, protocol = build_ekm_settings(cfg), build_testbed(cfg), build_protocol(cfg)
    (out / "checkpoints").mkdir(parents=True)
    for r in trials:
        run_trial(
            TrialJob(
                testbed=testbed,
                settings=settings,
                protocol=protocol,
                seed=int(cfg.seed),
                trial=r,
                checkpoint=str(out / "checkpoints" / f"trial_{r}.h5"),
                fingerprint=_fingerprint(cfg),
                stop_after_step=200,
            )
        )


def _snapshot(folder: Path) -> dict[str, tuple[str, int]]:
    return {
        str(p.relative_to(folder)): (
            hashlib.sha256(p.read_bytes()).hexdigest(),
            p.stat().st_mtime_ns,
        )
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


@pytest.mark.parametrize(
    ("override", "named"),
    [
        ("seed=1", "seed (0 there, 1 now)"),
        ("reacher.eta_initial=0.4", "reacher.eta_initial (0.5 there, 0.4 now)"),
    ],
)
def test_a_resume_from_another_config_is_refused_before_any_work(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, override: str, named: str
) -> None:
    killed = tmp_path / "killed"
    _killed_run(killed, (0,))  # trials 1 and 2 have no checkpoint: they would start at once
    before = _snapshot(killed)
    trained: list[int] = []
    monkeypatch.setattr(training, "run_trials", lambda jobs, n: trained.append(len(jobs)))
    with pytest.raises(HybridNavError, match="another configuration or seed") as err:
        train(_compose(tmp_path / "new", f"resume={killed}", override))
    assert named in str(err.value)
    assert "trial_0.h5" in str(err.value)
    assert trained == []  # refused before any trial ran
    assert _snapshot(killed) == before
    assert not (tmp_path / "new" / "checkpoints").exists()


def test_a_resume_says_which_trials_continue_from_which_step(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    killed = tmp_path / "killed"
    _killed_run(killed, (0, 2))
    capsys.readouterr()
    train(_compose(tmp_path / "resumed", f"resume={killed}"))
    printed = capsys.readouterr().out
    assert f"resuming {killed}: trial 0 at step 200, trial 2 at step 200; 1 trial(s) start" in (
        printed
    )
