"""The Extended Kohonen Map target reacher (§2.2-2.3): indirect mapping, or direct as baseline.

:class:`EkmSettings` holds every hyperparameter, each departure from the paper a named
option whose paper-literal value stays available; :class:`EkmModel` is the map itself (the
arrays a model file stores); :class:`EKMReacher` is the ``ekm`` reacher plugin that runs a
model in the runtime and, with ``runtime.learn``, trains it online.  The equations are in
:mod:`hybridnav.control.ekm_equations`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from types import ModuleType
from typing import Any, ClassVar, Literal

import numpy as np

from hybridnav.control import ekm_params as ep
from hybridnav.control.ekm_equations import (
    FALLBACKS,
    MATRIX_STEPS,
    SCHEDULES,
    regular_lattice,
    regular_weights,
)
from hybridnav.errors import HybridNavError, check_number, closest, reject_unknown_keys
from hybridnav.plugins import reachers
from hybridnav.signals import FloatArray, SensoryInput, WheelSpeeds

Mapping = Literal["indirect", "direct"]
_COMPILED: ModuleType | None = None


def compiled() -> ModuleType:
    """The compiled EKM steps (numba loads on first use, so ``hnav --help`` stays fast)."""
    global _COMPILED
    if _COMPILED is None:
        from hybridnav.control import ekm_kernel

        _COMPILED = ekm_kernel
    return _COMPILED


_BEFORE_IT_EXISTED: dict[str, Any] = {"reversal": "none"}
"""Settings added after model files were first written, at the value those files ran with."""

COMMAND_SETTINGS = ep.COMMAND_SETTINGS


@dataclass(frozen=True, slots=True)
class EkmSettings:
    """Hyperparameters of the EKM; the defaults are the ones measured best (docs/ekm.md).

    Attributes:
        mapping: ``indirect`` (control matrices M_i, Eq. 5) or ``direct`` (outputs c_i).
        rows, cols: the lattice; rows span directions, columns distances at initialisation.
        gamma_alpha, gamma_d: the weights of Eq. 3 [1/rad^2, 1/m^2].
        direction_band_rad: Eq. 4's A(alpha): the neurons within this much of the nearest
            direction compete; 0 is the paper's strict reading; null (no restriction) leaves
            plain Eq. 3.
        fallback: Eq. 5 beyond c*: ``paper`` (M_k w_k), ``scale`` (M_k u_p scaled to c*) or
            ``bearing`` (M_k at the farthest distance on the bearing within c*).
        angle_branch: ``neuron`` reads alpha in Eqs. 5 and 8 on the branch nearest each
            neuron's direction, so the linear model is continuous across +-pi; ``wrapped``
            uses alpha in [-pi, pi) as sensed (the paper).
        eta_initial, eta_final: learning rate of Eqs. 6 and 8 at the start and the end of
            annealing.
        sigma_initial, sigma_final: width of the Gaussian neighbourhood G [lattice units].
        anneal_steps: updates over which eta and sigma move from initial to final.
        schedule: ``exponential``, ``linear`` or ``constant`` (the paper: constant eta
            and sigma at their initial values).
        matrix_step: Eq. 8's step: ``normalised`` (divided by |v|^2 + epsilon) or
            ``gradient`` (the paper's plain step).
        normalise_epsilon: the epsilon of the normalised step.
        init_max_distance_m: initial sensory weights span distances 0 to this (§3.1).
        init_matrix_scale: initial control-matrix entries are uniform in +- this [m/s per
            unit]; 0 starts from zero matrices (then the robot cannot move until it
            explores).
        exploration_initial_mps, exploration_final_mps: while training, each command gets
            Gaussian noise of this standard deviation per wheel, annealed like eta (0: none,
            the paper); the move it makes is learned with the command actually sent.
        reversal: ``mirror`` serves a target behind the robot by the reversal symmetry of a
            differential drive (the negated command for its mirror image in front) and
            learns reversing moves as their mirror images; ``none`` (the paper) leaves the
            map to learn what it can on its own, which in our trials is driving forward only.
        mirror_min_distance_m: the mirror serves targets behind at least this far away;
            closer ones are left to the map (switching ends there makes the robot dither).
        mirror_max_distance_m: ... and at most this far (None: any distance, as the §3.1
            protocol drives it: ``train.yaml``); a target behind and farther is left to the
            map, which turns to drive forward: a robot that reverses all the way through a
            room drives with two rear sensors for eyes.  It shapes only
            how a map is driven, not what it learns (:data:`COMMAND_SETTINGS`).
        mirror_learning_after_updates: moves that end behind are learned as their mirror
            images from this update on; before, as they are.  Mirrored from the first
            update, 2 of 15 paper-scale trials collapsed into a map that could not reach
            (E 340 mm); mirroring the commands only from then on too left 4-20 % of the
            test targets capped.
        max_wheel_speed_mps: c* of Eq. 5.
    """

    mapping: Mapping = "indirect"
    rows: int = 15
    cols: int = 15
    gamma_alpha: float = 1.0
    gamma_d: float = 1000.0
    direction_band_rad: float | None = None
    fallback: str = "bearing"
    angle_branch: str = "wrapped"
    eta_initial: float = 0.5
    eta_final: float = 0.02
    sigma_initial: float = 3.0
    sigma_final: float = 1.0
    anneal_steps: int = 80_000
    schedule: str = "exponential"
    matrix_step: str = "normalised"
    normalise_epsilon: float = 0.001
    init_max_distance_m: float = 0.16
    init_matrix_scale: float = 0.05
    exploration_initial_mps: float = 0.0
    exploration_final_mps: float = 0.0
    reversal: str = "mirror"
    mirror_min_distance_m: float = 0.02
    mirror_max_distance_m: float | None = 0.1
    mirror_learning_after_updates: int = 20_000
    max_wheel_speed_mps: float = 0.16

    def __post_init__(self) -> None:
        where = "reacher"
        choices: dict[str, Any] = {
            "mapping": ep.MAPPINGS,
            "fallback": FALLBACKS,
            "angle_branch": ("neuron", "wrapped"),
            "schedule": SCHEDULES,
            "matrix_step": MATRIX_STEPS,
            "reversal": ep.REVERSALS,
        }
        for name, allowed in choices.items():
            value = getattr(self, name)
            if value not in allowed:
                raise HybridNavError(
                    f"{where}.{name}: must be one of {', '.join(allowed)}, got {value!r}"
                    f"{closest(str(value), list(allowed))}"
                )
        for name in ("rows", "cols"):
            check_number(f"{where}.{name}", getattr(self, name), ge=2, integer=True)
        check_number(f"{where}.anneal_steps", self.anneal_steps, ge=0, integer=True)
        check_number(
            f"{where}.mirror_learning_after_updates",
            self.mirror_learning_after_updates,
            ge=0,
            integer=True,
        )
        for name in ("gamma_alpha", "gamma_d", "sigma_initial", "sigma_final"):
            check_number(f"{where}.{name}", getattr(self, name), gt=0)
        for name in ("eta_initial", "eta_final"):
            check_number(f"{where}.{name}", getattr(self, name), gt=0, le=2)
        for name in (
            "normalise_epsilon",
            "init_matrix_scale",
            "exploration_initial_mps",
            "exploration_final_mps",
            "mirror_min_distance_m",
        ):
            check_number(f"{where}.{name}", getattr(self, name), ge=0)
        for name in ("init_max_distance_m", "max_wheel_speed_mps"):
            check_number(f"{where}.{name}", getattr(self, name), gt=0)
        if self.direction_band_rad is not None:
            check_number(f"{where}.direction_band_rad", self.direction_band_rad, ge=0)
        if self.mirror_max_distance_m is not None:
            check_number(f"{where}.mirror_max_distance_m", self.mirror_max_distance_m, gt=0)

    @property
    def n_neurons(self) -> int:
        """Number of neurons, rows x cols."""
        return self.rows * self.cols

    def packed(self) -> FloatArray:
        """The parameter vector the compiled steps read (indices in :mod:`ekm_params`)."""
        p = np.zeros(ep.N_PARAMS)
        p[ep.E_MAPPING] = ep.MAPPINGS[self.mapping]
        p[ep.E_GAMMA_ALPHA] = self.gamma_alpha
        p[ep.E_GAMMA_D] = self.gamma_d
        p[ep.E_BAND] = math.inf if self.direction_band_rad is None else self.direction_band_rad
        p[ep.E_FALLBACK] = FALLBACKS[self.fallback]
        p[ep.E_C_STAR] = self.max_wheel_speed_mps
        p[ep.E_ETA_INITIAL] = self.eta_initial
        p[ep.E_ETA_FINAL] = self.eta_final
        p[ep.E_SIGMA_INITIAL] = self.sigma_initial
        p[ep.E_SIGMA_FINAL] = self.sigma_final
        p[ep.E_ANNEAL_STEPS] = self.anneal_steps
        p[ep.E_SCHEDULE] = SCHEDULES[self.schedule]
        p[ep.E_MATRIX_STEP] = MATRIX_STEPS[self.matrix_step]
        p[ep.E_EPSILON] = self.normalise_epsilon
        p[ep.E_BRANCH] = 1.0 if self.angle_branch == "neuron" else 0.0
        p[ep.E_EXPLORE_INITIAL] = self.exploration_initial_mps
        p[ep.E_EXPLORE_FINAL] = self.exploration_final_mps
        p[ep.E_REVERSAL] = ep.REVERSALS[self.reversal]
        p[ep.E_MIRROR_MIN_D] = self.mirror_min_distance_m
        p[ep.E_MIRROR_MAX_D] = (
            math.inf if self.mirror_max_distance_m is None else self.mirror_max_distance_m
        )
        p[ep.E_MIRROR_AFTER] = self.mirror_learning_after_updates
        return p

    def as_dict(self) -> dict[str, Any]:
        """Plain values, as stored in a model file."""
        return asdict(self)

    @classmethod
    def from_mapping(cls, params: dict[str, Any], source: str | None = None) -> EkmSettings:
        """Build from configured values, or from a file's (``source`` names it in errors)."""
        prefix = f"{source}: " if source else ""
        if source:  # a file written before a setting existed ran without it
            params = {**_BEFORE_IT_EXISTED, **params}
        reject_unknown_keys(
            params, [f.name for f in fields(cls)], f"{prefix}reacher", "EKM setting"
        )
        try:
            return cls(**params)
        except HybridNavError as err:
            if not source:
                raise
            raise HybridNavError(f"{prefix}{err}") from err


@dataclass(slots=True, eq=False)
class EkmModel:
    """The map: per-neuron sensory weights and outputs, and how many updates it has had.

    Attributes:
        settings: the hyperparameters it runs and learns with.
        lattice: ``(N, 2)`` lattice coordinates (row, column).
        sensory_weights: ``(N, 2)`` w_i = (alpha_i [rad], d_i [m]).
        control_matrices: ``(N, 2, 2)`` M_i (indirect mapping; unused by direct).
        direct_outputs: ``(N, 2)`` c_i [m/s] (direct mapping; unused by indirect).
        updates: self-organisation updates so far (drives the annealing schedules).
    """

    settings: EkmSettings
    lattice: FloatArray
    sensory_weights: FloatArray
    control_matrices: FloatArray
    direct_outputs: FloatArray
    updates: int = 0
    packed: FloatArray = field(init=False, repr=False)
    """``settings.packed()``, computed once: the vector the compiled steps read."""

    def __post_init__(self) -> None:
        self.packed = self.settings.packed()

    @classmethod
    def initial(cls, settings: EkmSettings, rng: np.random.Generator) -> EkmModel:
        """§3.1's untrained map: weights on a regular grid, small random outputs."""
        n = settings.n_neurons
        scale = settings.init_matrix_scale
        c_star = settings.max_wheel_speed_mps
        return cls(
            settings=settings,
            lattice=regular_lattice(settings.rows, settings.cols),
            sensory_weights=regular_weights(
                settings.rows, settings.cols, settings.init_max_distance_m
            ),
            control_matrices=rng.uniform(-scale, scale, (n, 2, 2)),
            direct_outputs=rng.uniform(-c_star, c_star, (n, 2)),
        )

    def driven_with(self, command_settings: dict[str, Any]) -> EkmModel:
        """The same map (its arrays shared) driven with other :data:`COMMAND_SETTINGS`."""
        unknown = sorted(set(command_settings) - set(COMMAND_SETTINGS))
        if unknown:
            raise HybridNavError(
                f"reacher.{unknown[0]}: not a setting a trained map is driven with"
            )
        return replace(self, settings=replace(self.settings, **command_settings))

    def copy(self) -> EkmModel:
        """An independent copy of the arrays."""
        return replace(
            self,
            lattice=self.lattice.copy(),
            sensory_weights=self.sensory_weights.copy(),
            control_matrices=self.control_matrices.copy(),
            direct_outputs=self.direct_outputs.copy(),
        )

    def command(self, u_p: SensoryInput) -> WheelSpeeds:
        """Motor control (§2.2) for u_p."""
        left, right = compiled().ekm_command(
            u_p.alpha_rad,
            u_p.d_m,
            self.sensory_weights,
            self.control_matrices,
            self.direct_outputs,
            self.packed,
        )
        return WheelSpeeds(left, right)

    def learn(self, v: SensoryInput, c_p: WheelSpeeds) -> int:
        """One self-organisation step (§2.3): ``c_p`` moved the robot by ``v``; the winner."""
        k = compiled().ekm_learn(
            v.alpha_rad,
            v.d_m,
            c_p.left_mps,
            c_p.right_mps,
            self.sensory_weights,
            self.control_matrices,
            self.direct_outputs,
            self.lattice,
            self.packed,
            float(self.updates),
        )
        self.updates += 1
        return int(k)


@reachers.register("ekm")
class EKMReacher:
    """The EKM target reacher; with ``runtime.learn: true`` it self-organises online.

    Its config keys are ``init_seed`` and every field of :class:`EkmSettings` (the registry
    builds the settings from them: :attr:`settings_type`).  A trained map comes in through
    :meth:`from_model`, at the application's edge, with the settings it was trained with.

    Args:
        settings: the hyperparameters of an untrained map.
        init_seed: seeds the untrained map's random initial outputs.
    """

    settings_type: ClassVar[type[EkmSettings]] = EkmSettings
    command_settings: ClassVar[tuple[str, ...]] = COMMAND_SETTINGS
    """The keys of its config that apply to a trained map too (:meth:`from_model`)."""

    def __init__(self, settings: EkmSettings | None = None, init_seed: int = 0) -> None:
        check_number("reacher.init_seed", init_seed, ge=0, integer=True)
        self.explore_rng: np.random.Generator | None = None
        self.model = EkmModel.initial(settings or EkmSettings(), np.random.default_rng(init_seed))

    @classmethod
    def from_model(
        cls, model: EkmModel, explore_rng: np.random.Generator | None = None
    ) -> EKMReacher:
        """Run (and train) ``model`` itself, not a copy.

        With ``explore_rng`` (the §3.1 training protocol gives one), commands get the
        settings' exploration noise, two standard normals from it per command.
        """
        reacher = cls.__new__(cls)
        reacher.model = model
        reacher.explore_rng = explore_rng
        return reacher

    def command(self, u_p: SensoryInput) -> WheelSpeeds:
        """c_p for the checkpoint at u_p (Eqs. 2-5, or c_k for direct mapping)."""
        c_p = self.model.command(u_p)
        if self.explore_rng is None or self.model.settings.exploration_initial_mps <= 0:
            return c_p
        draws = self.explore_rng.standard_normal(2)
        left, right = compiled().explored(
            c_p.left_mps,
            c_p.right_mps,
            draws[0],
            draws[1],
            self.model.packed,
            float(self.model.updates),
        )
        return WheelSpeeds(left, right)

    def self_organise(self, v: SensoryInput, c_p: WheelSpeeds) -> None:
        """Learn that ``c_p`` moved the robot by ``v`` (Eqs. 6 and 8)."""
        self.model.learn(v, c_p)
