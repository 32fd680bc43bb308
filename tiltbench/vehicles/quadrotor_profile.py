"""Profile of the plain X quadrotor: allocators, environment, loops, scenarios.

See :mod:`tiltbench.vehicles.profile` for what a profile holds; ``docs/parameters.md`` for the
sources of the numbers. This vehicle was added as the test of the architecture: its model, this
file, the import in ``tiltbench/vehicles/__init__.py`` and its tests are all it took.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from tiltbench.vehicles.base import Vehicle
from tiltbench.vehicles.catalogue import BUILT_IN
from tiltbench.vehicles.profile import (
    AllocationProfile,
    EnvProfile,
    FlightProfile,
    PlantProfile,
    RenderProfile,
    SamplingProfile,
    VehicleProfile,
    navigation_noise,
    register_profile,
)
from tiltbench.vehicles.quadrotor import Quadrotor, QuadrotorParams
from tiltbench.vehicles.scenario import Scenario, sinusoid

_DEG = float(np.radians(1.0))
_P = QuadrotorParams()


def build(**overrides: Any) -> Quadrotor:
    """A quadrotor with parameter overrides."""
    return Quadrotor(QuadrotorParams(**overrides))


def attitude_steps(amplitude_deg: float = 15.0, hold: float = 3.0) -> Scenario:
    """Roll steps 0 → +A → −A → 0, then the same in pitch; altitude and yaw held."""
    a = np.radians(amplitude_deg)
    t0 = 1.0
    roll_t = (0.0, t0, t0 + hold, t0 + 2 * hold)
    pitch_t = tuple(t + 3 * hold for t in roll_t)
    pitch_t = (0.0, *pitch_t[1:])
    return Scenario("attitude_steps", ("z", "phi", "theta", "psi"),
                    ((0.0,), roll_t, pitch_t, (0.0,)),
                    ((0.0,), (0.0, a, -a, 0.0), (0.0, a, -a, 0.0), (0.0,)),
                    t0 + 6 * hold + 1.0, commanded=("phi", "theta"))


def altitude_step(climb: float = 1.0, hold: float = 4.0) -> Scenario:
    """A climb of ``climb`` m at 1 s and back down after ``hold`` s; attitude held level."""
    return Scenario("altitude_step", ("z", "phi", "theta", "psi"),
                    ((0.0, 1.0, 1.0 + hold), (0.0,), (0.0,), (0.0,)),
                    ((0.0, -climb, 0.0), (0.0,), (0.0,), (0.0,)), 2.0 + 2 * hold,
                    commanded=("z",))


def bench_attitude_steps(size: str) -> Scenario:
    """The benchmark's attitude steps: 3 s holds (``"full"``) or 1 s (``"tiny"``)."""
    return attitude_steps(hold=3.0 if size == "full" else 1.0)


def bench_altitude_step(size: str) -> Scenario:
    """The benchmark's altitude step: 4 s holds (``"full"``) or 2.5 s (``"tiny"``)."""
    return altitude_step(hold=4.0 if size == "full" else 2.5)


def opposite_steps(size: str) -> Scenario:
    """Held out: roll and pitch step at once in opposite senses (±15°), then swap."""
    h = 3.0 if size == "full" else 1.0
    a = np.radians(15.0)
    return Scenario("opposite_steps", ("z", "phi", "theta", "psi"),
                    ((0.0,), (0.0, 1.0, 1.0 + h, 1.0 + 2 * h), (0.0, 1.0, 1.0 + h, 1.0 + 2 * h),
                     (0.0,)),
                    ((0.0,), (0.0, a, -a, 0.0), (0.0, -a, a, 0.0), (0.0,)), 2.0 + 3 * h,
                    commanded=("phi", "theta"))


def roll_sinusoid(size: str) -> Scenario:
    """Held out: roll follows 15° at 0.5 Hz; altitude, pitch and yaw held."""
    return sinusoid("roll_sinusoid", ("z", "phi", "theta", "psi"), "phi", np.radians(15.0),
                    0.5, 9.0 if size == "full" else 3.0)


def large_attitude_steps(size: str) -> Scenario:
    """Held out: the attitude steps at 30°."""
    return replace(attitude_steps(30.0, hold=3.0 if size == "full" else 1.0),
                   name="large_attitude_steps")


def mixer_matrix(vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray]:
    """The classical X mixer: the inverse of the constant effectiveness, no offset."""
    x0 = np.zeros(vehicle.n_x)
    return np.linalg.inv(vehicle.effectiveness(x0, np.zeros(vehicle.n_u))), np.zeros(vehicle.n_u)


RANGES = {"thrust [fraction of max]": (0.05, 0.95),
          "thrust increment [fraction of weight]": (-0.5, 0.5),
          "moment increment [N m]": (-2e-3, 2e-3)}
"""Distillation ranges: thrust and moments do not depend on the state."""


def sample(vehicle: Vehicle, rng: np.random.Generator, n: int,
           ranges: Mapping[str, tuple[float, float]]) -> tuple[np.ndarray, np.ndarray,
                                                               np.ndarray]:
    """Rotor thrusts uniform over a fraction of their range, demand increments around them."""
    p = vehicle.params
    x = np.zeros((n, vehicle.n_x))
    u0 = vehicle.upper * rng.uniform(*ranges["thrust [fraction of max]"], (n, vehicle.n_u))
    dv = np.column_stack([
        p.mass * p.gravity * rng.uniform(*ranges["thrust increment [fraction of weight]"], n),
        rng.uniform(*ranges["moment increment [N m]"], (n, 3))])
    return x, u0, vehicle.pseudo_control(x, u0) + dv


def rotors(vehicle: Vehicle, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotor positions (scaled to the drawing) and thrust along −z body."""
    p = vehicle.params
    pos = np.array(p.rotor_positions) / p.arm * 0.5
    thrust = np.zeros((4, 3))
    thrust[:, 2] = -0.5 * u / p.thrust_max
    return pos, thrust


ENV_DOC = """``tiltbench/Quadrotor-v0``: track altitude and attitude references on a plain X
quadrotor (Crazyflie 2.x parameters) — the classical RL baseline airframe, with nothing to
allocate beyond a square, constant effectiveness.

Action space (``Box(-1, 1)``):

* ``action_mode="pseudo"`` — shape ``(4,)``: increments of ``[T, M_x, M_y, M_z]`` around
  hover, scaled by half the weight and by 200 rad/s² of angular acceleration
  (``pseudo_scale``); an allocator (default ``wls``) turns them into rotor thrusts;
* ``action_mode="actuator"`` — shape ``(4,)``: the four rotor thrusts on their range.

Observation (``float32``, ``(16,)``): errors of ``[z, φ, θ, ψ]``, the vertical speed and body
rates, the references, the thrusts normalised to ``[-1, 1]``. Reward: the declared terms of
:mod:`tiltbench.envs.rewards` (error scales 0.5 m and 10°). Terminated past 60° of roll or
pitch, 10 m of height from the start or a rate of 30 (not on horizontal position: the
observation has none, and an attitude step carries any loop away, 25 m in x and y over the
benchmark's ``attitude_steps`` with the classical loop); truncated after 10 s
(``"random_steps"``), or fly ``"attitude_steps"`` / ``"altitude_step"``.
"""

_PSEUDO_SCALE = (0.5 * _P.mass * _P.gravity, 200 * _P.I_xx, 200 * _P.I_yy, 200 * _P.I_zz)
"""Half the weight [N] and 200 rad/s² of angular acceleration [N m]: the env's action scale."""

_LOOPS = ({"out": 0, "ref": 0, "state": 2, "rate": 5, "scale": "-mass", "k_p": 4.0,
           "k_i": 1.0, "k_d": 4.0},
          {"out": 1, "ref": 1, "state": 6, "rate": 9, "scale": "I_xx", "k_p": 25.0,
           "k_i": 5.0, "k_d": 10.0},
          {"out": 2, "ref": 2, "state": 7, "rate": 10, "scale": "I_yy", "k_p": 25.0,
           "k_i": 5.0, "k_d": 10.0},
          {"out": 3, "ref": 3, "state": 8, "rate": 11, "scale": "I_zz", "k_p": 16.0,
           "k_i": 2.0, "k_d": 8.0, "wrap": True})
"""Altitude and attitude PIDs (gains chosen here: ~1 s altitude, ~0.4 s attitude)."""

PLANT = PlantProfile(
    relative={"mass": 0.05, "I_xx": 0.15, "I_yy": 0.15, "I_zz": 0.15, "arm": 0.02,
              "torque_ratio": 0.20},
    sensor_noise=navigation_noise(0.01, 0.03),
    sensor_delay=0.002,
    sources=("mass ±5 %, inertia ±15 %, arm ±2 %, torque ratio ±20 %: estimates for a "
             "Crazyflie-class airframe; motion-capture position 1 cm, IMU 0.2°, 1°/s, one "
             "period late",))
"""How a real quadrotor differs from the model (the benchmark's perturbed plants)."""

PROFILE = register_profile(VehicleProfile(
    name="quadrotor",
    build=build,
    # W_v = 1 / the action scale: thrust [N] and moments [N m] differ by 100×, and unit weights
    # would let the weighted allocators trade away a third of a moment demand (measured)
    allocation=AllocationProfile(W_v=tuple(1.0 / s for s in _PSEUDO_SCALE), u_d="trim",
                                 linear_mixer=mixer_matrix),
    env=EnvProfile(
        env_id=BUILT_IN["quadrotor"].env_id, doc=ENV_DOC, channels=("z", "phi", "theta", "psi"),
        state_index=(2, 6, 7, 8), rate_index=(5, 9, 10, 11),
        error_scale=(0.5, 10 * _DEG, 10 * _DEG, 10 * _DEG),
        random_limits=(1.0, 20 * _DEG, 20 * _DEG, 30 * _DEG),
        pseudo_scale=_PSEUDO_SCALE,
        channel_pseudo=(0, 1, 2, 3),  # thrust on altitude, each axis' moment
        default_allocator="wls", incremental=False, disturbance_index=(9, 10, 11),
        inertia=("I_xx", "I_yy", "I_zz"),
        envelope={6: 60 * _DEG, 7: 60 * _DEG, 2: 10.0}, rate_limit=30.0,
        start_jitter=(0.05, 2 * _DEG, 2 * _DEG, 2 * _DEG), episode_seconds=10.0,
        scenarios={"attitude_steps": attitude_steps, "altitude_step": altitude_step},
        pseudo_about_trim=True),
    flight=FlightProfile(
        controller="channel_pid", controller_options={"loops": _LOOPS, "about_trim": True},
        scenarios={"attitude_steps": bench_attitude_steps, "altitude_step": bench_altitude_step},
        heldout={"opposite_steps": opposite_steps, "roll_sinusoid": roll_sinusoid,
                 "large_attitude_steps": large_attitude_steps},
        # RMS over the steps, transients included: 1 m climbs give 0.39 m (full) and 0.47 m
        # (tiny) with the PIDs here; 15° steps 4.3° and 6.6°
        success_bounds={"z": 0.6, "phi": 8.0, "theta": 8.0, "psi": 3.0},
        envelope={6: 1.2, 7: 1.2, 2: 20.0},
        preset=("quadrotor", "plain X quadrotor: the classical mixer against piu, wls and sqp "
                "on attitude and altitude steps", ("mixer", "piu", "wls", "sqp"),
                ("attitude_steps", "altitude_step")),
        report=("steps",)),
    sampling=SamplingProfile(ranges=RANGES, features=(), sampler=sample),
    render=RenderProfile(view="body", rotors=rotors),
    plant=PLANT,
))
"""The registered quadrotor profile."""
