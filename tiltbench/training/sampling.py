"""Where the distilled allocator is trained: state, actuator and demand ranges per vehicle.

Quad-plane: seed 001 Table 5 (:func:`tiltbench.eval.local_minima.sample_table5`). PVTOL and
tiltrotor: the analogous ranges documented in :data:`RANGES`, chosen to cover what the seeds'
closed loops visit (seed 000 §3.1 and 002 §V.B) with margin.

Each sampler returns ``(x, u0, v)``: states ``(n, n_x)``, current actuators ``(n, n_u)`` and
absolute demands ``(n, n_v)`` (``f(x, u0) + Δ``), plus the state indices it varies (the state
features the network sees; the others are constant in the samples).
"""

from __future__ import annotations

import numpy as np

from tiltbench.vehicles.base import Vehicle

RANGES: dict[str, dict[str, tuple[float, float]]] = {
    "quadplane": {
        "rotor speed [rad/s]": (150.0, 950.0), "elevation [deg]": (-90.0, 25.0),
        "azimuth [deg]": (-45.0, 45.0), "roll, pitch [deg]": (-20.0, 20.0),
        "forward speed [m/s]": (0.0, 3.0), "demand increment [m/s², rad/s²]": (-5.0, 5.0),
    },
    "pvtol": {
        "thrust [fraction of max]": (0.05, 0.95), "tilt [fraction of range]": (-0.9, 0.9),
        "demand increment [N m]": (-0.05, 0.05),
    },
    "tiltrotor": {
        "rotor tilt [deg]": (0.0, 90.0), "airspeed [m/s]": (0.0, 35.0),
        "pitch [deg]": (-5.0, 12.0), "T_m [fraction of max]": (0.05, 0.8),
        "fan thrust [fraction of max]": (0.0, 0.9),
        "other actuators [fraction of range]": (-1.0, 1.0),
        "demand increment [N m]": (-15.0, 15.0),
    },
}
"""Documented sampling ranges per vehicle (uniform)."""

FEATURES: dict[str, tuple[int, ...]] = {"quadplane": (3, 6, 7), "pvtol": (),
                                        "tiltrotor": (3, 7, 12)}
"""State indices each sampler varies: quad-plane ``(vx, φ, θ)``; tiltrotor ``(vx, θ, A_rl)``;
the PVTOL's moments do not depend on its state."""


def sample(vehicle: Vehicle, rng: np.random.Generator,
           n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Draw ``n`` (state, actuators, demand) samples over the vehicle's :data:`RANGES`.

    Raises:
        ValueError: for a vehicle without ranges or ``n < 1``.
    """
    if n < 1:
        raise ValueError("n: need at least one sample")
    if vehicle.name == "quadplane":
        from tiltbench.eval.local_minima import sample_table5

        return sample_table5(vehicle, rng, n)
    lo, hi = vehicle.lower, vehicle.upper
    if vehicle.name == "pvtol":
        r = RANGES["pvtol"]
        x = np.zeros((n, vehicle.n_x))
        u0 = np.empty((n, vehicle.n_u))
        u0[:, 0::2] = hi[0::2] * rng.uniform(*r["thrust [fraction of max]"], (n, vehicle.n_u // 2))
        u0[:, 1::2] = hi[1::2] * rng.uniform(*r["tilt [fraction of range]"], (n, vehicle.n_u // 2))
        dv = rng.uniform(*r["demand increment [N m]"], (n, vehicle.n_v))
        return x, u0, vehicle.pseudo_control(x, u0) + dv
    if vehicle.name == "tiltrotor":
        r = RANGES["tiltrotor"]
        x = np.zeros((n, vehicle.n_x))
        x[:, 12] = np.radians(rng.uniform(*r["rotor tilt [deg]"], n))
        x[:, 3] = rng.uniform(*r["airspeed [m/s]"], n)
        x[:, 7] = np.radians(rng.uniform(*r["pitch [deg]"], n))
        frac = rng.uniform(*r["other actuators [fraction of range]"], (n, vehicle.n_u))
        u0 = 0.5 * (lo + hi) + 0.5 * (hi - lo) * frac
        u0[:, 0] = hi[0] * rng.uniform(*r["T_m [fraction of max]"], n)
        u0[:, 2] = hi[2] * rng.uniform(*r["fan thrust [fraction of max]"], n)  # 0 = retired
        dv = rng.uniform(*r["demand increment [N m]"], (n, vehicle.n_v))
        return x, u0, vehicle.pseudo_control(x, u0) + dv
    raise ValueError(f"vehicle: no sampling ranges for {vehicle.name!r}")
