"""DynamicWindow: the dynamic-window approach (DWA), a classic local-planner baseline.

Fox, Burgard & Thrun (1997), "The dynamic window approach to collision avoidance", IEEE
Robotics & Automation Magazine 4(1): search the commands the motors can reach within one
control period, keep the *admissible* ones (from which the robot can still stop before an
obstacle), and pick the one that best trades heading toward the goal, clearance and speed.
This is the anchor local planner of PythonRobotics' ``dynamic_window_approach`` and of
Nav2's DWB; here it drives the paper's Khepera (Low, Leow & Ang 2002) toward a checkpoint
given in the robot's own frame, among obstacle points the IR sensors return.

Every prediction uses the robot's own motor model (:func:`hybridnav.robot.motors.motor_step`,
the lag's exponential taken once per substep length) and the exact arcs of
:func:`hybridnav.robot.kinematics.drive_step`, at the simulator's 8 ms substeps within the
period, so a noise-free robot does what the planner predicted.  The rollouts are one
compiled (numba) loop over candidates and substeps: the numpy version of the same
arithmetic took 1-5 ms a call, overhead and temporaries on arrays of a few thousand
poses; compiled it is a few hundred microseconds (``benchmarks/bench_dwa.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from numba import njit

from hybridnav._numba_cache import drop_stale_cache
from hybridnav.errors import check_number, reject_unknown_keys
from hybridnav.robot.motors import LAG, MOTOR_MODELS, motor_step
from hybridnav.robot.spec import RobotSpec
from hybridnav.signals import FloatArray, WheelSpeeds

IntArray = npt.NDArray[np.int64]
_STILL_M = 1e-5
"""Final approach: cost [m] of a full-c* command, to break ties (on the goal) toward rest."""
_CHECKED = 4
"""Final approach: candidates whose braking tail is checked before all of them are."""


# ---------------------------------------------------------------------- compiled rollouts

_HERE = Path(__file__).resolve()
drop_stale_cache(__file__, [_HERE, _HERE.parents[1] / "robot" / "motors.py"])
_motor_step = njit(cache=True)(motor_step)

# columns of the kernel's output
BRAKE_CLEAR, REST_X, REST_Y, REST_HEADING, HEADING_ERROR, APPROACH, HELD_CLEAR = range(7)


@njit(cache=True)
def _arc(
    x: float, y: float, ux: float, uy: float, left_m: float, right_m: float, wheel_base_m: float
) -> tuple[float, float, float, float, float]:
    """One substep's exact arc (what :func:`drive_step` drives), with the heading carried
    as a unit vector (ux, uy) rotated by power series instead of four trig calls: an arc of
    length s turning by 2b has the chord ``s sin(b) / b`` along the heading at its middle
    (series exact to ~1e-9 for turns up to 1.2 rad)."""
    turn = (right_m - left_m) / wheel_base_m
    b2 = 0.25 * turn * turn
    sinc_b = 1.0 - b2 / 6.0 * (1.0 - b2 / 20.0 * (1.0 - b2 / 42.0 * (1.0 - b2 / 72.0)))
    cos_b = 1.0 - b2 / 2.0 * (1.0 - b2 / 12.0 * (1.0 - b2 / 30.0 * (1.0 - b2 / 56.0)))
    sin_b = 0.5 * turn * sinc_b
    mx = ux * cos_b - uy * sin_b
    my = ux * sin_b + uy * cos_b
    chord = 0.5 * (left_m + right_m) * sinc_b
    return x + chord * mx, y + chord * my, mx * cos_b - my * sin_b, mx * sin_b + my * cos_b, turn


@njit(cache=True)
def _wheel(
    v_mps: float,
    target_mps: float,
    dt_s: float,
    model: int,
    tau_s: float,
    accel_mps2: float,
    decay: float,
    mean_gain: float,
) -> tuple[float, float]:
    """:func:`motor_step`, with the lag's ``exp`` taken once per substep length (``decay``
    = e^(-dt/tau), ``mean_gain`` = tau (1 - decay) / dt) rather than at every call."""
    if model == LAG:
        gap = v_mps - target_mps
        return target_mps + gap * decay, target_mps + gap * mean_gain
    return _motor_step(v_mps, target_mps, dt_s, model, tau_s, accel_mps2)


@njit(cache=True)
def _nearest(x: float, y: float, obstacles: FloatArray) -> float:
    """Squared distance from (x, y) to the nearest obstacle point (1e300: none)."""
    best = 1e300
    for j in range(obstacles.shape[0]):
        dx = x - obstacles[j, 0]
        dy = y - obstacles[j, 1]
        best = min(best, dx * dx + dy * dy)
    return best


@njit(cache=True)
def _rollouts(
    c: FloatArray,
    v0: FloatArray,
    goal: FloatArray,
    obstacles: FloatArray,
    steps: IntArray,
    dts: FloatArray,
    model: int,
    motor: FloatArray,
    keep2_m: float,
    far: bool,
) -> FloatArray:
    """For each candidate command ``c[i]``: held for the period (``steps[0]`` substeps of
    ``dts[0]``) then braked to zero (``steps[2]`` substeps of ``dts[1]``, then the rest of
    the way in one arc); with ``far``, also held on over the horizon (``steps[1]`` more
    substeps of ``dts[1]``).  ``motor = (tau, accel, wheel_base, c*)``; ``model`` as
    :data:`hybridnav.robot.motors.MOTOR_MODELS`; ``keep2_m`` the squared distance below
    which a pose collides.  Returns ``(n, 7)``: the columns above, distances in metres
    (``APPROACH``: the closest the held trajectory comes to the goal before it collides)."""
    tau, accel, wheel_base = motor[0], motor[1], motor[2]
    dt0, dt1 = dts[0], dts[1]
    decay0, decay1 = math.exp(-dt0 / tau), math.exp(-dt1 / tau)
    gain0, gain1 = tau * (1.0 - decay0) / dt0, tau * (1.0 - decay1) / dt1
    out = np.empty((c.shape[0], 7))
    for i in range(c.shape[0]):
        x = y = heading = 0.0
        ux, uy = 1.0, 0.0
        vl, vr = v0[0], v0[1]
        brake = 1e300
        approach = goal[0] * goal[0] + goal[1] * goal[1]
        blocked = False
        for _ in range(steps[0]):
            vl, ml = _wheel(vl, c[i, 0], dt0, model, tau, accel, decay0, gain0)
            vr, mr = _wheel(vr, c[i, 1], dt0, model, tau, accel, decay0, gain0)
            x, y, ux, uy, turn = _arc(x, y, ux, uy, ml * dt0, mr * dt0, wheel_base)
            heading += turn
            near = _nearest(x, y, obstacles)
            brake = min(brake, near)
            blocked = blocked or near < keep2_m
            if not blocked:
                approach = min(approach, (goal[0] - x) ** 2 + (goal[1] - y) ** 2)
        end = (x, y, ux, uy, heading, vl, vr)
        if far:
            bearing = math.atan2(goal[1] - y, goal[0] - x) - heading
            out[i, HEADING_ERROR] = abs((bearing + math.pi) % (2.0 * math.pi) - math.pi)
            held = brake
            for _ in range(steps[1]):
                vl, ml = _wheel(vl, c[i, 0], dt1, model, tau, accel, decay1, gain1)
                vr, mr = _wheel(vr, c[i, 1], dt1, model, tau, accel, decay1, gain1)
                x, y, ux, uy, turn = _arc(x, y, ux, uy, ml * dt1, mr * dt1, wheel_base)
                near = _nearest(x, y, obstacles)
                held = min(held, near)
                blocked = blocked or near < keep2_m
                if not blocked:
                    approach = min(approach, (goal[0] - x) ** 2 + (goal[1] - y) ** 2)
            out[i, APPROACH] = math.sqrt(approach)
            out[i, HELD_CLEAR] = math.sqrt(held)
        x, y, ux, uy, heading, vl, vr = end
        for _ in range(steps[2]):
            vl, ml = _wheel(vl, 0.0, dt1, model, tau, accel, decay1, gain1)
            vr, mr = _wheel(vr, 0.0, dt1, model, tau, accel, decay1, gain1)
            x, y, ux, uy, turn = _arc(x, y, ux, uy, ml * dt1, mr * dt1, wheel_base)
            heading += turn
            brake = min(brake, _nearest(x, y, obstacles))
        if model == LAG:
            # both wheels decay by the same factor: one arc of constant curvature to rest
            left_m, right_m = vl * tau, vr * tau
        else:
            # constant deceleration; the tail is long enough to stop both (approximately so
            # if not: each wheel's remaining run as one arc)
            left_m, right_m = vl * abs(vl) / (2.0 * accel), vr * abs(vr) / (2.0 * accel)
        x, y, ux, uy, turn = _arc(x, y, ux, uy, left_m, right_m, wheel_base)
        heading += turn
        brake = min(brake, _nearest(x, y, obstacles))
        out[i, BRAKE_CLEAR] = math.sqrt(brake)
        out[i, REST_X], out[i, REST_Y], out[i, REST_HEADING] = x, y, heading
    return out


@njit(cache=True)
def _rest_costs(out: FloatArray, c: FloatArray, goal: FloatArray, shape: FloatArray) -> FloatArray:
    """``(n,)`` final-approach cost of each candidate from its rollout ``out``: the distance
    from its rest point to the goal, stretched a little when the robot would rest facing
    away from it (either way: it may back onto the goal), so that of commands leaving the
    rest point equally far, turning toward it wins; plus a hair (``_STILL_M``) for the
    command's size, so that on the goal it stops rather than spins in place.
    ``shape = (c*, resolution, heading_weight)``."""
    cost = np.empty(c.shape[0])
    for i in range(c.shape[0]):
        dx, dy = goal[0] - out[i, REST_X], goal[1] - out[i, REST_Y]
        error = abs(
            (math.atan2(dy, dx) - out[i, REST_HEADING] + math.pi) % (2.0 * math.pi) - math.pi
        )
        facing = min(error, math.pi - error) / (0.5 * math.pi)
        size = (abs(c[i, 0]) + abs(c[i, 1])) / (2.0 * shape[0])
        cost[i] = math.sqrt(dx * dx + dy * dy) * (1.0 + 0.1 * shape[2] * facing) + _STILL_M * size
    return cost


@njit(cache=True)
def _zoom(
    best: FloatArray,
    best_cost: float,
    half: FloatArray,
    low: FloatArray,
    high: FloatArray,
    levels: int,
    samples: int,
    shape: FloatArray,
    v0: FloatArray,
    goal: FloatArray,
    obstacles: FloatArray,
    steps: IntArray,
    dts: FloatArray,
    model: int,
    motor: FloatArray,
    keep2_m: float,
    threshold_m: float,
) -> FloatArray:
    """The final approach's fine search: ``levels`` times, a ``samples`` x ``samples`` grid
    over ``best +- half`` (within the window, shaped as the motors take commands), the best
    admissible one kept, and ``half`` shrunk to one grid spacing."""
    c_star, resolution = shape[0], shape[1]
    trial = np.empty((samples * samples, 2))
    best = best.copy()
    half = half.copy()
    for _ in range(levels):
        for a in range(samples):
            for b in range(samples):
                k = a * samples + b
                for w, off in ((0, a), (1, b)):
                    v = best[w] + half[w] * (2.0 * off / (samples - 1) - 1.0)
                    v = min(max(v, low[w]), high[w])
                    v = min(max(v, -c_star), c_star)
                    if resolution > 0.0:
                        limit = math.floor(c_star / resolution + 1e-9)
                        v = min(max(round(v / resolution), -limit), limit) * resolution
                    trial[k, w] = v
        out = _rollouts(trial, v0, goal, obstacles, steps, dts, model, motor, keep2_m, False)
        cost = _rest_costs(out, trial, goal, shape)
        for k in range(trial.shape[0]):
            if out[k, BRAKE_CLEAR] >= threshold_m and cost[k] < best_cost:
                best_cost = cost[k]
                best[0], best[1] = trial[k, 0], trial[k, 1]
        for w in range(2):
            half[w] *= 2.0 / (samples - 1)
    return best


@dataclass(frozen=True, slots=True)
class DwaSettings:
    """The tunables of :class:`DynamicWindow`.

    Attributes:
        period_s: how long each command is held: the control period (the paper's 128 ms
            obstacle-avoidance tick).
        horizon_s: how far ahead each candidate is rolled out, the command held throughout
            (Fox et al.'s constant-velocity arc, here with the motor lag); scores progress
            and clearance.
        samples_per_wheel: candidate targets per wheel across the dynamic window (an odd
            count puts the zero command on the grid).
        predict_substep_s: integration step within the first period (the kinematic
            simulator's 8 ms, so the predicted rest point is the one the simulator reaches).
        horizon_substep_s: integration step of the rest of the horizon and of the braking
            tail (coarser: it only scores and checks collisions).
        heading_weight: weight of the heading error toward the goal after one period (and
            the tie-break toward facing the goal in the final approach).
        clearance_weight: weight of the lack of clearance along the held trajectory.
        speed_weight: weight of the shortfall of forward speed from c*.
        goal_distance_weight: weight of the closest approach to the goal along the held
            trajectory (truncated at its first collision), relative to the distance now.
        safety_margin_m: a candidate is rejected when its braking trajectory brings the
            body within ``radius + safety_margin_m`` of an obstacle point.
        clearance_cap_m: clearance beyond this counts as free space (no further reward).
        slow_down_distance_m: within this distance of the goal the planner stops rewarding
            speed and progress and chooses by the predicted rest point (the final approach).
        refine_levels: zoom levels of the final approach's fine search around the best
            candidate (each shrinks the search box to one spacing of the previous grid).
        refine_samples: candidates per wheel at each zoom level.
        braking_s: length of the braking tail checked for collisions (the lag decays to
            e^-3 of its speed within 3 tau = 0.6 s; the remainder is added in closed form).
    """

    period_s: float = 0.128
    horizon_s: float = 1.0
    samples_per_wheel: int = 9
    predict_substep_s: float = 0.008
    horizon_substep_s: float = 0.032
    heading_weight: float = 1.0
    clearance_weight: float = 0.5
    speed_weight: float = 0.3
    goal_distance_weight: float = 2.0
    safety_margin_m: float = 0.003
    clearance_cap_m: float = 0.05
    slow_down_distance_m: float = 0.04
    refine_levels: int = 6
    refine_samples: int = 5
    braking_s: float = 0.6

    def __post_init__(self) -> None:
        for name in (
            "period_s",
            "predict_substep_s",
            "horizon_substep_s",
            "clearance_cap_m",
            "braking_s",
        ):
            check_number(f"dwa.{name}", getattr(self, name), gt=0)
        check_number("dwa.horizon_s", self.horizon_s, ge=self.period_s)
        for name in (
            "heading_weight",
            "clearance_weight",
            "speed_weight",
            "goal_distance_weight",
            "safety_margin_m",
            "slow_down_distance_m",
        ):
            check_number(f"dwa.{name}", getattr(self, name), ge=0)
        check_number("dwa.predict_substep_s", self.predict_substep_s, le=self.period_s)
        check_number("dwa.samples_per_wheel", self.samples_per_wheel, ge=2, integer=True)
        check_number("dwa.refine_levels", self.refine_levels, ge=0, integer=True)
        check_number("dwa.refine_samples", self.refine_samples, ge=3, integer=True)

    @classmethod
    def from_mapping(cls, params: dict[str, Any]) -> DwaSettings:
        """Build from a config mapping, naming an unknown key and its nearest valid one."""
        reject_unknown_keys(params, [f.name for f in fields(cls)], "dwa")
        return cls(**params)


class DynamicWindow:
    """A DWA local planner for a differential-drive robot with lagging motors.

    **The window.** Fox et al.'s dynamic window is the set of velocities reachable within
    one period under bounded acceleration.  For the ``accel`` motor model that is literally
    a box ``v0 +- a T`` per wheel (clipped to c*), and the candidate targets are sampled in
    it.  For the first-order lag the motors accept any target in ``[-c*, c*]``, but the
    wheel speed after the period is ``v1 = c + (v0 - c) e^(-T/tau)``: the window of
    *reachable speeds* is ``[-c*, c*]`` shrunk toward the current ``v0`` by the factor
    ``1 - e^(-T/tau)`` (0.47 with T = 128 ms, tau = 0.2 s).  Every target in ``[-c*, c*]``
    is therefore a candidate, and it is scored by the motion it really produces, lag
    included: never as if the wheels jumped to the target.

    **Admissible commands.** Fox et al. keep only velocities from which the robot can stop
    before the nearest obstacle.  Here that is tested directly: each candidate is held for
    one period and then commanded to zero, and the whole braking trajectory must keep the
    body ``radius + safety_margin_m`` from every obstacle point (or, if the robot is already
    closer than that, no closer than it is now).  The held trajectory over ``horizon_s``
    only scores clearance and progress, so a goal in front of a wall can still be reached.

    **Scoring.** Far from the goal a candidate costs ``heading_weight * |heading error| /
    pi + goal_distance_weight * closest approach / distance now + speed_weight * (1 -
    forward speed / c*) + clearance_weight * (1 - clearance / cap)``.  Within
    ``slow_down_distance_m`` the search switches to the final approach: the command whose
    predicted *rest point* (held one period, then zero) lies nearest the goal wins, found by
    zooming the candidate grid around the best one (``refine_levels``).  The command
    ``(0, 0)`` keeps the rest point where it is, so in a noise-free world each tick's rest
    point is no farther than the last; the robot comes to rest on the goal, not past it.

    **No way out.** If every candidate's braking trajectory comes too close, the one that
    keeps the largest clearance wins (typically backing off or turning in place).

    The planner is pure: its only state is the robot and the settings.
    """

    def __init__(self, robot: RobotSpec, settings: DwaSettings | None = None) -> None:
        self.robot = robot
        self.settings = s = settings if settings is not None else DwaSettings()
        self._c_star = robot.max_wheel_speed_mps
        self._lag = robot.motor_model == "lag"
        n_fine = max(1, round(s.period_s / s.predict_substep_s))
        n_hold = max(0, math.ceil((s.horizon_s - s.period_s) / s.horizon_substep_s - 1e-9))
        n_brake = max(1, math.ceil(s.braking_s / s.horizon_substep_s - 1e-9))
        if not self._lag:
            # long enough for a wheel at c* to stop at the acceleration limit
            stop_s = robot.max_wheel_speed_mps / robot.max_accel_mps2
            n_brake = max(n_brake, math.ceil(stop_s / s.horizon_substep_s - 1e-9) + 1)
        n_coarse = max(1, round(s.period_s / s.horizon_substep_s))
        # far from the goal the period is integrated coarsely too: only the rest point
        # needs the simulator's fine substeps
        self._steps = {
            True: np.array([n_coarse, n_hold, n_brake], dtype=np.int64),
            False: np.array([n_fine, 0, n_brake], dtype=np.int64),
        }
        self._dts_s = {
            True: np.array([s.period_s / n_coarse, s.horizon_substep_s]),
            False: np.array([s.period_s / n_fine, s.horizon_substep_s]),
        }
        # farthest a braking trajectory, or a held one, can take the body's centre
        if self._lag:
            stop_m = self._c_star * robot.motor_time_constant_s
        else:
            stop_m = self._c_star**2 / (2.0 * robot.max_accel_mps2)
        self._reach_m = {
            False: self._c_star * s.period_s + stop_m,
            True: self._c_star * max(s.horizon_s, s.period_s) + stop_m + s.clearance_cap_m,
        }
        self._model = MOTOR_MODELS[robot.motor_model]
        self._motor = np.array(
            [robot.motor_time_constant_s, robot.max_accel_mps2, robot.wheel_base_m]
        )
        self._keep_m = robot.radius_m + s.safety_margin_m
        self._cost_shape = np.array([self._c_star, robot.command_resolution_mps, s.heading_weight])

    # ------------------------------------------------------------------ public

    def command(self, goal_body_m: Any, obstacles_body_m: Any, wheels_mps: Any) -> WheelSpeeds:
        """The wheel command to hold for the next period.

        Args:
            goal_body_m: ``(2,)`` the checkpoint in the body frame (x forward, y left) [m].
            obstacles_body_m: ``(k, 2)`` obstacle points in the body frame [m]; k may be 0.
            wheels_mps: ``(2,)`` the wheel speeds now ``(v_l, v_r)`` [m/s].

        Returns:
            The command, each wheel within ``[-c*, c*]``.
        """
        goal = np.asarray(goal_body_m, dtype=np.float64).reshape(2)
        obstacles = np.ascontiguousarray(obstacles_body_m, dtype=np.float64).reshape(-1, 2)
        v0 = np.asarray(wheels_mps, dtype=np.float64).reshape(2)
        low, high = self._window(v0)
        candidates = self._grid(low, high, self.settings.samples_per_wheel)
        candidates = np.vstack([candidates, np.clip(v0, low, high), np.clip(0.0, low, high)])
        candidates = self._shape(candidates)
        threshold = self._threshold(obstacles)
        d_now = float(np.hypot(goal[0], goal[1]))
        if d_now <= self.settings.slow_down_distance_m:
            best = self._final_approach(candidates, v0, goal, obstacles, threshold, low, high)
        else:
            best = self._travel(candidates, v0, goal, obstacles, threshold, d_now)
        return WheelSpeeds(
            float(np.clip(best[0], -self._c_star, self._c_star)),
            float(np.clip(best[1], -self._c_star, self._c_star)),
        )

    def rest_pose(self, command_mps: Any, wheels_mps: Any) -> FloatArray:
        """``(3,)`` body-frame pose ``(x_m, y_m, heading_rad)`` where the robot comes to rest
        if it holds ``command_mps`` for one period from wheel speeds ``wheels_mps`` and is
        commanded zero afterwards: what the final approach aims at the goal."""
        c = self._shape(np.asarray(command_mps, dtype=np.float64).reshape(1, 2))
        v0 = np.asarray(wheels_mps, dtype=np.float64).reshape(2)
        out = self._rollouts(c, v0, np.zeros(2), np.zeros((0, 2)), far=False)
        return np.array(out[0, REST_X : REST_HEADING + 1])

    # ------------------------------------------------------------------ the window

    def _window(self, v0: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Per-wheel bounds of the candidate targets (see the class docstring)."""
        c_star = self._c_star
        if self._lag:
            return np.full(2, -c_star), np.full(2, c_star)
        reach = self.robot.max_accel_mps2 * self.settings.period_s
        return np.clip(v0 - reach, -c_star, c_star), np.clip(v0 + reach, -c_star, c_star)

    @staticmethod
    def _grid(low: FloatArray, high: FloatArray, n: int) -> FloatArray:
        """``(n * n, 2)`` targets evenly spaced over the box ``[low, high]``."""
        ll, rr = np.meshgrid(
            np.linspace(low[0], high[0], n), np.linspace(low[1], high[1], n), indexing="ij"
        )
        return np.stack([ll.ravel(), rr.ravel()], axis=1)

    def _shape(self, c: FloatArray) -> FloatArray:
        """Candidates as the motors take them: saturated at c*, rounded to the resolution
        (:func:`hybridnav.robot.motors.shape_command`, vectorised)."""
        c_star, resolution = self._c_star, self.robot.command_resolution_mps
        c = np.clip(c, -c_star, c_star)
        if resolution > 0.0:
            limit = math.floor(c_star / resolution + 1e-9)
            c = np.clip(np.round(c / resolution), -limit, limit) * resolution
        return np.ascontiguousarray(c, dtype=np.float64)

    def _threshold(self, obstacles: FloatArray) -> float:
        """The clearance a braking trajectory must keep: radius + margin, or, when the robot
        is already closer than that, no closer than now (so it may still back away)."""
        if len(obstacles) == 0:
            return self._keep_m
        now = float(np.sqrt(np.min(np.sum(obstacles**2, axis=1))))
        return min(self._keep_m, now - 1e-9)

    def _rollouts(
        self,
        c: FloatArray,
        v0: FloatArray,
        goal: FloatArray,
        obstacles: FloatArray,
        far: bool,
        tail: bool = True,
    ) -> FloatArray:
        """The compiled rollouts, given only the obstacle points a trajectory can reach."""
        obstacles = self._reachable(obstacles, far)
        out: FloatArray = _rollouts(
            c,
            v0,
            goal,
            obstacles,
            self._steps_for(obstacles, far, tail),
            self._dts_s[far],
            self._model,
            self._motor,
            self._keep_m**2,
            far,
        )
        return out

    def _reachable(self, obstacles: FloatArray, far: bool) -> FloatArray:
        """The obstacle points some candidate's trajectory could come near."""
        if len(obstacles) == 0:
            return obstacles
        near = np.sum(obstacles**2, axis=1) <= (self._reach_m[far] + self._keep_m) ** 2
        return np.ascontiguousarray(obstacles[near])

    def _steps_for(self, obstacles: FloatArray, far: bool, tail: bool) -> IntArray:
        steps = self._steps[far]
        if (len(obstacles) == 0 or not tail) and self._lag:
            # nothing to collide with: the lag's rest pose is exact without the braking tail
            steps = steps * np.array([1, 1, 0])
        return steps

    # ------------------------------------------------------------------ travelling

    def _travel(
        self,
        c: FloatArray,
        v0: FloatArray,
        goal: FloatArray,
        obstacles: FloatArray,
        threshold: float,
        d_now: float,
    ) -> FloatArray:
        """Far from the goal: the admissible candidate of least cost (Fox et al.'s
        objective as a cost: heading, progress, speed and clearance)."""
        s = self.settings
        out = self._rollouts(c, v0, goal, obstacles, far=True)
        admissible = out[:, BRAKE_CLEAR] >= threshold
        if not admissible.any():
            return np.asarray(c[int(np.argmax(out[:, BRAKE_CLEAR]))], dtype=np.float64)
        free = np.clip(out[:, HELD_CLEAR] - self._keep_m, 0.0, s.clearance_cap_m)
        forward = 0.5 * (c[:, 0] + c[:, 1]) / self._c_star
        cost = (
            s.heading_weight * out[:, HEADING_ERROR] / math.pi
            + s.goal_distance_weight * out[:, APPROACH] / d_now
            + s.speed_weight * (1.0 - forward)
            + s.clearance_weight * (1.0 - free / s.clearance_cap_m)
        )
        return np.asarray(c[int(np.argmin(np.where(admissible, cost, np.inf)))], dtype=np.float64)

    # ------------------------------------------------------------------ final approach

    def _rest(
        self,
        c: FloatArray,
        v0: FloatArray,
        goal: FloatArray,
        obstacles: FloatArray,
        tail: bool = True,
    ) -> tuple[FloatArray, FloatArray]:
        """``(n,)`` rest cost and ``(n,)`` braking clearance of each candidate (without the
        ``tail``: of the period and the rest pose only, an upper bound, but the same cost;
        see :func:`_rest_costs`)."""
        out = self._rollouts(c, v0, goal, obstacles, far=False, tail=tail)
        cost: FloatArray = _rest_costs(out, c, goal, self._cost_shape)
        return cost, out[:, BRAKE_CLEAR]

    def _best_rest(
        self,
        c: FloatArray,
        v0: FloatArray,
        goal: FloatArray,
        obstacles: FloatArray,
        threshold: float,
    ) -> tuple[int, float]:
        """Index and cost of the admissible candidate of least rest cost (index -1: none).

        The braking tail is what costs, so candidates are ranked without it and the tail
        checked for the best few only; all of them only if those few all collide."""
        cost, upper = self._rest(c, v0, goal, obstacles, tail=False)
        cost = np.where(upper >= threshold, cost, np.inf)
        if not len(obstacles) or not np.isfinite(cost).any():
            i = int(np.argmin(cost))
            return (i, float(cost[i])) if np.isfinite(cost[i]) else (-1, math.inf)
        for few in (np.argsort(cost)[:_CHECKED], np.arange(len(c))):
            few = few[np.isfinite(cost[few])]
            _, clearance = self._rest(c[few], v0, goal, obstacles)
            ok = few[clearance >= threshold]
            if len(ok):
                i = int(ok[np.argmin(cost[ok])])
                return i, float(cost[i])
        return -1, math.inf

    def _final_approach(
        self,
        candidates: FloatArray,
        v0: FloatArray,
        goal: FloatArray,
        obstacles: FloatArray,
        threshold: float,
        low: FloatArray,
        high: FloatArray,
    ) -> FloatArray:
        """The admissible command whose rest point lies nearest the goal: the best of the
        grid, then a zoom around it, each level shrinking the box to one grid spacing."""
        s = self.settings
        i, best_cost = self._best_rest(candidates, v0, goal, obstacles, threshold)
        if i < 0:
            _, clearance = self._rest(candidates, v0, goal, obstacles)
            return np.asarray(candidates[int(np.argmax(clearance))], dtype=np.float64)
        start = candidates[i]
        half = (high - low) / (s.samples_per_wheel - 1)
        obstacles = self._reachable(obstacles, far=False)
        best: FloatArray = _zoom(
            start,
            best_cost,
            half,
            low,
            high,
            s.refine_levels,
            s.refine_samples,
            self._cost_shape,
            v0,
            goal,
            obstacles,
            self._steps_for(obstacles, far=False, tail=False),
            self._dts_s[False],
            self._model,
            self._motor,
            self._keep_m**2,
            threshold,
        )
        # the zoom ranked without the braking tail: check it, for the winner only
        if len(obstacles) and not np.array_equal(best, start):
            _, clearance = self._rest(best[None, :], v0, goal, obstacles)
            if clearance[0] < threshold:
                best = start
        return np.asarray(best, dtype=np.float64)
