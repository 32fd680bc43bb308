"""Vehicle profiles: everything vehicle-specific that is not physics, in one registered object.

A vehicle is two files side by side in this package: its model (``pvtol.py``: parameters and
equations, evaluated by every backend) and its profile (``pvtol_profile.py``: a
:class:`VehicleProfile` registered with :func:`register_profile`). The profile says how the
other layers treat the vehicle — the allocators' default weights and held actuators, the
environment's channels, scales and envelope, the classical controller and outer loop (by
their registry names in :mod:`tiltbench.control`), the scenarios, the benchmark's success
bounds, the sampling ranges of the distilled allocator and how to draw the vehicle. No other
layer branches on a vehicle's name: it asks :func:`get_profile`, which raises for a vehicle
that has none.

Controllers and outer loops are named, not imported, for the same reason allocators are named
(``default_allocator="svd"``): the profile sits in the bottom layer, below the code that
builds them (``docs/architecture.md``).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tiltbench.vehicles.base import Vehicle
from tiltbench.vehicles.scenario import Scenario

Sampler = Callable[[Vehicle, np.random.Generator, int, Mapping[str, tuple[float, float]]],
                   tuple[np.ndarray, np.ndarray, np.ndarray]]
"""``sampler(vehicle, rng, n, ranges) -> (x (n, n_x), u0 (n, n_u), v (n, n_v))``."""


def _frozen(d: Mapping | None) -> dict:
    """A copy of a mapping field (a profile never shares a caller's dict)."""
    return dict(d or {})


@dataclass(frozen=True)
class EffectorSchedule:
    """Which effectors serve which control channel, by flight phase (seed 002 Table 3).

    Attributes:
        channels: Control-channel names in pseudo-control order.
        phase_of: ``phase_of(x) -> phase name`` for a state ``(n_x,)``.
        sets: ``sets[phase][channel]`` = effector names.
        thrust_vectoring: Per channel, the thrust-vectoring effector (RCAI, seed 002 §III).
        surface: Per channel, the aerodynamic effector.
        demand_inertia: Parameter names of the inertia per channel (the RCAI demand, eq. 16).
        zero_share: Effectors whose present moment is not counted when their attainable
            moment is measured (the RCAI interval starts from zero for them).
        phases: The phase names in the order :attr:`phase_index` counts them.
        phase_index: ``phase_index(x) -> int``, :attr:`phase_of` as an index into
            :attr:`phases`, compiled with numba (callable from the allocators' row solves);
            None: the scheduled allocators run in Python.
    """

    channels: tuple[str, ...]
    phase_of: Callable[[np.ndarray], str]
    sets: Mapping[str, Mapping[str, tuple[str, ...]]]
    thrust_vectoring: Mapping[str, str] = field(default_factory=dict)
    surface: Mapping[str, str] = field(default_factory=dict)
    demand_inertia: tuple[str, ...] = ()
    zero_share: tuple[str, ...] = ()
    phases: tuple[str, ...] = ()
    phase_index: Callable[[np.ndarray], int] | None = None

    def masks(self, names: tuple[str, ...]) -> np.ndarray:
        """``(n_phases, n_channels, n_u)`` boolean: :meth:`mask` of every phase, in order."""
        return np.array([self.mask(names, ph) for ph in self.phases], dtype=np.bool_)

    def mask(self, names: tuple[str, ...], phase: str) -> np.ndarray:
        """``(n_channels, n_u)`` boolean: effector ``j`` serves channel ``c`` in ``phase``."""
        out = np.zeros((len(self.channels), len(names)), dtype=bool)
        for c, ch in enumerate(self.channels):
            for e in self.sets[phase][ch]:
                out[c, names.index(e)] = True
        return out


@dataclass(frozen=True)
class AllocationProfile:
    """The allocators' defaults for a vehicle (seed 001 eqs. 8–9, 25).

    Read through :class:`~tiltbench.allocators.base.WeightedAllocator`.

    Attributes:
        W_v: Pseudo-control weights (None = ones).
        W_u: Actuator weights (None = ones).
        u_d: Desired actuators: ``"trim"``, None (= ``u0``, minimum change) or a function of
            the vehicle.
        gamma_v: Priority of the pseudo-control term.
        gamma_u: Priority of the actuator term.
        max_iter: Iteration cap of the iterative allocators.
        hold: Actuators left to the outer loop (held at ``u0``).
        normalisations: Named actuator scales for ``normalise=<name>`` (e.g. seed 001's
            printed Table 3 scales), each a function of the vehicle returning ``(n_u,)``.
        svd_mode: Default mode of the ``svd`` allocator (``"static"`` or ``"adaptive"``).
        svd_static: Whether the static seed-000 design applies to this vehicle.
        linear_mixer: ``linear_mixer(vehicle) -> (K (n_u, n_v), offset (n_u,))``: a static
            decentralised mixer (``mixer`` allocator), or None.
        schedule: The phase-scheduled effector sets (``mixer``, ``nullspace``, ``edms``), or
            None.
        learned: Learned allocators the benchmark adds when a shipped model exists.
    """

    W_v: tuple[float, ...] | None = None
    W_u: tuple[float, ...] | None = None
    u_d: str | None | Callable[[Vehicle], np.ndarray] = None
    gamma_v: float = 1e5
    gamma_u: float = 1e-5
    max_iter: int = 60
    hold: tuple[str, ...] = ()
    normalisations: Mapping[str, Callable[[Vehicle], np.ndarray]] = field(default_factory=dict)
    svd_mode: str = "adaptive"
    svd_static: bool = False
    linear_mixer: Callable[[Vehicle], tuple[np.ndarray, np.ndarray]] | None = None
    schedule: EffectorSchedule | None = None
    learned: tuple[str, ...] = ("neural",)

    def defaults(self, vehicle: Vehicle) -> dict[str, Any]:
        """Weights and priorities as arrays (``W_v``, ``W_u``, ``u_d``, γ's, ``max_iter``)."""
        if self.u_d == "trim":
            u_d: np.ndarray | None = vehicle.trim()[1]
        elif callable(self.u_d):
            u_d = np.asarray(self.u_d(vehicle), dtype=float)
        else:
            u_d = None
        return {"W_v": np.ones(vehicle.n_v) if self.W_v is None else np.array(self.W_v),
                "W_u": np.ones(vehicle.n_u) if self.W_u is None else np.array(self.W_u),
                "u_d": u_d, "gamma_v": self.gamma_v, "gamma_u": self.gamma_u,
                "max_iter": self.max_iter}


@dataclass(frozen=True)
class EnvProfile:
    """What the vehicle's Gymnasium environment needs (:mod:`tiltbench.envs.core`).

    Attributes:
        env_id: Registered id (``tiltbench/<Name>-v0``).
        doc: The environment's documentation (spaces, reward, episode, options).
        channels: Reference channel names.
        state_index: State element each channel measures.
        rate_index: State elements observed as rates/velocities.
        error_scale: Error per channel that costs 1 in the reward (SI units).
        random_limits: Largest random-step reference per channel.
        pseudo_scale: Pseudo-control per unit action, ``(n_v,)``.
        default_allocator: Allocator of the pseudo mode (registry name).
        incremental: Allocate in the INDI form on the measured acceleration.
        disturbance_index: State-derivative elements external moments act on.
        inertia: Parameter names of the inertia dividing each external moment.
        envelope: Largest ``|x[i]|`` per envelope-checked state element.
        rate_limit: Largest rate/velocity magnitude before termination.
        start_jitter: Initial perturbation per channel (uniform ± this).
        episode_seconds: Episode length for random steps [s].
        scenarios: Named scenario factories an episode can fly.
        outer_loop: Registry name (:mod:`tiltbench.control.registry`) of the outer loop the
            pseudo mode runs on the held actuators, or None.
        outer_loop_options: Its options.
        trim_options: Environment keyword arguments passed to ``vehicle.trim`` (with their
            defaults), e.g. the tiltrotor's flight ``phase``.
        pseudo_about_trim: Pseudo-mode actions are increments around the trim's pseudo-control
            (a vehicle whose pseudo-control includes the weight-carrying thrust); otherwise
            they are the pseudo-control itself.
        outer_channels: Reference channels the outer loop follows rather than the agent
            (name → state element, e.g. the tiltrotor's altitude and airspeed). A scenario
            may list them after :attr:`channels`: the outer loop then gets those references
            (with :attr:`outer_reference_options`), and the observation ends with their
            errors, their references and the :attr:`outer_observation` states.
        outer_observation: States observed in such an episode (e.g. the rotor tilt).
        outer_reference_options: Outer-loop options in such an episode (over
            :attr:`outer_loop_options`).
        channel_pseudo: The pseudo-control entry that acts on each channel (the residual
            mode's ``residual_channels="commanded"``), or None where none is one channel's.
    """

    env_id: str
    doc: str
    channels: tuple[str, ...]
    state_index: tuple[int, ...]
    rate_index: tuple[int, ...]
    error_scale: tuple[float, ...]
    random_limits: tuple[float, ...]
    pseudo_scale: tuple[float, ...]
    default_allocator: str
    incremental: bool
    disturbance_index: tuple[int, ...]
    inertia: tuple[str, ...]
    envelope: Mapping[int, float]
    rate_limit: float
    start_jitter: tuple[float, ...]
    episode_seconds: float = 20.0
    scenarios: Mapping[str, Callable[[], Scenario]] = field(default_factory=dict)
    outer_loop: str | None = None
    outer_loop_options: Mapping[str, Any] = field(default_factory=dict)
    trim_options: Mapping[str, Any] = field(default_factory=dict)
    pseudo_about_trim: bool = False
    outer_channels: Mapping[str, int] = field(default_factory=dict)
    outer_observation: tuple[int, ...] = ()
    outer_reference_options: Mapping[str, Any] = field(default_factory=dict)
    channel_pseudo: tuple[int, ...] | None = None

    def __post_init__(self) -> None:
        n = len(self.channels)
        for nm in ("state_index", "error_scale", "random_limits", "start_jitter"):
            if len(getattr(self, nm)) != n:
                raise ValueError(f"{nm}: needs one entry per channel ({n})")
        if self.channel_pseudo is not None:
            if len(self.channel_pseudo) != n or len(set(self.channel_pseudo)) != n or any(
                    k < 0 or k >= len(self.pseudo_scale) for k in self.channel_pseudo):
                raise ValueError(f"channel_pseudo: needs {n} distinct pseudo-control indices "
                                 f"in 0..{len(self.pseudo_scale) - 1}, got "
                                 f"{self.channel_pseudo!r}")
        for nm in ("envelope", "scenarios", "outer_loop_options", "trim_options",
                   "outer_channels", "outer_reference_options"):
            object.__setattr__(self, nm, _frozen(getattr(self, nm)))

    def follows_outer(self, scenario: Any) -> bool:
        """Whether an episode of ``scenario`` gives the outer loop its references.

        ``scenario``: a name of :attr:`scenarios` (``"random_steps"`` and other names never do)
        or a :class:`~tiltbench.vehicles.scenario.Scenario`, which does when it lists channels
        after :attr:`channels` (the :attr:`outer_channels`). Such an episode is observed with
        :attr:`outer_observation_size` more entries.
        """
        if isinstance(scenario, str):
            if scenario not in self.scenarios:
                return False
            scenario = self.scenarios[scenario]()
        return len(scenario.channels) > len(self.channels)

    @property
    def outer_observation_size(self) -> int:
        """Observation entries an outer-reference episode adds.

        The outer channels' errors and references, then :attr:`outer_observation`.
        """
        return 2 * len(self.outer_channels) + len(self.outer_observation)


@dataclass(frozen=True)
class FlightProfile:
    """The classical closed loop and the benchmark of a vehicle (:mod:`tiltbench.eval`).

    Attributes:
        controller: Registry name of the classical controller (pseudo-controls from the
            state and the references).
        controller_options: Its options.
        outer_loop: Registry name of the outer loop flown with it (or None).
        outer_loop_options: Its options.
        incremental: INDI: the allocator gets the measured pseudo-control.
        scenarios: ``scenarios[name](size) -> Scenario`` for ``size`` in ``("full", "tiny")``.
        success_bounds: Largest RMS tracking error per channel (deg for angles, else SI) for a
            run to count as a success (at the ``"full"`` size; see :meth:`bounds`).
        tiny_compression: How much shorter the ``"tiny"`` scenarios hold each reference than
            the full ones (full hold / tiny hold; 1 for a truncation). The RMS error of a
            transient-dominated run grows as the square root of that ratio, and so do the
            tiny bounds.
        envelope: Largest ``|x[i]|`` per state element before a run is stopped.
        tilt_indices: Actuators whose command variation is the 'oscillation' metric.
        preset: ``(name, description, allocators, scenarios)`` of the vehicle's paper preset
            in ``tiltbench bench``.
        phase_of: ``phase_of(x) -> name`` to split energy and plots by flight phase (None:
            one phase).
        energy: Report the energy metrics (the vehicle has ``power``/``allocation_power``).
        operating_points: ``operating_points(vehicle) -> [(name, x, u0)]`` of the open-loop
            coupling matrix (default: the trim).
        series: Extra plot series from the logged states ``(N, n_x)``.
        report: Report sections and figures (:mod:`tiltbench.eval.report` ``SECTIONS`` and
            ``FIGURES``) for this vehicle.
        heldout: Held-out scenarios, ``heldout[name](size) -> Scenario``: manoeuvres no
            named preset and no training configuration uses (simultaneous and opposite-sign
            steps, sinusoids, larger steps), flown by the ``heldout`` benchmark preset.
        main_scenario: The one of ``scenarios`` that stands for the vehicle where a single
            one is flown (the failure matrix: its manoeuvre, and the hover held at its start);
            None: the first name in sorted order.
    """

    controller: str
    controller_options: Mapping[str, Any] = field(default_factory=dict)
    outer_loop: str | None = None
    outer_loop_options: Mapping[str, Any] = field(default_factory=dict)
    incremental: bool = False
    scenarios: Mapping[str, Callable[[str], Scenario]] = field(default_factory=dict)
    success_bounds: Mapping[str, float] = field(default_factory=dict)
    tiny_compression: float = 1.0
    envelope: Mapping[int, float] = field(default_factory=dict)
    tilt_indices: tuple[int, ...] = ()
    preset: tuple[str, str, tuple[str, ...], tuple[str, ...]] | None = None
    phase_of: Callable[[np.ndarray], str] | None = None
    energy: bool = False
    operating_points: Callable[[Vehicle], list[tuple[str, np.ndarray, np.ndarray]]] | None = None
    series: Callable[[np.ndarray], dict[str, Any]] | None = None
    report: tuple[str, ...] = ()
    heldout: Mapping[str, Callable[[str], Scenario]] = field(default_factory=dict)
    main_scenario: str | None = None

    def __post_init__(self) -> None:
        for nm in ("controller_options", "outer_loop_options", "scenarios", "success_bounds",
                   "envelope", "heldout"):
            object.__setattr__(self, nm, _frozen(getattr(self, nm)))
        if self.main_scenario is not None and self.main_scenario not in self.scenarios:
            raise ValueError(f"main_scenario: {self.main_scenario!r} is not one of the "
                             f"scenarios {sorted(self.scenarios)}")

    def points(self, vehicle: Vehicle) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """Operating points of the coupling matrix (the trim unless the profile names more)."""
        if self.operating_points is None:
            return [("hover", *vehicle.trim())]
        return self.operating_points(vehicle)

    def inside(self, x: np.ndarray) -> bool:
        """Whether a state ``(n_x,)`` is inside the benchmark envelope."""
        return all(abs(x[i]) < lim for i, lim in self.envelope.items())

    def bounds(self, size: str = "full") -> dict[str, float]:
        """The success bounds at a benchmark size (tiny: × √``tiny_compression``)."""
        scale = float(np.sqrt(self.tiny_compression)) if size == "tiny" else 1.0
        return {k: v * scale for k, v in self.success_bounds.items()}


@dataclass(frozen=True)
class SamplingProfile:
    """Where the distilled allocator is trained (:mod:`tiltbench.training.sampling`).

    Attributes:
        ranges: Documented uniform ranges, name → ``(low, high)``; the sampler reads them, and
            the dataset cache key is built from them, so they are the one source.
        features: State indices the sampler varies (the state features the network sees).
        sampler: Draws ``(x, u0, v)`` from the ranges.
    """

    ranges: Mapping[str, tuple[float, float]]
    features: tuple[int, ...]
    sampler: Sampler

    def __post_init__(self) -> None:
        object.__setattr__(self, "ranges", _frozen(self.ranges))

    def sample(self, vehicle: Vehicle, rng: np.random.Generator,
               n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``n`` samples ``(x, u0, v)`` over :attr:`ranges` (``v`` absolute demands)."""
        if n < 1:
            raise ValueError("n: need at least one sample")
        return self.sampler(vehicle, rng, n, self.ranges)


@dataclass(frozen=True)
class RenderProfile:
    """How ``render()`` draws the vehicle (:mod:`tiltbench.envs.render`).

    Attributes:
        view: ``"bench"`` (a beam seen from the side and from above, tilting rotors) or
            ``"body"`` (a rigid body in top and side views).
        rotors: ``rotors(vehicle, u) -> (positions (k, 3), thrust (k, 3))`` in body axes,
            thrust scaled to about 0.5 at full throttle; None draws only the body.
    """

    view: str = "body"
    rotors: Callable[[Vehicle, np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None


def navigation_noise(position: float, velocity: float, attitude_deg: float = 0.2,
                     heading_deg: float = 0.5, rate_deg_s: float = 1.0) -> dict[int, float]:
    """Measurement-noise standard deviations of a 12-state rigid body's navigation estimate.

    The states ``x, y, z`` [m], ``vx, vy, vz`` [m/s], ``φ, θ, ψ`` [rad], ``p, q, r`` [rad/s]
    (indices 0–11, the quad-plane's, tiltrotor's and quadrotor's first twelve): ``position``
    and ``velocity`` as given, roll and pitch ``attitude_deg``, heading ``heading_deg``, rates
    ``rate_deg_s`` (degrees, converted). For :attr:`PlantProfile.sensor_noise`.
    """
    deg = float(np.radians(1.0))
    return {0: position, 1: position, 2: position, 3: velocity, 4: velocity, 5: velocity,
            6: attitude_deg * deg, 7: attitude_deg * deg, 8: heading_deg * deg,
            9: rate_deg_s * deg, 10: rate_deg_s * deg, 11: rate_deg_s * deg}


@dataclass(frozen=True)
class PlantProfile:
    """How a real aircraft of this type may differ from its design model.

    The benchmark's perturbed plants (``tiltbench/control/plant.py``) draw from this: every
    range is at ``spread = 1``, the typical identification and build uncertainty of the
    airframe, and scales linearly with ``spread``. Parameters are drawn uniformly, each
    element of a per-rotor tuple independently (an arm or a torque ratio per rotor: an
    imbalance).

    Attributes:
        relative: Parameter field → relative half-width ``w``: ``p · (1 + spread · U(−w, w))``,
            or ``(c, e)`` for a per-rotor tuple: one factor ``1 + spread · U(−c, c)`` shared by
            all rotors (a systematic error) times one ``1 + spread · U(−e, e)`` each (an
            imbalance).
        absolute: Parameter field → ``(low, high)`` added to the nominal value, times
            ``spread`` (a CoG offset, friction).
        sensor_noise: State index → standard deviation of white measurement noise.
        sensor_delay: Measurement delay [s] (rounded to control periods).
        servo_offset: Half-width of a constant zero offset of every angle actuator [rad].
        backlash: Dead band of every angle actuator [rad] (its output follows its input
            only once they differ by more than half of it).
        sources: Where the ranges come from (one line each, for the report).
    """

    relative: Mapping[str, float | tuple[float, float]] = field(default_factory=dict)
    absolute: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    sensor_noise: Mapping[int, float] = field(default_factory=dict)
    sensor_delay: float = 0.0
    servo_offset: float = 0.0
    backlash: float = 0.0
    sources: tuple[str, ...] = ()

    def draw_params(self, vehicle: Vehicle, rng: np.random.Generator,
                    spread: float) -> dict[str, Any]:
        """Perturbed values of the uncertain parameters: ``field → value``."""
        out: dict[str, Any] = {}
        for name, width in self.relative.items():
            nominal = getattr(vehicle.params, name)
            common, each = width if isinstance(width, tuple) else (0.0, width)
            shared = 1.0 + spread * rng.uniform(-common, common)
            if isinstance(nominal, tuple):
                out[name] = tuple(float(v * shared * (1.0 + spread * rng.uniform(-each, each)))
                                  for v in nominal)
            else:
                out[name] = float(nominal * shared * (1.0 + spread * rng.uniform(-each, each)))
        for name, (low, high) in self.absolute.items():
            nominal = getattr(vehicle.params, name)
            if isinstance(nominal, tuple):
                out[name] = tuple(float(v + spread * rng.uniform(low, high)) for v in nominal)
            else:
                out[name] = float(nominal + spread * rng.uniform(low, high))
        return out


@dataclass(frozen=True)
class VehicleProfile:
    """Everything vehicle-specific but not physics, for one vehicle.

    Attributes:
        name: Registry name (``make_vehicle(name)``), equal to the model's ``name``.
        build: ``build(**overrides) -> Vehicle`` (parameter overrides and presets).
        allocation: Allocator defaults.
        env: Environment description.
        flight: Classical loop and benchmark.
        sampling: Distillation sampling (None: no neural allocator can be trained).
        render: Drawing.
        plant: How a real aircraft differs from the model (None: the benchmark's seeds
            > 0 perturb only the actuator dynamics).
    """

    name: str
    build: Callable[..., Vehicle]
    allocation: AllocationProfile
    env: EnvProfile
    flight: FlightProfile
    sampling: SamplingProfile | None = None
    render: RenderProfile = field(default_factory=RenderProfile)
    plant: PlantProfile | None = None


_PROFILES: dict[str, VehicleProfile] = {}
_LOADED = False


def _load_profiles() -> None:
    """Import the built-in profiles (:mod:`~tiltbench.vehicles.catalogue`), then the plugins'.

    Once per process, on the first use of the registry: ``import tiltbench`` stays light.
    A built-in module registers itself when imported; a plugin module may then look up and
    replace what is registered.
    """
    global _LOADED
    if _LOADED:
        return
    _LOADED = True  # first: the modules imported below call register_profile
    from tiltbench.plugins import load_group
    from tiltbench.vehicles.catalogue import BUILT_IN

    for entry in BUILT_IN.values():
        importlib.import_module(entry.module)
    load_group("tiltbench.vehicles")


def register_profile(profile: VehicleProfile) -> VehicleProfile:
    """Add a profile to the registry (a later registration under the same name replaces it)."""
    _load_profiles()  # the built-ins first, so that they never replace a user's profile
    if not profile.name:
        raise ValueError("name: a profile needs a name")
    _PROFILES[profile.name] = profile
    return profile


def get_profile(vehicle: Vehicle | str) -> VehicleProfile:
    """The profile of a vehicle (or vehicle name).

    Raises:
        ValueError: for a vehicle without a registered profile.
    """
    _load_profiles()
    name = vehicle if isinstance(vehicle, str) else getattr(vehicle, "name", None)
    if name not in _PROFILES:
        raise ValueError(f"vehicle: no profile registered for {name!r}; registered: "
                         f"{sorted(_PROFILES)}")
    return _PROFILES[name]


def registered_profiles() -> dict[str, VehicleProfile]:
    """A copy of the registry, name → profile."""
    _load_profiles()
    return dict(_PROFILES)


def env_profile(env_id: str) -> VehicleProfile:
    """The profile whose environment is ``env_id``.

    Raises:
        ValueError: for an id no profile registers.
    """
    _load_profiles()
    for p in _PROFILES.values():
        if p.env.env_id == env_id:
            return p
    raise ValueError(f"env_id: unknown {env_id!r}; choose from "
                     f"{sorted(p.env.env_id for p in _PROFILES.values())}")


def plant_profile(vehicle: Vehicle, spread: Any) -> PlantProfile:
    """The vehicle's :class:`PlantProfile`, after checking a spread to draw from it with.

    Raises:
        ValueError: for a spread that is not a finite number >= 0, or a vehicle whose
            profile describes no plant uncertainty.
    """
    if isinstance(spread, bool) or not isinstance(spread, (int, float)) or \
            not np.isfinite(spread) or spread < 0:
        raise ValueError(f"spread: must be a finite number >= 0, got {spread!r}")
    plant = get_profile(vehicle).plant
    if plant is None:
        raise ValueError(f"vehicle: the {vehicle.name} profile describes no plant uncertainty")
    return plant


def perturbed(vehicle: Vehicle, rng: np.random.Generator, spread: float = 1.0) -> Vehicle:
    """A plausible real aircraft of this type: its profile's uncertain parameters drawn.

    Args:
        vehicle: The design model.
        rng: Random generator (the same state gives the same aircraft).
        spread: Scale of the :class:`PlantProfile` ranges: 1 the typical uncertainty, 0 the
            model itself.

    Raises:
        ValueError: for a negative or non-finite spread, or a vehicle whose profile
            describes no plant uncertainty.
    """
    plant = plant_profile(vehicle, spread)
    if spread == 0:
        return vehicle
    return vehicle.replace(**plant.draw_params(vehicle, rng, float(spread)))
