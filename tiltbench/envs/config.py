"""The options of an environment, validated once: :class:`EnvConfig`.

``gym.make(id, **options)`` and the vector environments pass their options to
:class:`~tiltbench.envs.core.VehicleEnvCore`, which reads them from one :class:`EnvConfig`.
The dataclass checks what does not depend on the vehicle when it is built (a wrong mode, a
fraction outside its range, a non-integer count raise ``ValueError`` naming the option);
:meth:`EnvConfig.per_channel` and :meth:`EnvConfig.per_axis` shape the options given per
channel or per axis once the vehicle is known. Options that are not fields are the
vehicle's parameter overrides and its profile's trim options (``overrides``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tiltbench.allocators import Allocator
from tiltbench.allocators.problem import as_number
from tiltbench.control.flight import Fault
from tiltbench.control.plant import Plant
from tiltbench.envs.randomise import check_options
from tiltbench.envs.residual import DEFAULT_RESIDUAL_SCALE, RESIDUAL_CHANNELS, RESIDUAL_SPACES
from tiltbench.vehicles.scenario import Scenario

ACTION_MODES = ("pseudo", "actuator", "residual")
"""What an environment's action is: a pseudo-control demand, actuator commands, or a
correction of the classical loop (:mod:`tiltbench.envs.residual`)."""


@dataclass(frozen=True)
class EnvConfig:
    """An environment's options (the keyword arguments of ``gym.make``).

    Attributes:
        action_mode: ``"pseudo"`` (the allocator inside), ``"actuator"``, or
            ``"residual"``: the classical loop flies and the action is a bounded correction
            of it (``residual_space``, ``residual_scale``); its zero action flies the
            classical loop exactly.
        allocator: Pseudo mode's allocator (registry name or instance; default the profile's).
        scenario: ``"random_steps"``, a scenario name of the profile, or a
            :class:`~tiltbench.vehicles.scenario.Scenario`.
        control_dt: Control period [s] (default the vehicle's).
        actuator_dynamics: Pass commands through the actuator model.
        randomise_actuators: Relative spread of each instance's actuator gains, in [0, 1).
        observation_noise: Standard deviations of the (angle, rate) observation noise.
        disturbance: Constant external moments [N m], scalar or one per disturbed axis.
        disturbance_std: Standard deviation of a white external moment [N m].
        fault: An actuator fault (:class:`~tiltbench.control.flight.Fault` or its dict).
        fault_known: Tell the allocator the fault's health mask.
        max_episode_steps: Episode length in control periods (overrides the seconds).
        pseudo_scale: Pseudo-control per unit action, ``(n_v,)`` or a scalar.
        reward_weights: Weights of the declared reward terms (:mod:`tiltbench.envs.rewards`).
        termination_penalty: Weight of the termination term.
        episode_seconds: Random-step episode length [s].
        hold_fraction: Probability that a random-step channel is held at 0, in [0, 1).
        action_repeat: Control periods per agent step, the action held over them (the agent
            decides at ``1 / (action_repeat · control_dt)``).
        random_limits: Largest random-step reference per channel (``(n_ch,)`` or a scalar;
            default the profile's), e.g. wider than the scenarios an agent is tested on.
        actuator_about_trim: Actuator-mode actions about the trim: ``u = u_trim + a ·
            half-travel``, clipped to the range, so that the zero action (an untrained
            policy's mean) hovers; by default ``u`` spans the range, the zero action at its
            middle (the quad-plane's middle is 65 % of its hover speed and −32° of tilt).
        error_scale: Error per channel that costs 1 in the reward, ``(n_ch,)`` or a scalar
            (SI units: m, rad; default the profile's, e.g. 1 m and 10°): a smaller scale
            makes small steady errors cost more (with ``tracking_log`` the bounded cost then
            saturates sooner far from the reference).
        plant: The aircraft flown when it is not the model the allocator (and the reward's
            trim) are built on: a :class:`~tiltbench.control.plant.Plant`, or a spread to
            draw one with :func:`~tiltbench.control.plant.draw_plant` from ``plant_seed``
            (the same plant for every episode and instance). Observations then show the
            measured state (noise, delay), the reward the true one.
        plant_seed: Seed of that draw: an int or a list of ints (``default_rng``'s entropy,
            e.g. the benchmark's ``[seed, 7]``); with ``randomise_plant`` the pool's.
        wind: The air the aircraft flies in: a :class:`~tiltbench.control.wind.Wind` or its
            dict (``{"mean": [n, e, d], "turbulence": "moderate", "seed": 0}``): a steady
            wind plus Dryden turbulence, each instance its own gusts; the allocator and the
            outer loop do not know it. With ``plant`` it is that plant's wind.
        residual_space: With ``action_mode="residual"``: ``"pseudo"`` (the correction is
            added to the classical demand before the allocator) or ``"actuator"`` (to the
            loop's allocated commands; the loop allocates with ``allocator``).
        residual_scale: With ``action_mode="residual"``: the correction's authority, a
            fraction in ``(0, 1]`` of the action range (a number or one per action entry):
            ``Δv = s ⊙ pseudo_scale ⊙ a`` or ``Δu = s ⊙ half-travel ⊙ a``
            (:mod:`tiltbench.envs.residual`).
        residual_channels: With ``action_mode="residual"`` in pseudo space: ``"all"`` (the
            correction may move every pseudo-control) or ``"commanded"`` (only those of the
            channels the episode commands; the held channels fly the classical demand).
        randomise_plant: Domain randomisation (:mod:`tiltbench.envs.randomise`): the spread
            of a plant drawn for every episode from a pool of ``plant_pool`` plants
            (``plant_seed`` seeds the pool; 0: the model). Needs ``batch = 1``.
        plant_pool: Number of distinct plants of that pool.
        randomise_wind: Largest steady horizontal wind of an episode [m/s] (uniform speed
            and direction; 0: still air).
        randomise_turbulence: Largest Dryden ``W_20`` of an episode [m/s] or a named level.
        overrides: Vehicle parameter overrides and the profile's trim options.

    Raises:
        ValueError: naming the option, for a value no vehicle accepts.
    """

    action_mode: str = "pseudo"
    allocator: str | Allocator | None = None
    scenario: str | Scenario = "random_steps"
    control_dt: float | None = None
    actuator_dynamics: bool = True
    randomise_actuators: float = 0.0
    observation_noise: Any = (0.0, 0.0)
    disturbance: Any = 0.0
    disturbance_std: float = 0.0
    fault: dict | Fault | None = None
    fault_known: bool = True
    max_episode_steps: int | None = None
    pseudo_scale: Any = None
    reward_weights: Any = None
    termination_penalty: float | None = None
    episode_seconds: float | None = None
    hold_fraction: float = 0.0
    action_repeat: int = 1
    random_limits: Any = None
    actuator_about_trim: bool = False
    error_scale: Any = None
    plant: Plant | float | None = None
    plant_seed: int | list[int] = 0
    wind: Any = None
    residual_space: str = "pseudo"
    residual_scale: Any = DEFAULT_RESIDUAL_SCALE
    residual_channels: str = "all"
    randomise_plant: float = 0.0
    plant_pool: int = 16
    randomise_wind: float = 0.0
    randomise_turbulence: Any = 0.0
    overrides: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_options(cls, options: dict[str, Any]) -> EnvConfig:
        """The config of ``gym.make``'s keyword arguments (the rest are ``overrides``)."""
        names = {f.name for f in dataclasses.fields(cls)} - {"overrides"}
        return cls(**{k: v for k, v in options.items() if k in names},
                   overrides={k: v for k, v in options.items() if k not in names})

    def __post_init__(self) -> None:
        if self.action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode: expected one of {ACTION_MODES}, got "
                             f"{self.action_mode!r}")
        if self.action_mode == "residual" and self.residual_space not in RESIDUAL_SPACES:
            raise ValueError(f"residual_space: expected one of {RESIDUAL_SPACES}, got "
                             f"{self.residual_space!r}")
        if self.action_mode == "residual" and self.residual_channels not in RESIDUAL_CHANNELS:
            raise ValueError(f"residual_channels: expected one of {RESIDUAL_CHANNELS}, got "
                             f"{self.residual_channels!r}")
        if self.control_dt is not None and not self.control_dt > 0:
            raise ValueError("control_dt: must be positive")
        if not 0.0 <= self.hold_fraction < 1.0:
            raise ValueError(f"hold_fraction: must lie in [0, 1), got {self.hold_fraction}")
        set_ = object.__setattr__  # normalised values of a frozen dataclass
        set_(self, "hold_fraction", float(self.hold_fraction))
        set_(self, "action_repeat", as_number("action_repeat", self.action_repeat,
                                              integer=True, low=1))
        if not 0 <= self.randomise_actuators < 1:
            raise ValueError("randomise_actuators: spread must lie in [0, 1)")
        set_(self, "randomise_actuators", float(self.randomise_actuators))
        set_(self, "disturbance_std", float(self.disturbance_std))
        if not isinstance(self.actuator_about_trim, (bool, np.bool_)):
            raise ValueError(f"actuator_about_trim: expected a bool, got "
                             f"{self.actuator_about_trim!r}")
        if self.plant is not None and not isinstance(self.plant, Plant):
            as_number("plant", self.plant, low=0.0)
        set_(self, "plant_seed", [as_number("plant_seed", s, integer=True, low=0) for s in (
            self.plant_seed if isinstance(self.plant_seed, (list, tuple)) else
            [self.plant_seed])])
        check_options({"randomise_plant": self.randomise_plant, "plant_pool": self.plant_pool,
                       "randomise_wind": self.randomise_wind,
                       "randomise_turbulence": self.randomise_turbulence})
        if self.randomised and (self.plant is not None or self.wind is not None):
            raise ValueError("randomise_plant: draws a plant (and wind) per episode; pass it "
                             "without plant= or wind=")

    @property
    def residual(self) -> bool:
        """Whether the action corrects the classical loop."""
        return self.action_mode == "residual"

    @property
    def flown_mode(self) -> str:
        """The space the core flies: the residual mode's ``residual_space``, else the mode."""
        return self.residual_space if self.residual else self.action_mode

    @property
    def randomised(self) -> bool:
        """Whether each episode draws its own plant or wind."""
        return bool(self.randomise_plant or self.randomise_wind or self.randomise_turbulence)

    @staticmethod
    def per_channel(name: str, value: Any, n: int) -> np.ndarray:
        """``value`` (a number or ``n`` numbers) as ``(n,)`` floats.

        Raises:
            ValueError: naming ``name`` for another shape.
        """
        try:
            return np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
        except (ValueError, TypeError):
            raise ValueError(f"{name}: expected a number or {n} numbers, got "
                             f"{value!r}") from None

    def per_axis(self, n_disturbed: int) -> tuple[np.ndarray, np.ndarray]:
        """The observation noise ``(2,)`` and the constant moments ``(n_disturbed,)``.

        Raises:
            ValueError: naming both options for another shape.
        """
        noise = np.asarray(self.observation_noise, dtype=float)
        d = self.disturbance
        moments = np.broadcast_to(np.asarray(d, dtype=float), (n_disturbed,)).copy() \
            if np.ndim(d) == 0 or len(d) in (1, n_disturbed) else None
        if noise.shape != (2,) or moments is None:
            raise ValueError(f"observation_noise, disturbance: expected (angle, rate) noise "
                             f"and {n_disturbed} external moments")
        return noise, moments
