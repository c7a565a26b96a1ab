"""The pybullet backend drives like the kinematic one: the same commands, open loop, noise off.

The tolerances (``benchmarks/parity.py``: ``TOLERANCES``, with what was measured beside each)
sit about twice above what the backends measure (``benchmarks/bench_bullet.py --parity``
prints the table).  The wheel-speed difference is mostly when each backend reads its
encoders: pybullet reports the speed of the last physics step (the lag's mean over it), the
kinematic backend the speed at its end, c* substep / (2 tau) apart after a step change.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("pybullet")

import parity

from hybridnav.protocols import SimBackend
from hybridnav.robot.spec import RobotSpec
from hybridnav.runtime.rules import REACHED, RuntimeSettings
from hybridnav.sim.contract import check_backend
from hybridnav.sim.kinematic import KinematicBackend
from hybridnav.world.files import load_world, resolve_world

pytestmark = pytest.mark.bullet

ROBOT = RobotSpec(noise=False)


SEQUENCES = parity.TOLERANCES["sequences"]
REPLAY = parity.TOLERANCES["replay"]
REFERENCE_SLIP_MM = 0.1
"""The slip measure on the slip-free kinematic backend (measured: under 0.02 mm)."""


@pytest.fixture(scope="module")
def open_field():  # type: ignore[no-untyped-def]
    return load_world(resolve_world("open_field"))


@pytest.fixture(scope="module")
def recorded() -> parity.RecordedRun:
    """The classic reacher's noise-free run through plain_three_rooms (no model needed), with
    the paper's navigation (the sequence the tolerances below were measured on)."""
    return parity.recorded_run(None, overrides=("navigation=paper",))


def _pair(preset: str, **params: object) -> dict[str, SimBackend]:
    return {
        "kinematic": parity.sim_backend("kinematic"),
        preset: parity.sim_backend(preset, **params),
    }


def _close(backends: dict[str, SimBackend]) -> None:
    for backend in backends.values():
        backend.close()


def test_sequences_hold_commands_within_c_star_and_arcs_have_their_radius() -> None:
    sequences = parity.command_sequences(ROBOT)
    assert {"straight_full", "straight_half", "reverse", "spin_left", "spin_right", "stop_go"} <= (
        set(sequences)
    )
    c = ROBOT.max_wheel_speed_mps
    for commands in sequences.values():
        assert len(commands) == 80
        assert all(ms == parity.HOLD_MS for ms, _ in commands)
        assert all(max(abs(w.left_mps), abs(w.right_mps)) <= c for _, w in commands)
    for name, radius_m in (("arc_left_r50mm", 0.05), ("arc_right_r100mm", -0.1)):
        w = sequences[name][0][1]
        speed, turn = 0.5 * (w.left_mps + w.right_mps), (w.right_mps - w.left_mps)
        assert speed * ROBOT.wheel_base_m / turn == pytest.approx(radius_m)
    stop_go = [w.left_mps for _, w in sequences["stop_go"]]
    assert stop_go.count(0.0) == 40
    assert stop_go.count(c) == 40


@pytest.mark.parametrize("preset", sorted(SEQUENCES))
def test_every_sequence_agrees_with_kinematic(open_field, preset: str) -> None:
    backends = _pair(preset)
    try:
        rows = [
            parity.compare(commands, backends, open_field, open_field.start, name=name, robot=ROBOT)
            for name, commands in parity.command_sequences(ROBOT).items()
        ]
    finally:
        _close(backends)
    failures = [problem for row in rows for problem in SEQUENCES[preset].exceeded(row)]
    assert not failures, "\n".join([*failures, parity.parity_table(rows)])
    assert not any(row.contact for row in rows)
    assert all(row.reference_slip_mm < REFERENCE_SLIP_MM for row in rows)
    # the sequences did go somewhere: a straight run at c* for 10.24 s covers 1.6 m
    straight = next(row for row in rows if row.sequence == "straight_full")
    assert straight.path_length_m == pytest.approx(1.606, abs=0.005)


def test_recording_backend_honours_the_contract() -> None:
    check_backend(lambda: parity.RecordingBackend(KinematicBackend()))


def test_recording_backend_replays_the_run_exactly_on_kinematic(recorded) -> None:
    result = recorded.result
    assert result.outcome == REACHED
    assert sum(ms for ms, _ in recorded.commands) == result.duration_ms
    trace = parity.run_trace(
        recorded.commands, KinematicBackend(), recorded.world, recorded.start, recorded.robot
    )
    np.testing.assert_allclose(trace.pose[-1], result.final_pose.as_array(), atol=1e-9)


@pytest.mark.parametrize("preset", ["kinematic", "pybullet"])
def test_observing_more_often_changes_nothing(open_field, preset: str) -> None:
    commands = parity.command_sequences(ROBOT, n_commands=12)["stop_go"]
    backend = parity.sim_backend(preset)
    try:
        coarse = parity.run_trace(commands, backend, open_field, open_field.start, ROBOT, 128)
        fine = parity.run_trace(commands, backend, open_field, open_field.start, ROBOT, 8)
    finally:
        backend.close()
    np.testing.assert_array_equal(coarse.t_ms, fine.t_ms[::16])
    np.testing.assert_allclose(coarse.pose, fine.pose[::16], rtol=0, atol=1e-12)
    np.testing.assert_allclose(coarse.wheels_mps, fine.wheels_mps[::16], rtol=0, atol=1e-12)


@pytest.mark.parametrize("preset", sorted(REPLAY))
def test_recorded_run_replays_on_pybullet_and_still_ends_at_the_goal(recorded, preset) -> None:
    backends = _pair(preset)
    try:
        traces = {
            name: parity.run_trace(
                recorded.commands, backend, recorded.world, recorded.start, recorded.robot, 8
            )
            for name, backend in backends.items()
        }
    finally:
        _close(backends)
    row = parity.compare_traces("plain_three_rooms", traces, recorded.robot)
    failures = REPLAY[preset].exceeded(row)
    assert not failures, "\n".join([*failures, parity.parity_table([row])])
    assert not row.contact
    # the kinematic run stopped 3.7 mm from the goal; the replays stop 3.2-3.8 mm from it
    miss_m = float(np.linalg.norm(traces[preset].pose[-1, :2] - recorded.world.goal_m))
    assert miss_m < RuntimeSettings().goal_tolerance_m


class _WideAxle(KinematicBackend):
    """A kinematic robot whose wheels sit 10 % further apart than the spec says."""

    def reset(self, world, robot, start, rng):  # type: ignore[no-untyped-def]
        return super().reset(
            world, replace(robot, wheel_base_m=1.1 * robot.wheel_base_m), start, rng
        )


@pytest.mark.parametrize(
    ("sequence", "other", "field", "at_least"),
    [
        # 5e-5 N m cannot give the robot the lag's 0.8 m/s^2: measured 52 mm behind
        ("straight_full", {"max_wheel_torque_nm": 5e-5}, "max_position_mm", 20.0),
        # tyres at 0.05 spin up faster than the ground lets the robot: measured 10.6 %
        ("stop_go", {"wheel_friction": 0.05}, "slip_pct", 5.0),
        # measured 75 deg
        ("spin_left", "wide axle", "max_heading_deg", 20.0),
    ],
    ids=["torque_limit", "slippery_tyres", "wide_axle"],
)
def test_comparison_catches_a_real_difference(open_field, sequence, other, field, at_least) -> None:
    if other == "wide axle":
        backends: dict[str, SimBackend] = {
            "kinematic": KinematicBackend(),
            "wide axle": _WideAxle(),
        }
    else:
        backends = _pair("pybullet", **other)
    commands = parity.command_sequences(ROBOT, n_commands=20)[sequence]
    try:
        row = parity.compare(commands, backends, open_field, open_field.start, name=sequence)
    finally:
        _close(backends)
    assert getattr(row, field) > at_least
    assert SEQUENCES["pybullet_fast"].exceeded(row)  # even the looser tolerance catches it


def test_table_and_json_rows(open_field) -> None:
    commands = parity.command_sequences(ROBOT, n_commands=4)["spin_left"]
    backends = {
        "kinematic": KinematicBackend(),
        "kinematic numpy": KinematicBackend(engine="numpy"),
    }
    row = parity.compare(commands, backends, open_field, open_field.start, name="spin_left")
    assert row.max_position_mm < 1e-6
    (doc,) = parity.rows_as_dicts([row])
    assert doc["sequence"] == "spin_left"
    assert doc["backend"] == "kinematic numpy"
    json.dumps(doc, allow_nan=False)
    lines = parity.parity_table([row, row]).splitlines()
    assert len(lines) == 4
    assert lines[2].startswith("| spin_left | kinematic numpy vs kinematic |")
