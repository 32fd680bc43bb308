"""Profile of the tiltrotor with tilting main rotors, ducted fan and elevons (seed 002).

See :mod:`tiltbench.vehicles.profile` for what a profile holds; ``docs/parameters.md`` for the
sources of the numbers.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from tiltbench.vehicles.base import Vehicle
from tiltbench.vehicles.catalogue import BUILT_IN
from tiltbench.vehicles.profile import (
    AllocationProfile,
    EffectorSchedule,
    EnvProfile,
    FlightProfile,
    PlantProfile,
    RenderProfile,
    SamplingProfile,
    VehicleProfile,
    navigation_noise,
    register_profile,
)
from tiltbench.vehicles.scenario import Scenario
from tiltbench.vehicles.tiltrotor import (
    CHANNELS,
    EFFECTOR_SETS,
    PHASE_NAMES,
    PHASES,
    Tiltrotor,
    TiltrotorParams,
    state_phase,
    state_phase_index,
)

_DEG = float(np.radians(1.0))


def build(**overrides: Any) -> Tiltrotor:
    """A tiltrotor with parameter overrides."""
    return Tiltrotor(TiltrotorParams(**overrides))


def transition(hover: float = 5.0, transition: float = 35.0, level: float = 10.0,
               climb: float = 40.0, airspeed: float = 34.0,
               pitch_max_deg: float = 10.0, pitch_level_deg: float = 2.1) -> Scenario:
    """Seed 002 §V.B: hover, inclined take-off through transitions I–III, level flight.

    Hover ``hover`` s at 0 m; then, over ``transition`` s, climb to ``climb`` m while the
    airspeed ramps to ``airspeed`` m/s; then level flight for ``level`` s (the seed: 5 s,
    35 s, 40 m, 33 m/s; 34 m/s here so that the run ends inside Table 3's "level flight,
    airspeed > 33 m/s"). Pitch goes to ``pitch_max_deg`` at the start of the transition and
    falls back to ``pitch_level_deg`` (the model's level trim at 34 m/s, 2.1°; the seed's
    Fig. 15 shows 10° falling to 2°) as the airspeed grows. Roll and yaw stay 0. The main-rotor
    tilt is not a reference: the outer loop (``tiltrotor_thrust_vector`` in
    :mod:`tiltbench.control.registry`) turns it with the thrust direction it needs.

    Channels ``("phi", "theta", "psi", "z", "vx")`` (rad, rad, rad, m down, m/s north), linear
    interpolation.
    """
    t1, t2 = hover, hover + transition
    pmax, plev = np.radians(pitch_max_deg), np.radians(pitch_level_deg)
    return Scenario(
        "tiltrotor_transition", ("phi", "theta", "psi", "z", "vx"),
        ((0.0,), (0.0, t1, t1 + 1.0, t1 + 0.6 * transition, t2), (0.0,), (0.0, t1, t2),
         (0.0, t1, t2)),
        ((0.0,), (0.0, 0.0, pmax, plev, plev), (0.0,), (0.0, 0.0, -climb),
         (0.0, 0.0, airspeed)),
        t2 + level, commanded=("theta", "z", "vx"), interpolation="linear")


def bench_transition(size: str) -> Scenario:
    """The benchmark's transition: the seed's 50 s (``"full"``) or a 16 s one (``"tiny"``)."""
    return transition() if size == "full" else transition(hover=1.0, transition=14.0,
                                                          level=1.0)


RANGES = {
    "rotor tilt [deg]": (0.0, 90.0), "airspeed [m/s]": (0.0, 35.0),
    "pitch [deg]": (-5.0, 12.0), "T_m [fraction of max]": (0.05, 0.8),
    "fan thrust [fraction of max]": (0.0, 0.9),
    "other actuators [fraction of range]": (-1.0, 1.0),
    "demand increment [N m]": (-15.0, 15.0),
}
"""Distillation ranges: chosen to cover what the seed 002 §V.B transition visits, with margin
(the fan thrust reaches 0, the fan retired)."""


def sample(vehicle: Vehicle, rng: np.random.Generator, n: int,
           ranges: Mapping[str, tuple[float, float]]) -> tuple[np.ndarray, np.ndarray,
                                                               np.ndarray]:
    """Tilt, airspeed and pitch, then every actuator, uniform over :data:`RANGES`."""
    lo, hi = vehicle.lower, vehicle.upper
    x = np.zeros((n, vehicle.n_x))
    x[:, 12] = np.radians(rng.uniform(*ranges["rotor tilt [deg]"], n))
    x[:, 3] = rng.uniform(*ranges["airspeed [m/s]"], n)
    x[:, 7] = np.radians(rng.uniform(*ranges["pitch [deg]"], n))
    frac = rng.uniform(*ranges["other actuators [fraction of range]"], (n, vehicle.n_u))
    u0 = 0.5 * (lo + hi) + 0.5 * (hi - lo) * frac
    u0[:, 0] = hi[0] * rng.uniform(*ranges["T_m [fraction of max]"], n)
    u0[:, 2] = hi[2] * rng.uniform(*ranges["fan thrust [fraction of max]"], n)  # 0 = retired
    dv = rng.uniform(*ranges["demand increment [N m]"], (n, vehicle.n_v))
    return x, u0, vehicle.pseudo_control(x, u0) + dv


def phase_points(vehicle: Vehicle) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """The trim of every flight phase of seed 002 Table 3 (coupling-matrix points)."""
    return [(ph, *vehicle.trim(ph)) for ph in PHASES]


def transition_series(x: np.ndarray) -> dict[str, Any]:
    """Plot series of a transition: rotor tilt [deg], airspeed [m/s], phase, states."""
    return {"tilt_deg": np.degrees(x[:, 12]), "airspeed": np.linalg.norm(x[:, 3:6], axis=1),
            "phase": [state_phase(xi) for xi in x], "x": x}


ENV_DOC = """``tiltbench/Tiltrotor-v0``: track roll, pitch and yaw references at one operating
point of seed 002 Table 3 (``phase="vtol"`` by default; ``"transition_1"``, ``"transition_2"``,
``"transition_3"``, ``"level"``), starting from the trim of that phase.

Action space (``Box(-1, 1)``):

* ``action_mode="pseudo"`` — shape ``(3,)``: body moments ``[M_x, M_y, M_z]`` scaled by
  ``(30, 30, 20)`` N m (``pseudo_scale``; about the largest moments of ``T_n`` (39 N m), the
  fan's thrust ``T_b`` (29.5) and its swing ``A_b`` at full fan thrust (20.9)), allocated by
  ``nullspace`` (seed 002's chain) or any registry name (``edms``…). The
  synchronous thrust ``T_m`` and the rotor tilt belong to the vehicle's one outer loop (the
  thrust-vector loop of the classical transition, here with the tilt held at the phase's
  trim), which holds the altitude and airspeed of the episode's start along the rotors'
  thrust direction.
* ``action_mode="actuator"`` — shape ``(6,)``: ``[T_m, T_n, T_b, A_b, A_t, A_d]`` on their
  ranges (the rotor tilt stays at the phase's trim).

Observation (``float32``, ``(15,)``): attitude errors, body rates, the references, actuator
positions normalised to ``[-1, 1]``. Reward: the declared terms of :mod:`tiltbench.envs.rewards`
(error scale 10°). Terminated past 60° of roll or pitch or a body rate of 20 rad/s; truncated
after 10 s (``"random_steps"``).

``scenario="transition"`` (pseudo mode): the whole seed 002 §V.B profile as one 50 s episode
from the hover trim — VTOL, transitions I–III, level flight at 34 m/s
(:func:`tiltbench.vehicles.tiltrotor_profile.transition`). The agent flies the pitch profile
and holds roll and yaw (their error is the cross-coupling term); the outer loop follows the
profile's altitude and airspeed with ``T_m`` and turns the rotor tilt (15°/s). The
observation grows to ``(20,)``: then the altitude and airspeed errors [m, m/s], their
references, and the rotor tilt [rad]. Any :class:`~tiltbench.vehicles.scenario.Scenario` on
the channels ``("phi", "theta", "psi", "z", "vx")`` does the same (the benchmark's 16 s
``tiny`` transition).
"""

SCHEDULE = EffectorSchedule(
    channels=CHANNELS, phase_of=state_phase, sets=EFFECTOR_SETS,
    phases=PHASE_NAMES, phase_index=state_phase_index,
    thrust_vectoring={"roll": "T_n", "pitch": "T_b", "yaw": "A_b"},
    surface={"roll": "A_d", "pitch": "A_t", "yaw": "T_n"},
    demand_inertia=("J_x", "J_y", "J_z"), zero_share=("T_n",))
"""Seed 002 Table 3 and the thrust-vectoring / surface pairs of its RCAI (§III)."""


PLANT = PlantProfile(
    relative={"mass": 0.05, "J_x": 0.15, "J_y": 0.15, "J_z": 0.15, "L": 0.02, "l": 0.02,
              "k_main": 0.10, "k_fan": 0.15, "C_L_alpha": 0.10, "C_m_de": 0.20,
              "C_l_da": 0.20, "C_n_da": 0.30},
    sensor_noise=navigation_noise(0.02, 0.05),
    sensor_delay=0.005, servo_offset=1.0 * _DEG, backlash=0.5 * _DEG,
    sources=("mass ±5 %, inertia ±15 %, arms ±2 %, rotor and fan coefficients ±10–15 %, "
             "control derivatives ±20–30 %: estimates; navigation noise as the quad-plane's, "
             "one period late; elevon and fan servo trim ±1°, 0.5° backlash",))
"""How a real tiltrotor differs from the model (the benchmark's perturbed plants)."""

PROFILE = register_profile(VehicleProfile(
    name="tiltrotor",
    build=build,
    # seed 002 minimises the change from the previous cycle (eq. 22): u_d = u0; T_m carries
    # lift and speed and is in no Table 3 channel, so the outer loop owns it
    allocation=AllocationProfile(u_d=None, hold=("T_m",), schedule=SCHEDULE),
    env=EnvProfile(
        env_id=BUILT_IN["tiltrotor"].env_id, doc=ENV_DOC, channels=("phi", "theta", "psi"),
        state_index=(6, 7, 8), rate_index=(9, 10, 11), error_scale=(10 * _DEG,) * 3,
        random_limits=(10 * _DEG, 10 * _DEG, 20 * _DEG), pseudo_scale=(30.0, 30.0, 20.0),
        channel_pseudo=(0, 1, 2),  # each axis' moment
        default_allocator="nullspace", incremental=False, disturbance_index=(9, 10, 11),
        inertia=("J_x", "J_y", "J_z"), envelope={6: 60 * _DEG, 7: 60 * _DEG}, rate_limit=20.0,
        start_jitter=(1 * _DEG,) * 3, episode_seconds=10.0,
        outer_loop="tiltrotor_thrust_vector", outer_loop_options={"hold_tilt": True},
        trim_options={"phase": "vtol"}, scenarios={"transition": transition},
        outer_channels={"z": 2, "vx": 3}, outer_observation=(12,),
        outer_reference_options={"hold_tilt": False}),
    flight=FlightProfile(
        controller="tiltrotor_attitude_pid", controller_options={"k_p": 16.0, "k_i": 4.0,
                                                                 "k_d": 8.0},
        outer_loop="tiltrotor_thrust_vector",
        scenarios={"transition": bench_transition},
        # 3° of pitch, 3 m and 3 m/s over the transition
        success_bounds={"theta": 3.0, "z": 3.0, "vx": 3.0},
        tiny_compression=50.0 / 16.0,  # the 50 s transition flown in 16 s
        envelope={6: 1.0, 7: 1.0},
        preset=("tiltrotor-paper", "seed 002 §V.B: generalised inverse vs nullspace minimum "
                "energy over the VTOL -> transition -> level profile (energy per phase, RCAI, "
                "Figs. 16-22)", ("gi", "nullspace", "sqp"), ("transition",)),
        phase_of=state_phase, energy=True, operating_points=phase_points,
        series=transition_series, report=("seed002_energy", "transition")),
    sampling=SamplingProfile(ranges=RANGES, features=(3, 7, 12), sampler=sample),
    render=RenderProfile(view="body"),
    plant=PLANT,
))
"""The registered tiltrotor profile."""
