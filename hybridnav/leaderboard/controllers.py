"""The leaderboard's controllers: each prepares itself once (trains or loads) and then gives a
policy for any env.

A controller is chosen by name from :data:`controllers` (third parties: the entry-point group
``hybridnav.controllers``).  Its :meth:`Controller.prepare` trains, or reuses what an earlier
run kept in the leaderboard's ``models/`` folder, and says how much simulated experience and
wall time that took; :meth:`Controller.policy` then builds the policy for one env.  In the
navigation tasks a *reaching* controller (the EKMs, the classic and oracle reachers, RL trained
on the reaching env) is the paper's target-reaching module: the env's Braitenberg avoider and
fusion complete Fig. 1 around it, as in ``hnav run``.  A *navigating* controller (DWA, RL
trained on navigation) drives alone.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

from hybridnav.errors import HybridNavError, check_number
from hybridnav.plugins import Registry

controllers = Registry(
    "controller", "hybridnav.controllers", ("hybridnav.leaderboard.controllers",)
)

REACH_PERIOD_S = 1.024


@dataclass(frozen=True, slots=True)
class Preparation:
    """What a controller's training cost: simulated robot time, wall time, where it came from."""

    sim_hours: float = 0.0
    wall_s: float = 0.0
    source: str = "no training"


@dataclass(frozen=True, slots=True)
class Context:
    """What every controller prepares in: the leaderboard's folder, seed and scale.

    Attributes:
        models_dir: where trained models are kept and looked for (reused when present).
        seed: the leaderboard's seed (training and evaluation draw from it).
        protocol: the conf/protocol option the EKMs train with (``paper``, ``smoke``).
        workers: processes for training.
        retrain: train even if a kept model is there.
    """

    models_dir: Path
    seed: int = 0
    protocol: str = "paper"
    workers: int = 0
    retrain: bool = False
    rl: dict[str, Any] = field(default_factory=dict)


class Policy(Protocol):
    """obs -> action in [-1, 1]; ``reset()`` at each episode's start."""

    def __call__(self, observation: Any) -> Any: ...

    def reset(self) -> None: ...


class Controller(Protocol):
    """A leaderboard row's controller."""

    navigates: bool
    """Drives alone in navigation (True) or is the target-reaching module of Fig. 1."""
    period_ms: int | None
    """The period it acts at; None: the reach period for a reacher, the avoidance period for a
    navigating controller (the envs' own steps)."""

    def prepare(self, context: Context) -> Preparation:
        """Train, or load what a kept model holds; the cost of the training."""
        ...

    def policy(self, env: Any) -> Policy:
        """The policy for ``env`` (after :meth:`prepare`)."""
        ...


def _module(env: Any, reacher: Any, reach_period_ms: int | None = None) -> Policy:
    """``reacher`` as Fig. 1's target-reaching module in ``env`` (alone in the reaching env),
    acting every ``reach_period_ms`` (default: the runtime's reach period)."""
    from hybridnav.envs.policy import hybrid_policy

    return hybrid_policy(env, reacher, reach_period_ms=reach_period_ms)


def _trained_by(model: Any, cfg: Any) -> bool:
    """Whether a kept model was trained as ``cfg`` would train it: the same seed, protocol
    (the number of worker processes aside) and EKM settings, as a kept RL policy must match
    its recipe."""
    from hybridnav.app.training import build_ekm_settings, build_protocol

    def plain(value: Any) -> Any:
        return json.loads(json.dumps(value))

    protocol = plain(asdict(build_protocol(cfg)))
    found = plain(json.loads(str(model.attrs.get("protocol_json", "{}"))))
    for p in (protocol, found):
        p.pop("workers", None)
    return (
        int(model.attrs.get("seed", -1)) == int(cfg.seed)
        and found == protocol
        and plain(model.settings.as_dict()) == plain(build_ekm_settings(cfg).as_dict())
    )


@controllers.register("ekm")
class EkmController:
    """A trained EKM (``hnav train``, the §3.1 protocol): the indirect or the direct mapping.

    Args:
        mapping: ``indirect`` (conf/reacher ``ekm``) or ``direct`` (``ekm_direct``).
        model: a model file to use instead of training one.
    """

    navigates = False
    period_ms = None

    def __init__(self, mapping: str = "indirect", model: str | None = None) -> None:
        if mapping not in ("indirect", "direct"):
            raise HybridNavError(f"controller.mapping: must be indirect or direct, got {mapping!r}")
        self.mapping = mapping
        self.model = model
        self.model_path: Path | None = None

    def prepare(self, context: Context) -> Preparation:
        from hybridnav.app.config import compose
        from hybridnav.app.training import train
        from hybridnav.io.ekm_file import read_model

        if self.model is not None:
            self.model_path = Path(self.model)
            return self._experience(read_model(self.model_path), f"model {self.model}", 0.0)
        out = context.models_dir / f"ekm_{self.mapping}"
        path = out / "ekm.h5"
        reacher = "ekm" if self.mapping == "indirect" else "ekm_direct"
        cfg = compose(
            "train",
            [
                f"reacher={reacher}",
                f"protocol={context.protocol}",
                f"seed={context.seed}",
                f"protocol.workers={context.workers}",
                f"paths.output_dir={out}",
            ],
        )
        if path.is_file() and not context.retrain:
            kept = read_model(path)
            if _trained_by(kept, cfg):
                self.model_path = path
                return self._experience(kept, f"kept model {out.name}/ekm.h5", 0.0)
        started = time.perf_counter()
        self.model_path = Path(train(cfg))  # the model file it wrote
        return self._experience(
            read_model(self.model_path), "trained here", time.perf_counter() - started
        )

    @staticmethod
    def _experience(model: Any, source: str, wall_s: float) -> Preparation:
        """Every trial's training ticks count: the best trial is chosen after all trained."""
        steps = int(model.attrs["n_trials"]) * int(model.attrs["training_steps"])
        return Preparation(steps * REACH_PERIOD_S / 3600.0, wall_s, source)

    def policy(self, env: Any) -> Policy:
        from hybridnav.envs.policy import ekm_policy

        if self.model_path is None:
            raise RuntimeError("prepare() first")
        return ekm_policy(self.model_path, env)


@controllers.register("classic")
class ClassicController:
    """The classic reacher (turn toward the checkpoint, cover it in one tick) as Fig. 1's module."""

    navigates = False
    period_ms = None

    def prepare(self, context: Context) -> Preparation:
        return Preparation()

    def policy(self, env: Any) -> Policy:
        from hybridnav.control.classic import ClassicReacher

        inner = env.unwrapped
        robot = inner.robot
        reacher = ClassicReacher(
            max_wheel_speed_mps=robot.max_wheel_speed_mps,
            wheel_base_m=robot.wheel_base_m,
            reach_period_ms=inner.settings.reach_period_ms,
        )
        return _module(env, reacher)


@controllers.register("oracle")
class OracleController:
    """The exact-model oracle of ``hnav eval`` as Fig. 1's target-reaching module.

    Args:
        grid: commands per axis of each of its three searches.
    """

    navigates = False
    period_ms = None

    def __init__(self, grid: int = 15) -> None:
        self.grid = int(check_number("controller.grid", grid, ge=3, integer=True))

    def prepare(self, context: Context) -> Preparation:
        return Preparation()

    def policy(self, env: Any) -> Policy:
        from hybridnav.envs.baselines import OracleReach

        return _module(env, OracleReach(env, grid=self.grid))


@controllers.register("dwa")
class DwaController:
    """A dynamic-window local planner (Fox, Burgard & Thrun 1997) driving alone."""

    navigates = True
    period_ms = None

    def prepare(self, context: Context) -> Preparation:
        return Preparation()

    def policy(self, env: Any) -> Policy:
        from hybridnav.envs.baselines import DwaPolicy

        return DwaPolicy(env)


@controllers.register("rl")
class RlController:
    """An RL policy (PPO or SAC) trained for a budget of simulated time on one env.

    Args:
        algorithm: ``ppo`` or ``sac``.
        train_env: the gymnasium id it trains on: ``hybridnav/Reaching-v1`` makes it a
            target-reaching module; a navigation id makes it drive alone.
        steps: the training budget in env steps.
        hyperparameters: the library's keyword arguments for this row, over the config's
            ``rl.<algorithm>`` (e.g. SAC's ``train_freq``).
        env_kwargs: keyword arguments of the training env, e.g. ``step_ms``: the control
            period the policy acts at (in the leaderboard's tasks too).
        policy_file: a saved policy to use instead of training.
    """

    def __init__(
        self,
        algorithm: str = "ppo",
        train_env: str = "hybridnav/Reaching-v1",
        steps: int = 100_000,
        hyperparameters: dict[str, Any] | None = None,
        env_kwargs: dict[str, Any] | None = None,
        policy_file: str | None = None,
    ) -> None:
        from hybridnav.leaderboard.rl import ALGORITHMS

        if algorithm not in ALGORITHMS:
            raise HybridNavError(
                f"controller.algorithm: must be one of {', '.join(ALGORITHMS)}, got {algorithm!r}"
            )
        self.algorithm = algorithm
        self.train_env = train_env
        self.steps = int(check_number("controller.steps", steps, ge=1, integer=True))
        self.hyperparameters = dict(hyperparameters or {})
        self.env_kwargs = dict(env_kwargs or {})
        step = self.env_kwargs.get("step_ms")
        self.period_ms: int | None = None if step is None else int(step)
        self.policy_file = policy_file
        self.navigates = train_env != "hybridnav/Reaching-v1"
        self._model: Any = None

    def prepare(self, context: Context) -> Preparation:
        from hybridnav.leaderboard import rl

        if self.policy_file is not None:
            self._model, meta = rl.load(Path(self.policy_file))
            return Preparation(meta["sim_hours"], 0.0, f"policy {self.policy_file}")
        options = dict(context.rl)
        options[self.algorithm] = {**(options.get(self.algorithm) or {}), **self.hyperparameters}
        options["env_kwargs"] = self.env_kwargs
        wanted = rl.recipe(self.algorithm, self.train_env, self.steps, context.seed, options)
        path = context.models_dir / f"{rl.policy_name(wanted)}.zip"
        if path.is_file() and not context.retrain:
            self._model, meta = rl.load(path)
            if rl.recipe_of(meta) == wanted:
                return Preparation(meta["sim_hours"], 0.0, f"kept policy {path.name}")
        started = time.perf_counter()
        self._model, meta = rl.train(
            self.algorithm, self.train_env, self.steps, context.seed, path, options
        )
        return Preparation(meta["sim_hours"], time.perf_counter() - started, "trained here")

    def policy(self, env: Any) -> Policy:
        from hybridnav.leaderboard.rl import RlPolicy

        if self._model is None:
            raise RuntimeError("prepare() first")
        act = RlPolicy(self._model)
        if self.navigates:
            return act
        # Fig. 1's reacher (alone in the reaching env), acting at the period it learned at
        return _module(env, act, self.period_ms)
