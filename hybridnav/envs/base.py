"""What the hybridnav environments share: the config they are built from, their spaces, the action.

Each env composes the ``run`` verb's config as ``hnav run`` does (robot, backend, planner,
runtime rules), so a result in the env is a result of the configured system.  The spaces are
those of :mod:`hybridnav.envs.spaces`, the same in every world.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from os import PathLike
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from hybridnav.app.build import Experiment, build_experiment
from hybridnav.envs.spaces import AlphaEncoding, ObsArray, ObservationLayout, action_to_wheels
from hybridnav.errors import HybridNavError, check_number
from hybridnav.signals import Observation, SensoryInput, WheelSpeeds
from hybridnav.world.files import resolve_world


class RobotEnv(gym.Env[ObsArray, ObsArray]):
    """The configured robot and backend behind a gymnasium API with the shared spaces.

    Args:
        world: what :func:`~hybridnav.envs.config.compose_run_config` takes.
        sim: the same.
        overrides: the same.
        alpha_encoding: ``angle`` (α / π) or ``sincos`` (:mod:`hybridnav.envs.spaces`).
        distance_scale_m: the checkpoint distance the observation maps to 1/2.
        render_mode: ``None`` or ``"rgb_array"``.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 8}  # noqa: RUF012
    step_ms: int
    """How long each action is held [ms]."""

    def __init__(
        self,
        world: str | PathLike[str] | None,
        sim: str | Mapping[str, Any] | None,
        overrides: Sequence[str],
        alpha_encoding: AlphaEncoding,
        distance_scale_m: float,
        render_mode: str | None,
    ) -> None:
        from hybridnav.envs.config import compose_run_config

        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise HybridNavError(f"render_mode: must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.cfg = compose_run_config(world, sim, overrides)
        try:
            resolve_world(str(self.cfg.world))
        except HybridNavError as err:
            raise HybridNavError(f"world: {err}") from err
        experiment = build_experiment(self.cfg)
        self.experiment: Experiment = experiment
        self.runtime = experiment.runtime
        self.robot = experiment.robot
        self.initial_world = experiment.world
        self.sim = self.runtime.sim
        self.settings = self.runtime.settings
        self.layout = ObservationLayout.of(self.robot, alpha_encoding, distance_scale_m)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        low, high = self.layout.bounds()
        self.observation_space = spaces.Box(low, high, dtype=np.float32)

    @property
    def max_wheel_speed_mps(self) -> float:
        """c*: an action of 1 commands this wheel speed."""
        return self.robot.max_wheel_speed_mps

    def _checked_period_ms(self, name: str, value: int) -> int:
        check_number(name, value, gt=0, integer=True)
        if value % self.sim.substep_ms:
            raise HybridNavError(
                f"{name}={value} is not a multiple of sim.substep_ms={self.sim.substep_ms}"
            )
        return value

    def _command(self, action: Any) -> WheelSpeeds:
        """The wheel speeds an action in [-1, 1] asks for (clipped to the box)."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,) or not np.all(np.isfinite(a)):
            raise HybridNavError(
                f"action: must be two finite numbers (v_l, v_r) / c* in [-1, 1], got {action!r}"
            )
        return WheelSpeeds.from_array(action_to_wheels(a, self.max_wheel_speed_mps))

    def _encode(self, obs: Observation, u_p: SensoryInput) -> ObsArray:
        return self.layout.encode(obs.ir, u_p.alpha_rad, u_p.d_m, obs.wheels.as_array())

    def close(self) -> None:
        """Release the simulator backend (pybullet's client); calling it twice is harmless."""
        self.sim.close()  # every backend's close() is idempotent (sim.contract checks it)


def as_array(value: Any, name: str, *sizes: int) -> npt.NDArray[np.float64]:
    """A reset option as a float array of one of ``sizes`` entries, named if it is not."""
    try:
        a = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        a = np.empty(0)
    if a.size not in sizes or not np.all(np.isfinite(a)):
        want = " or ".join(str(n) for n in sizes)
        raise HybridNavError(f"options[{name!r}]: expected {want} finite numbers, got {value!r}")
    return a


def reject_unknown_options(options: Mapping[str, Any], known: Sequence[str]) -> None:
    """Name a reset option nothing reads."""
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise HybridNavError(
            f"options: unknown key(s) {', '.join(map(repr, unknown))}; known: {', '.join(known)}"
        )
