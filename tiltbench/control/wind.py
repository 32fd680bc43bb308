"""Wind and Dryden turbulence around the aircraft a loop flies.

The air moves with the earth-frame (NED) velocity ``w = w_mean + gust`` [m/s]. A vehicle whose
state holds its earth-frame position and velocity (``Vehicle.WIND_STATE``) feels it through
the air-relative velocity: its equations are evaluated at ``v − w`` while the position still
moves with the ground velocity ``v`` (:meth:`tiltbench.vehicles.base.Vehicle.dynamics_in_wind`),
so the aerodynamics (and the quadrotor's linear drag) act on the airspeed without any change to
the equations themselves. The allocator and the controller do not know the wind: their model
evaluates at the measured ground velocity, and INDI's measured acceleration (an IMU's) is the
true one, wind included.

Turbulence is the Dryden model of MIL-HDBK-1797 (also MIL-F-8785C) for low altitude
(below 1000 ft): scale lengths ``L_w = h``, ``L_u = L_v = h / (0.177 + 0.000823 h)^1.2`` (h in
feet), intensities ``σ_w = 0.1 W_20``, ``σ_u = σ_v = σ_w / (0.177 + 0.000823 h)^0.4`` where
``W_20`` is the mean wind speed at 20 ft (light 15 kt, moderate 30 kt, severe 45 kt), and the
shaping filters (``V`` the speed at which the frozen turbulence field is carried past)::

    H_u(s) = σ_u √(2 L_u / (π V)) / (1 + (L_u / V) s)
    H_v(s) = σ_v √(L_v / (π V)) (1 + √3 (L_v / V) s) / (1 + (L_v / V) s)²      (and w alike)

Each filter is written as a continuous state-space system driven by white noise and
discretised exactly for the control period: the discrete process noise is
``Q = P − A_d P A_dᵀ`` with ``P`` the filter's stationary covariance, so every sample has
the model's variance ``σ²`` and its autocorrelation (``exp(−V τ / L_u)`` for the longitudinal
gust) at any ``dt``. The gusts point along the mean wind (u), across it (v) and down (w);
with no mean wind, u points north. For a hovering aircraft ``V`` is the mean wind speed (the
field is carried past by the wind), at least :data:`MIN_SPEED`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import linalg

FT = 0.3048
"""Metres per foot."""

KNOT = 0.514444
"""Metres per second per knot."""

INTENSITY = {"light": 15.0 * KNOT, "moderate": 30.0 * KNOT, "severe": 45.0 * KNOT}
"""``W_20`` of MIL-HDBK-1797's low-altitude turbulence levels [m/s]."""

MIN_SPEED = 1.0
"""Smallest speed [m/s] carrying the turbulence field past the aircraft (hover, calm air)."""


def dryden_scales(altitude: float, w20: float) -> tuple[np.ndarray, np.ndarray]:
    """Scale lengths ``(L_u, L_v, L_w)`` [m] and intensities ``(σ_u, σ_v, σ_w)`` [m/s].

    MIL-HDBK-1797 low altitude; ``altitude`` [m] above ground is taken in [10 ft, 1000 ft].
    """
    h = min(max(altitude / FT, 10.0), 1000.0)
    base = 0.177 + 0.000823 * h
    lw = h * FT
    luv = h / base ** 1.2 * FT
    sw = 0.1 * w20
    suv = sw / base ** 0.4
    return np.array([luv, luv, lw]), np.array([suv, suv, sw])


def _filter(kind: str, length: float, sigma: float, speed: float
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous ``(A, B, C)`` of one Dryden filter, output variance ``sigma²``."""
    tau = length / speed
    if kind == "first":  # σ √(2L/(πV)) / (1 + τ s)
        a = np.array([[-1.0 / tau]])
        b = np.array([[1.0 / tau]])
        c = np.array([[1.0]])
    else:  # σ √(L/(πV)) (1 + √3 τ s) / (1 + τ s)², controllable canonical form
        a = np.array([[0.0, 1.0], [-1.0 / tau ** 2, -2.0 / tau]])
        b = np.array([[0.0], [1.0]])
        c = np.array([[1.0 / tau ** 2, math.sqrt(3.0) / tau]])
    # scale so that unit-intensity white noise gives the output variance sigma²
    p = linalg.solve_continuous_lyapunov(a, -b @ b.T)
    var = float((c @ p @ c.T)[0, 0])
    return a, b * (sigma / math.sqrt(var)), c


@dataclass(frozen=True)
class Wind:
    """A steady wind plus Dryden turbulence (module docstring).

    Attributes:
        mean: Mean wind, earth-frame NED velocity of the air [m/s], ``(3,)``.
        turbulence: ``W_20`` [m/s] (or ``"light"``, ``"moderate"``, ``"severe"``); 0: none.
        altitude: Height above ground for the scale lengths [m].
        speed: Speed carrying the turbulence field past the aircraft [m/s] (None: the mean
            wind speed, at least :data:`MIN_SPEED`).
        seed: Seed of the turbulence generator.
    """

    mean: Any = field(default_factory=lambda: np.zeros(3))
    turbulence: Any = 0.0
    altitude: float = 10.0
    speed: float | None = None
    seed: int = 0

    def __post_init__(self) -> None:
        mean = np.asarray(self.mean, dtype=float)
        if mean.shape != (3,) or not np.all(np.isfinite(mean)):
            raise ValueError(f"mean: expected 3 finite NED components [m/s], got {self.mean!r}")
        object.__setattr__(self, "mean", mean)
        w20 = self.turbulence
        if isinstance(w20, str):
            if w20 not in INTENSITY:
                raise ValueError(f"turbulence: expected a W20 in m/s or one of "
                                 f"{sorted(INTENSITY)}, got {w20!r}")
            w20 = INTENSITY[w20]
        if isinstance(w20, bool) or not isinstance(w20, (int, float)) or \
                not (math.isfinite(w20) and w20 >= 0):
            raise ValueError(f"turbulence: expected a W20 >= 0 [m/s], got {self.turbulence!r}")
        object.__setattr__(self, "turbulence", float(w20))
        if not (isinstance(self.altitude, (int, float)) and self.altitude > 0):
            raise ValueError(f"altitude: expected a height > 0 [m], got {self.altitude!r}")
        if self.speed is not None and not (isinstance(self.speed, (int, float))
                                           and self.speed > 0):
            raise ValueError(f"speed: expected None or a speed > 0 [m/s], got {self.speed!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed: expected an int >= 0, got {self.seed!r}")

    @classmethod
    def parse(cls, spec: Any) -> Wind | None:
        """A :class:`Wind`, its dict (``{"mean": [...], "turbulence": ...}``) or None."""
        if spec is None or isinstance(spec, Wind):
            return spec
        if isinstance(spec, dict):
            unknown = set(spec) - {"mean", "turbulence", "altitude", "speed", "seed"}
            if unknown:
                raise ValueError(f"wind: unknown keys {sorted(unknown)}")
            return cls(**spec)
        raise ValueError(f"wind: expected a Wind, its dict or None, got {spec!r}")

    @property
    def carry_speed(self) -> float:
        """The speed ``V`` of the Dryden filters [m/s]."""
        if self.speed is not None:
            return float(self.speed)
        return max(float(np.linalg.norm(self.mean)), MIN_SPEED)

    def axes(self) -> np.ndarray:
        """Rows: the gust directions u (along the mean wind), v (across), w (down), NED."""
        horiz = self.mean[:2]
        n = float(np.linalg.norm(horiz))
        along = np.array([1.0, 0.0]) if n < 1e-9 else horiz / n
        return np.array([[along[0], along[1], 0.0], [-along[1], along[0], 0.0],
                         [0.0, 0.0, 1.0]])

    def describe(self) -> dict[str, Any]:
        """JSON-ready description."""
        lengths, sigmas = dryden_scales(self.altitude, self.turbulence)
        return {"mean_ned_m_s": self.mean.tolist(), "w20_m_s": self.turbulence,
                "altitude_m": float(self.altitude), "carry_speed_m_s": self.carry_speed,
                "scale_lengths_m": lengths.tolist(), "sigma_m_s": sigmas.tolist(),
                "seed": self.seed}


class WindField:
    """The air velocity each of ``batch`` aircraft meets, period by period.

    Args:
        wind: The wind.
        dt: Control period [s] (the gusts are held over it).
        batch: Number of independent instances (each its own turbulence).

    Attributes:
        velocity: The air's NED velocity now, ``(batch, 3)`` [m/s].
    """

    def __init__(self, wind: Wind, dt: float, batch: int = 1) -> None:
        self.wind, self.dt, self.batch = wind, float(dt), int(batch)
        self._rng = np.random.default_rng([wind.seed, 11])
        self._axes = wind.axes()
        lengths, sigmas = dryden_scales(wind.altitude, wind.turbulence)
        speed = wind.carry_speed
        blocks = [_filter("first", lengths[0], sigmas[0], speed),
                  _filter("second", lengths[1], sigmas[1], speed),
                  _filter("second", lengths[2], sigmas[2], speed)]
        n = sum(a.shape[0] for a, _, _ in blocks)
        a_c, b_c, c_c = np.zeros((n, n)), np.zeros((n, 3)), np.zeros((3, n))
        k = 0
        for i, (a, b, c) in enumerate(blocks):
            m = a.shape[0]
            a_c[k:k + m, k:k + m], b_c[k:k + m, i], c_c[i, k:k + m] = a, b[:, 0], c[0]
            k += m
        self._turbulent = wind.turbulence > 0
        self._ad = linalg.expm(a_c * self.dt)
        self._p = linalg.solve_continuous_lyapunov(a_c, -b_c @ b_c.T)  # stationary covariance
        q = self._p - self._ad @ self._p @ self._ad.T
        self._q_chol = linalg.cholesky(0.5 * (q + q.T) + 1e-15 * np.eye(n), lower=True)
        self._p_chol = linalg.cholesky(self._p + 1e-15 * np.eye(n), lower=True)
        self._c = c_c
        self._state = np.zeros((self.batch, n))
        self.velocity = np.tile(wind.mean, (self.batch, 1))
        for i in range(self.batch):
            self.reset_instance(i)

    def reset_instance(self, i: int) -> None:
        """Start instance ``i``'s turbulence afresh, drawn from its stationary distribution."""
        if self._turbulent:
            self._state[i] = self._p_chol @ self._rng.standard_normal(self._state.shape[1])
        self.velocity[i] = self._velocity(self._state[i])

    def _velocity(self, state: np.ndarray) -> np.ndarray:
        return self.wind.mean + (self._c @ state.T).T @ self._axes

    def advance(self) -> np.ndarray:
        """Move every instance's turbulence on by one period; returns :attr:`velocity`."""
        if self._turbulent:
            noise = self._rng.standard_normal(self._state.shape)
            self._state = self._state @ self._ad.T + noise @ self._q_chol.T
            self.velocity = self._velocity(self._state)
        return self.velocity

    def gusts(self, steps: int, instance: int = 0) -> np.ndarray:
        """The next ``steps`` gust samples of one instance in (u, v, w) axes, ``(steps, 3)``.

        Moves every instance on (:meth:`advance`); a statistics helper (tests, documentation).
        """
        out = np.empty((steps, 3))
        for k in range(steps):
            out[k] = (self.advance()[instance] - self.wind.mean) @ self._axes.T
        return out
