"""The paper's controller as a policy for :class:`~hybridnav.envs.navigation.NavigationEnv`.

:class:`HybridPolicy` runs target reaching, obstacle avoidance and command fusion (Fig. 1) on
the env's observations, at the runtime's periods: c_p is recomputed every
``runtime.reach_period_ms`` and c_o at every step, and each step sends the fused c (Eq. 10).
An RL policy and the EKM then drive the same robot through the same loop and worlds.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from hybridnav.control.avoid import NoAvoider
from hybridnav.control.fusion import WeightedFusion
from hybridnav.envs.base import RobotEnv
from hybridnav.envs.reaching import ReachingEnv
from hybridnav.envs.spaces import ObservationLayout, action_to_wheels, wheels_to_action
from hybridnav.errors import HybridNavError
from hybridnav.protocols import Fusion, ObstacleAvoider, TargetReacher
from hybridnav.runtime.rules import avoidance
from hybridnav.signals import STOP, SensoryInput, WheelSpeeds


@runtime_checkable
class ObservationPolicy(Protocol):
    """A policy on the env's observations: obs -> action in [-1, 1]."""

    def __call__(self, observation: npt.NDArray[Any]) -> npt.NDArray[np.float32]: ...


class HybridPolicy:
    """obs -> action: c = fuse(c_p, c_o) with c_p from u_p and c_o from u_o (§2.2-2.5).

    Stateful: c_p is held between reach ticks, so call :meth:`reset` whenever the env resets.

    Args:
        reacher: target reaching, u_p -> c_p; or a policy on observations (an RL policy
            trained on the reaching env, the oracle) whose action is c_p / c*.  Such a policy
            sees the observation with the IR readings zeroed, as in the open field it learned
            in: the target-reaching module knows nothing of obstacles (§2.2).
        avoider: obstacle avoidance, u_o (raw IR readings) -> c_o.
        fusion: c_p, c_o -> c.
        layout: the env's observation layout, to read u_o and u_p back.
        reach_every_steps: recompute c_p every this many steps (reach period / step period).
    """

    def __init__(
        self,
        reacher: TargetReacher | ObservationPolicy,
        avoider: ObstacleAvoider,
        fusion: Fusion,
        layout: ObservationLayout,
        reach_every_steps: int,
    ) -> None:
        self.reacher = reacher
        self.avoider = avoider
        self._avoid = avoidance(avoider)
        self.fusion = fusion
        self.layout = layout
        self.reach_every_steps = reach_every_steps
        self.reset()

    def reset(self) -> None:
        """Start an episode: the next call is a reach tick."""
        self._steps = 0
        self._c_p = STOP
        reset = getattr(self.reacher, "reset", None)
        if reset is not None:
            reset()

    def __call__(self, observation: npt.NDArray[Any]) -> npt.NDArray[np.float32]:
        """The action, (v_l, v_r) / c* in [-1, 1], for one env step."""
        signals = self.layout.decode(observation)
        if self._steps % self.reach_every_steps == 0:
            if isinstance(self.reacher, ObservationPolicy):
                blind = np.array(observation, dtype=np.float32)
                blind[self.layout.slices["ir"]] = 0.0
                c_p = action_to_wheels(self.reacher(blind), self.layout.max_wheel_speed_mps)
                self._c_p = WheelSpeeds.from_array(c_p)
            else:
                u_p = SensoryInput(float(signals["alpha_rad"]), float(signals["distance_m"]))
                self._c_p = self.reacher.command(u_p)
        self._steps += 1
        c_o = self._avoid(signals["ir"], self._c_p)
        c = self.fusion.fuse(self._c_p, c_o).as_array()
        return wheels_to_action(c, self.layout.max_wheel_speed_mps)


def _navigation_env(env: Any) -> RobotEnv:
    inner = getattr(env, "unwrapped", env)
    if not isinstance(inner, RobotEnv):
        raise HybridNavError(f"env: must be a hybridnav environment, got {type(inner).__name__}")
    return inner


def hybrid_policy(
    env: Any,
    reacher: TargetReacher | ObservationPolicy | None = None,
    reach_period_ms: int | None = None,
) -> HybridPolicy:
    """The architecture ``env`` was composed with (its reacher, avoider and fusion) as a policy.

    In the reaching env (§3.1) the reacher drives alone, as in the protocol: no avoider, and
    c = c_p (beta = 1).

    Args:
        env: a hybridnav env (:class:`NavigationEnv`, :class:`ReachingEnv`), wrapped or not
            (``gymnasium.make`` wraps it).
        reacher: replaces the config's target reacher (e.g. a trained EKM).
        reach_period_ms: how often c_p is recomputed; default ``runtime.reach_period_ms``
            (an RL reacher trained at another control period acts at its own).

    Raises:
        HybridNavError: ``env`` is no hybridnav env, or its reacher is an EKM without a model.
    """
    nav = _navigation_env(env)
    if reacher is None:
        from hybridnav.app.build import check_reacher_model

        check_reacher_model(nav.cfg)
        reacher = nav.runtime.reacher
    settings = nav.settings
    alone = isinstance(nav, ReachingEnv)
    return HybridPolicy(
        reacher=reacher,
        avoider=NoAvoider() if alone else nav.runtime.avoider,
        fusion=WeightedFusion(beta=1.0) if alone else nav.runtime.fusion,
        layout=nav.layout,
        # a step longer than the reach period recomputes c_p at every step
        reach_every_steps=max((reach_period_ms or settings.reach_period_ms) // nav.step_ms, 1),
    )


def ekm_policy(model: str | Path, env: Any, trial: int | None = None) -> HybridPolicy:
    """The paper's controller with a trained EKM (an ``ekm.h5`` from ``hnav train``).

    The EKM reaches for the checkpoint; the env's configured avoider and fusion (Braitenberg,
    beta = 0.7 by default) complete Fig. 1.

    Args:
        model: the model file, or the name of a kept model (``hnav train name=...``).
        env: the env it will drive (wrapped or not).
        trial: which of the file's trials; None: the one with the lowest final E.

    Raises:
        HybridNavError: an unreadable model file, naming it.
    """
    from omegaconf import open_dict

    from hybridnav.app.build import build_reacher

    cfg = _navigation_env(env).cfg.copy()
    with open_dict(cfg):
        cfg.reacher.name = "ekm"
        cfg.model, cfg.model_trial = str(model), trial
    return hybrid_policy(env, reacher=build_reacher(cfg))
