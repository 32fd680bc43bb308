"""Profile of the PVTOL bench (seed 000): its allocators, environment, loops and scenarios.

See :mod:`tiltbench.vehicles.profile` for what a profile holds. Sources of the numbers are
given beside each; ``docs/parameters.md`` lists them for users.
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
    register_profile,
)
from tiltbench.vehicles.pvtol import PVTOL, PVTOLParams
from tiltbench.vehicles.scenario import Scenario, sinusoid

_DEG = float(np.radians(1.0))


def build(**overrides: Any) -> PVTOL:
    """A PVTOL; ``n_rotors=n`` gives ``n`` alternating FWD-CCW / aft-CW rotors."""
    n = overrides.pop("n_rotors", None)
    if n is not None:
        return PVTOL(PVTOLParams.with_rotors(n, **overrides))
    return PVTOL(PVTOLParams(**overrides))


def pitch_steps(amplitude_deg: float = 20.0, hold: float = 20.0) -> Scenario:
    """Seed 000 §3.1 pitch-varying case: θ steps 0 → +A → −A → 0, ψ held at 0."""
    a = np.radians(amplitude_deg)
    return Scenario("pitch_steps", ("theta", "psi"),
                    ((0.0, 2.0, 2.0 + hold, 2.0 + 2 * hold), (0.0,)),
                    ((0.0, a, -a, 0.0), (0.0,)), 2.0 + 3 * hold, commanded=("theta",))


def yaw_steps(amplitude_deg: float = 20.0, hold: float = 20.0) -> Scenario:
    """Seed 000 §3.1 yaw-varying case: ψ steps 0 → +A → −A → 0, θ held at 0."""
    a = np.radians(amplitude_deg)
    return Scenario("yaw_steps", ("theta", "psi"),
                    ((0.0,), (0.0, 2.0, 2.0 + hold, 2.0 + 2 * hold)),
                    ((0.0,), (0.0, a, -a, 0.0)), 2.0 + 3 * hold, commanded=("psi",))


def mixer_matrix(vehicle: Vehicle) -> tuple[np.ndarray, np.ndarray]:
    """Linear map ``u = offset + K [M_des, N_des]`` of the decentralised mixer.

    Seed 000 eqs. 24 and 27 for the 2-rotor bench (pitch by differential thrust, yaw by
    differential tilt, each computed as if the other demand were zero), generalised to ``n``
    rotors by sharing each demand equally: ``T_i = T_0 + s_i M / (n l_i)``,
    ``δ_i = s_i N / (n T_0 l_i)`` with ``s_i = +1`` FWD, −1 aft.

    Returns:
        ``(K, offset)`` with shapes ``(2n, 2)`` and ``(2n,)``.
    """
    p = vehicle.params
    n = len(p.arm)
    k = np.zeros((2 * n, 2))
    offset = np.zeros(2 * n)
    for i in range(n):
        s = 1.0 if p.forward[i] else -1.0
        k[2 * i, 0] = s / (n * p.arm[i])
        k[2 * i + 1, 1] = s / (n * p.thrust_eq * p.arm[i])
        offset[2 * i] = p.thrust_eq
    return k, offset


def bench_pitch_steps(size: str) -> Scenario:
    """The benchmark's pitch steps: 20 s holds (``"full"``, the seed's) or 3 s (``"tiny"``)."""
    return pitch_steps(hold=20.0 if size == "full" else 3.0)


def bench_yaw_steps(size: str) -> Scenario:
    """The benchmark's yaw steps: 20 s holds (``"full"``, the seed's) or 3 s (``"tiny"``)."""
    return yaw_steps(hold=20.0 if size == "full" else 3.0)


def simultaneous_steps(size: str) -> Scenario:
    """Held out: pitch and yaw step together, then in opposite senses (15° and 20°)."""
    h = 8.0 if size == "full" else 3.0
    p, y = np.radians(15.0), np.radians(20.0)
    return Scenario("simultaneous_steps", ("theta", "psi"),
                    ((0.0, 2.0, 2.0 + h, 2.0 + 2 * h, 2.0 + 3 * h),) * 2,
                    ((0.0, p, p, -p, 0.0), (0.0, y, -y, y, 0.0)), 2.0 + 4 * h,
                    commanded=("theta", "psi"))


def pitch_sinusoid(size: str) -> Scenario:
    """Held out: pitch follows 15° at 0.2 Hz, yaw held."""
    return sinusoid("pitch_sinusoid", ("theta", "psi"), "theta", np.radians(15.0), 0.2,
                    21.0 if size == "full" else 6.0)


def large_pitch_steps(size: str) -> Scenario:
    """Held out: the seed's pitch steps at 30° (the random training steps reach 20°)."""
    return replace(pitch_steps(30.0, hold=8.0 if size == "full" else 3.0),
                   name="large_pitch_steps")


RANGES = {"thrust [fraction of max]": (0.05, 0.95), "tilt [fraction of range]": (-0.9, 0.9),
          "demand increment [N m]": (-0.05, 0.05)}
"""Distillation ranges: chosen to cover what the seed 000 §3.1 loops visit, with margin."""


def sample(vehicle: Vehicle, rng: np.random.Generator, n: int,
           ranges: Mapping[str, tuple[float, float]]) -> tuple[np.ndarray, np.ndarray,
                                                               np.ndarray]:
    """Thrusts and tilts uniform over fractions of their range; moments do not depend on x."""
    hi = vehicle.upper
    x = np.zeros((n, vehicle.n_x))
    u0 = np.empty((n, vehicle.n_u))
    half = vehicle.n_u // 2
    u0[:, 0::2] = hi[0::2] * rng.uniform(*ranges["thrust [fraction of max]"], (n, half))
    u0[:, 1::2] = hi[1::2] * rng.uniform(*ranges["tilt [fraction of range]"], (n, half))
    dv = rng.uniform(*ranges["demand increment [N m]"], (n, vehicle.n_v))
    return x, u0, vehicle.pseudo_control(x, u0) + dv


ENV_DOC = """``tiltbench/PVTOL-v0``: track pitch and yaw references on the n-rotor PVTOL bench.

Action space (``Box(-1, 1)``):

* ``action_mode="pseudo"`` — shape ``(2,)``: the virtual moments ``[M_des, N_des]`` scaled by
  ``pseudo_scale`` (0.1 N m); an allocator from the registry (default ``svd``) turns them into
  actuator commands at every step;
* ``action_mode="actuator"`` — shape ``(2n,)``: ``[T_1, δ_1, …]`` mapped linearly onto the
  actuator ranges.

Observation (``float32``, shape ``(6 + 2n,)``): pitch and yaw tracking errors
``θ_ref − θ``, ``ψ_ref − ψ`` [rad]; pitch and yaw rates ``q``, ``r`` [rad/s]; the references
``θ_ref``, ``ψ_ref`` [rad]; the actuator positions normalised to ``[-1, 1]``.

Reward: the declared terms of :mod:`tiltbench.envs.rewards` (error scale 10°).

Episodes: ``"random_steps"`` (20 s) by default, or ``"pitch_steps"`` / ``"yaw_steps"`` of
seed 000 §3.1; ``terminated`` past ``|θ| > 45°``, ``|ψ| > 120°`` or a rate above 20 rad/s.
Vehicle overrides such as ``n_rotors=4``, ``I_yy=…`` are accepted.
"""

PLANT = PlantProfile(
    relative={"torque_ratio": (0.3, 0.03), "arm": 0.0025, "I_yy": 0.2, "I_zz": 0.2},
    absolute={"friction_pitch": (0.0, 0.02), "friction_yaw": (0.0, 0.02)},
    sensor_noise={0: 0.2 * _DEG, 1: 0.2 * _DEG, 2: 1.0 * _DEG, 3: 1.0 * _DEG},
    sensor_delay=0.005,
    sources=("torque ratio ±30 % for both rotors (small-propeller k is poorly known) and "
             "±3 % between them; arms ±0.25 % (0.5 mm): "
             "the seed's inertia-scaled PIDs need 1.4 rad of pitch error to hold the 0.033 "
             "N m of a 2 % imbalance, so a bench that flies is balanced to about a "
             "millimetre (measured: 1 mm keeps it in, 4 mm drives it out of the envelope); "
             "inertias ±20 %: the estimate's own range "
             "(PVTOLParams); friction 0–0.02 N m s/rad: seed 000 §3.2 names friction, "
             "uncalibrated; IMU 0.2°, 1°/s, one 5 ms sample late. No servo offset or "
             "backlash: with the seed's soft PIDs a 0.2° tilt offset alone leaves 39 deg² of "
             "yaw error and 0.1–0.5° of backlash makes the yaw loop hunt (70–700 deg², "
             "measured with Plant by hand), so they would measure the PIDs, not the "
             "allocators",))
"""How a real pvtol differs from the model (the benchmark's perturbed plants)."""

PROFILE = register_profile(VehicleProfile(
    name="pvtol",
    build=build,
    allocation=AllocationProfile(u_d="trim", svd_mode="static", svd_static=True,
                                 linear_mixer=mixer_matrix),
    env=EnvProfile(
        env_id=BUILT_IN["pvtol"].env_id, doc=ENV_DOC, channels=("theta", "psi"),
        state_index=(0, 1), rate_index=(2, 3), error_scale=(10 * _DEG, 10 * _DEG),
        random_limits=(20 * _DEG, 30 * _DEG), pseudo_scale=(0.1, 0.1),
        channel_pseudo=(0, 1),  # M on pitch, N on yaw
        default_allocator="svd", incremental=False, disturbance_index=(2, 3),
        # pitch: the flight profile's 60° (below), so that a policy flies the benchmark's
        # envelope (the held-out 30° steps overshoot to 47° under PID + svd)
        inertia=("I_yy", "I_zz"), envelope={0: 60 * _DEG, 1: 120 * _DEG}, rate_limit=20.0,
        start_jitter=(2 * _DEG, 2 * _DEG), episode_seconds=20.0,
        scenarios={"pitch_steps": pitch_steps, "yaw_steps": yaw_steps}),
    flight=FlightProfile(
        controller="pvtol_pid",
        scenarios={"pitch_steps": bench_pitch_steps, "yaw_steps": bench_yaw_steps},
        heldout={"simultaneous_steps": simultaneous_steps, "pitch_sinusoid": pitch_sinusoid,
                 "large_pitch_steps": large_pitch_steps},
        # the 40° steps of seed 000 §3.1 give about 7–8° RMS with the seed's PIDs (the
        # transients dominate); 12° flags a loop that no longer settles
        success_bounds={"theta": 12.0, "psi": 12.0},
        # tiny holds 3 s instead of 20: measured RMS 9.5° / 14.9° (tiny) against 3.86° / 5.52°
        # (full), ratios 2.5 and 2.7 against √(20/3) = 2.58
        tiny_compression=20.0 / 3.0,
        envelope={0: 60 * _DEG},
        preset=("pvtol-paper", "seed 000 §3.1: mixer vs svd (and sqp, neural), pitch- and "
                "yaw-varying (Table 5, Figs. 9-13)", ("mixer", "svd", "sqp"),
                ("pitch_steps", "yaw_steps")),
        report=("seed000_table5", "steps")),
    sampling=SamplingProfile(ranges=RANGES, features=(), sampler=sample),
    render=RenderProfile(view="bench"),
    plant=PLANT,
))
"""The registered PVTOL profile."""
