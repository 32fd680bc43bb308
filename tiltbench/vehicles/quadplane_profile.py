"""Profile of the dual-axis tilting-rotor quad-plane (seed 001).

See :mod:`tiltbench.vehicles.profile` for what a profile holds; ``docs/parameters.md`` for the
sources of the numbers.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from tiltbench.vehicles import frames as fr
from tiltbench.vehicles.backend import NUMPY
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
from tiltbench.vehicles.quadplane import QuadPlane, QuadPlaneParams
from tiltbench.vehicles.scenario import Scenario

_DEG = float(np.radians(1.0))

SEED_TABLE3_SCALES = (425.0,) * 4 + (2.705,) * 4 + (0.785,) * 4
"""Seed 001 Table 3 normalisation scales (motors, elevation, azimuth); the elevation scale
2.705 rad is not half the 2.007 rad travel that eq. 25 would give."""


def build(**overrides: Any) -> QuadPlane:
    """A quad-plane; ``preset="gen1"`` gives the earlier Gen-1 airframe (default ``"gen2"``)."""
    preset = overrides.pop("preset", "gen2")
    if preset == "gen1":
        return QuadPlane(QuadPlaneParams.gen1(**overrides))
    if preset != "gen2":
        raise ValueError(f"preset: unknown quad-plane preset {preset!r}; use 'gen1' or 'gen2'")
    return QuadPlane(QuadPlaneParams(**overrides))


def manoeuvre(attitude_deg: float = 20.0, altitude_step: float = 1.0,
              position_step: float = 1.0) -> Scenario:
    """Seed 001 §4.4: roll and pitch to 20°, then an altitude and a position step.

    Hover 2 s; roll and pitch commanded to ``attitude_deg`` at 2 s and held; at 8 s a climb of
    ``altitude_step`` [m] and a step of ``position_step`` [m] north and east; 18 s in all.
    """
    a = np.radians(attitude_deg)
    return Scenario(
        "quadplane_manoeuvre", ("x", "y", "z", "phi", "theta", "psi"),
        ((0.0, 8.0), (0.0, 8.0), (0.0, 8.0), (0.0, 2.0), (0.0, 2.0), (0.0,)),
        ((0.0, position_step), (0.0, position_step), (0.0, -altitude_step), (0.0, a), (0.0, a),
         (0.0,)),
        18.0, commanded=("x", "y", "z", "phi", "theta"))


def bench_manoeuvre(size: str) -> Scenario:
    """The benchmark's manoeuvre: the seed's 18 s (``"full"``) or its first 3 s (``"tiny"``)."""
    return manoeuvre() if size == "full" else manoeuvre().truncated(3.0)


def mirrored_manoeuvre(size: str) -> Scenario:
    """Held out: the manoeuvre mirrored (−20° of roll and pitch, descent, steps south-west)."""
    sc = replace(manoeuvre(-20.0, -1.0, -1.0), name="mirrored_manoeuvre")
    return sc if size == "full" else sc.truncated(3.0)


def larger_manoeuvre(size: str) -> Scenario:
    """Held out: roll and pitch to 25° at once, a 2 m climb and 2 m position steps."""
    sc = replace(manoeuvre(25.0, 2.0, 2.0), name="larger_manoeuvre")
    return sc if size == "full" else sc.truncated(3.0)


LANDING_START_HEIGHT = 1.0
"""Rotor height above the ground where the landing scenario starts [m]."""
LANDING_FINAL_HEIGHT = 0.08
"""Rotor height the landing descends to and holds [m]: about a third of a propeller diameter,
where seed 002 eq. 19 gives a thrust gain of about 1.12 (1 above 1.2 diameters)."""


def landing(size: str) -> Scenario:
    """A landing into ground effect: a hover 1 m above the ground, descended to 8 cm and held.

    The rotors start :data:`LANDING_START_HEIGHT` above the ground (``ground_height``, the
    scenario's vehicle override) and descend at a constant rate to
    :data:`LANDING_FINAL_HEIGHT`, where they stay in ground effect (the model has no contact,
    so the vehicle hovers rather than touching down). Attitude and horizontal position are held:
    their error is cross-coupling. ``"full"``: 1 s hover, a 5 s descent (0.18 m/s), 4 s held;
    ``"tiny"``: the same in 3 s (0.5 s, 2 s, 0.5 s).
    """
    t0, t1, end = (1.0, 6.0, 10.0) if size == "full" else (0.5, 2.5, 3.0)
    depth = LANDING_START_HEIGHT - LANDING_FINAL_HEIGHT
    return Scenario(
        "landing", ("x", "y", "z", "phi", "theta", "psi"),
        ((0.0,), (0.0,), (0.0, t0, t1), (0.0,), (0.0,), (0.0,)),
        ((0.0,), (0.0,), (0.0, 0.0, depth), (0.0,), (0.0,), (0.0,)),
        end, commanded=("z",), interpolation="linear",
        vehicle_overrides=(("ground_height", LANDING_START_HEIGHT),))


def desired_actuators(vehicle: Vehicle) -> np.ndarray:
    """Seed 001 eq. 20's ``u_d``: motors at their minimum speed, tilts 0."""
    return np.concatenate([np.full(4, vehicle.params.omega_min), np.zeros(8)])


def seed_table3_scales(vehicle: Vehicle) -> np.ndarray:
    """The normalisation scales printed in seed 001 Table 3."""
    return np.array(SEED_TABLE3_SCALES)


RANGES = {
    "rotor speed [rad/s]": (150.0, 950.0), "elevation [deg]": (-90.0, 25.0),
    "azimuth [deg]": (-45.0, 45.0), "roll, pitch [deg]": (-20.0, 20.0),
    "forward speed [m/s]": (0.0, 3.0), "demand increment [m/s², rad/s²]": (-5.0, 5.0),
}
"""Seed 001 Table 5: the ranges of its Monte-Carlo study and of the distilled allocator."""


def sample_table5(vehicle: Vehicle, rng: np.random.Generator, n: int,
                  ranges: Mapping[str, tuple[float, float]] = RANGES
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """States, actuators and demands over seed 001 Table 5 (:data:`RANGES`).

    Randomised: rotor speeds, elevation, azimuth, linear and angular acceleration increments,
    pitch and roll, forward speed. Constant: body rates, lateral and vertical speed and yaw
    zero.

    Returns:
        ``(x, u0, v)`` of shapes ``(n, 12)``, ``(n, 12)``, ``(n, 6)``; ``v`` is the absolute
        demand ``f(x, u0) + Δ``.
    """
    x = np.zeros((n, vehicle.n_x))
    x[:, 6] = np.radians(rng.uniform(*ranges["roll, pitch [deg]"], n))
    x[:, 7] = np.radians(rng.uniform(*ranges["roll, pitch [deg]"], n))
    x[:, 3] = rng.uniform(*ranges["forward speed [m/s]"], n)
    u0 = np.column_stack([
        rng.uniform(*ranges["rotor speed [rad/s]"], (n, 4)),
        np.radians(rng.uniform(*ranges["elevation [deg]"], (n, 4))),
        np.radians(rng.uniform(*ranges["azimuth [deg]"], (n, 4))),
    ])
    dv = rng.uniform(*ranges["demand increment [m/s², rad/s²]"], (n, vehicle.n_v))
    return x, u0, vehicle.pseudo_control(x, u0) + dv


def rotors(vehicle: Vehicle, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotor positions and thrust directions in body axes, scaled by ``½ (Ω/Ω_max)²``."""
    p = vehicle.params
    pos = np.array(p.rotor_positions)
    thrust = np.empty((4, 3))
    for k in range(4):
        rbp = np.array(fr.r_bp(NUMPY, u[4 + k], u[8 + k]), dtype=float)
        thrust[k] = 0.5 * (u[k] / p.omega_max) ** 2 * (rbp @ np.array([0.0, 0.0, -1.0]))
    return pos, thrust


ENV_DOC = """``tiltbench/QuadPlane-v0``: track position and attitude references in hover (the
seed's flight regime, §4.2: fully actuated, attitude and position independent).

Action space (``Box(-1, 1)``):

* ``action_mode="pseudo"`` — shape ``(6,)``: the INDI pseudo-control of seed 001 eq. 11,
  ``[ẍ, ÿ, z̈]`` earth-frame accelerations scaled by 5 m/s² and ``[ṗ, q̇, ṙ]`` body angular
  accelerations scaled by 20 rad/s² (``pseudo_scale``); the allocator (default ``sqp``, the
  seed's nonlinear allocation; any registry name) inverts it incrementally around the measured
  acceleration of the full model (eqs. 6–9). Zero action is hover.
* ``action_mode="actuator"`` — shape ``(12,)``: ``[Ω1..4, b1..4, g1..4]`` mapped onto their
  ranges (seed 001 Table 2).

Observation (``float32``, shape ``(30,)``): tracking errors ``ref − [x, y, z, φ, θ, ψ]``
(m, rad), earth-frame velocities and body rates (m/s, rad/s), the references, the actuator
positions normalised to ``[-1, 1]``. Reward: the declared terms of :mod:`tiltbench.envs.rewards`
(error scales 1 m and 10°). Terminated when roll or pitch pass 75°, the vehicle is 50 m away or
a speed/rate passes 30; truncated at the scenario's end (``"random_steps"`` 10 s by default, or
``"manoeuvre"``, seed 001 §4.4).

Actuator dynamics are seed 001 eqs. 22–24 at 500 Hz, so an allocator's commands are followed
as the vehicle's servos follow them — what makes the WLS oscillation of §4.5 appear. Vehicle
overrides such as ``preset="gen1"`` are accepted.
"""

PLANT = PlantProfile(
    relative={"mass": 0.05, "I_xx": 0.15, "I_yy": 0.15, "I_zz": 0.15, "K_T": 0.10,
              "K_M": 0.20, "l_1": 0.02, "l_2": 0.02, "l_3": 0.02, "l_4": 0.02,
              "C_L_alpha": 0.10, "C_D0": 0.20, "C_m_alpha": 0.20},
    absolute={"l_z": (-0.01, 0.01)},
    sensor_noise=navigation_noise(0.02, 0.05),
    sensor_delay=0.004, servo_offset=1.0 * _DEG, backlash=0.5 * _DEG,
    sources=("mass ±5 %, inertia ±15 %, K_T ±10 %, K_M ±20 %, arms ±2 %, CoG ±1 cm "
             "vertical, lift slope ±10 %, C_D0 and C_m_alpha ±20 %: estimates of bench "
             "identification; position 2 cm, velocity 5 cm/s, attitude 0.2–0.5°, rates 1°/s, "
             "2 periods late: a GNSS/IMU estimate; tilt servo trim ±1°, 0.5° backlash",))
"""How a real quadplane differs from the model (the benchmark's perturbed plants)."""

PROFILE = register_profile(VehicleProfile(
    name="quadplane",
    build=build,
    # seed 001 §4.2.3 (eqs. 19–20): W_v, W_u, u_d motors at the minimum speed and tilts 0
    allocation=AllocationProfile(
        W_v=(0.01, 0.01, 0.02, 0.2, 0.2, 0.01), W_u=(3.0,) * 4 + (1.0,) * 8,
        u_d=desired_actuators, normalisations={"seed_table3": seed_table3_scales},
        learned=("neural", "neural_refined")),
    env=EnvProfile(
        env_id=BUILT_IN["quadplane"].env_id, doc=ENV_DOC,
        channels=("x", "y", "z", "phi", "theta", "psi"), state_index=(0, 1, 2, 6, 7, 8),
        rate_index=(3, 4, 5, 9, 10, 11),
        error_scale=(1.0, 1.0, 1.0, 10 * _DEG, 10 * _DEG, 10 * _DEG),
        random_limits=(2.0, 2.0, 2.0, 20 * _DEG, 20 * _DEG, 30 * _DEG),
        pseudo_scale=(5.0, 5.0, 5.0, 20.0, 20.0, 20.0),
        channel_pseudo=(0, 1, 2, 3, 4, 5),  # each axis' acceleration
        default_allocator="sqp",
        incremental=True, disturbance_index=(9, 10, 11), inertia=("I_xx", "I_yy", "I_zz"),
        envelope={6: 75 * _DEG, 7: 75 * _DEG, 0: 50.0, 1: 50.0, 2: 50.0}, rate_limit=30.0,
        start_jitter=(0.1, 0.1, 0.1, 2 * _DEG, 2 * _DEG, 2 * _DEG), episode_seconds=10.0,
        scenarios={"manoeuvre": manoeuvre}),
    flight=FlightProfile(
        controller="quadplane_indi", incremental=True,
        scenarios={"manoeuvre": bench_manoeuvre, "landing": landing}, main_scenario="manoeuvre",
        heldout={"mirrored_manoeuvre": mirrored_manoeuvre, "larger_manoeuvre": larger_manoeuvre},
        # 0.5 m and 6° over seed 001 §4.4 (SQP: 0.1 m, 1.5°)
        success_bounds={"x": 0.5, "y": 0.5, "z": 0.5, "phi": 6.0, "theta": 6.0},
        envelope={6: 1.2, 7: 1.2, 2: 20.0},
        preset=("quadplane-paper", "seed 001 §4.4-4.5: INDI with each allocator of Table 4 on "
                "the attitude/altitude/position manoeuvre (Figs. 12-14), and a landing into "
                "ground effect (seed 002 eq. 19)",
                ("piu", "wls", "wls_identity", "wls_local_10", "wls_local_5", "sqp"),
                ("manoeuvre", "landing")),
        report=("seed001_table4", "tilts")),
    sampling=SamplingProfile(ranges=RANGES, features=(3, 6, 7), sampler=sample_table5),
    render=RenderProfile(view="body", rotors=rotors),
    plant=PLANT,
))
"""The registered quad-plane profile."""
