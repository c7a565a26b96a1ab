"""Two recorded runs, made once per session, for the run-figure, animation and value tests."""

from __future__ import annotations

import pytest
from run_records import record_run

from hybridnav.io.trajectory import TrajectoryRecord


@pytest.fixture(scope="session")
def changing(tmp_path_factory: pytest.TempPathFactory) -> TrajectoryRecord:
    """A 20 s run through the world whose lower doorway closes at 8.192 s."""
    return record_run("three_rooms_changing", tmp_path_factory.mktemp("changing"))


@pytest.fixture(scope="session")
def moving(tmp_path_factory: pytest.TempPathFactory) -> TrajectoryRecord:
    """A 20 s run past the obstacle circling in the middle room."""
    return record_run("three_rooms_moving_obstacle", tmp_path_factory.mktemp("moving"))
