"""PID attitude control of the PVTOL bench on its virtual moments (seed 000 §3, Tables 3–4).

The seed designs its PIDs on the decoupled double-integrator model of eq. 21 with the inertias
folded in: the PID output is an angular-acceleration command and the virtual moments are
``M_des = I_yy · u_θ``, ``N_des = I_zz · u_ψ``. That convention is explicit here
(``inertia_scaled=True``). On that design model the Table 3 gains give (derivative on the
filtered error, as Simulink's PID block): pitch 29.9 % overshoot and 5.4 s settling (Table 2:
< 35 %, < 11 s) and yaw 38.8 % and 8.3 s — the yaw gains do not meet the seed's own < 25 % yaw
overshoot specification (characteristic polynomial s³ + s² + 1.5 s + 0.1). Read with the
physical inertias instead, both loops would settle in about 0.03 s, far from the seed's figures.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from tiltbench.vehicles.base import Vehicle

SIMULATION_GAINS = {"pitch": (2.0, 0.1, 1.5), "yaw": (1.5, 0.1, 1.0)}
"""(P, I, D) of seed 000 Table 3 (simulation)."""

EXPERIMENT_GAINS = {"pitch": (1.5, 1.0, 0.5), "yaw": (1.5, 0.5, 1.0)}
"""(P, I, D) of seed 000 Table 4 (experiment)."""


@dataclass
class PID:
    """Batched discrete parallel PID, as Simulink's PID block (the seed's implementation).

    ``u = kp e + ki ∫e dt + kd · D[e]`` where ``D[e]`` is the derivative of the error through a
    first-order filter of bandwidth ``n_filter`` (Simulink's default N = 100 rad/s), or, with
    ``derivative="measurement"``, ``−kd ω`` from the measured rate (no kick at reference steps).
    Forward-Euler integral and filter.

    Attributes:
        kp: Proportional gain.
        ki: Integral gain [1/s].
        kd: Derivative gain [s].
        dt: Sample time [s].
        derivative: ``"error"`` (default) or ``"measurement"``.
        n_filter: Derivative filter bandwidth [rad/s] (``"error"`` form only).
    """

    kp: float
    ki: float
    kd: float
    dt: float
    derivative: str = "error"
    n_filter: float = 100.0

    def __post_init__(self) -> None:
        if not self.dt > 0:
            raise ValueError("dt: must be positive")
        if self.derivative not in ("error", "measurement"):
            raise ValueError(f"derivative: expected 'error' or 'measurement', got "
                             f"{self.derivative!r}")
        if not 0 < self.n_filter * self.dt < 2:
            raise ValueError("n_filter: n_filter * dt must lie in (0, 2) for a stable filter")
        self.reset()

    def reset(self, batch: int = 1) -> None:
        """Zero the integrator and the derivative filter for ``batch`` loops."""
        self.integral = np.zeros(batch)
        self.filtered: np.ndarray | None = None

    def __call__(self, error: np.ndarray, rate: np.ndarray) -> np.ndarray:
        """Output for the error and the measured rate (shapes ``(batch,)``)."""
        self.integral = self.integral + error * self.dt
        if self.derivative == "measurement":
            d_term = -self.kd * rate
        else:
            if self.filtered is None:
                self.filtered = np.array(error, dtype=float)  # start at rest
            d_term = self.kd * self.n_filter * (error - self.filtered)
            self.filtered = self.filtered + self.dt * self.n_filter * (error - self.filtered)
        return self.kp * error + self.ki * self.integral + d_term


class PVTOLAttitudeController:
    """Pitch and yaw PIDs producing the virtual moments ``[M_des, N_des]`` (seed 000 Fig. 8).

    Args:
        vehicle: PVTOL model (its inertias scale the PID outputs).
        gains: ``"simulation"`` (Table 3), ``"experiment"`` (Table 4) or a dict like
            :data:`SIMULATION_GAINS`.
        dt: Control period [s] (default the vehicle's 5 ms).
        inertia_scaled: Multiply the PID outputs by ``I_yy``, ``I_zz`` (the seed's convention).
        derivative: PID derivative form, see :class:`PID`.
    """

    def __init__(self, vehicle: Vehicle, gains: str | dict = "simulation", dt: float | None = None,
                 inertia_scaled: bool = True, derivative: str = "error") -> None:
        if isinstance(gains, str):
            if gains not in ("simulation", "experiment"):
                raise ValueError(f"gains: expected 'simulation' or 'experiment', got {gains!r}")
            gains = SIMULATION_GAINS if gains == "simulation" else EXPERIMENT_GAINS
        self.dt = vehicle.control_dt if dt is None else float(dt)
        self.pitch = PID(*gains["pitch"], self.dt, derivative=derivative)
        self.yaw = PID(*gains["yaw"], self.dt, derivative=derivative)
        p = vehicle.params
        self.scale = np.array([p.I_yy, p.I_zz]) if inertia_scaled else np.ones(2)
        self.reset()

    def reset(self, batch: int = 1) -> None:
        """Zero the integrators."""
        self.pitch.reset(batch)
        self.yaw.reset(batch)

    def __call__(self, x: np.ndarray, reference: np.ndarray) -> np.ndarray:
        """Virtual moments for states ``x`` ``(batch, 4)`` and references ``(batch, 2)``."""
        u_t = self.pitch(reference[:, 0] - x[:, 0], x[:, 2])
        u_p = self.yaw(reference[:, 1] - x[:, 1], x[:, 3])
        return np.column_stack([u_t, u_p]) * self.scale


class ChannelPID:
    """Decoupled PIDs, one per pseudo-control element, scaled to physical units.

    Loop ``k`` drives pseudo-control element ``out`` from the error of reference channel
    ``ref`` on state ``state``: ``v[out] = v0[out] + scale (k_p e + k_i ∫e dt − k_d x[rate])``
    with rate damping on the measured rate (no kick at reference steps). ``scale`` is a number
    or a parameter name of the vehicle, optionally negated (``"-mass"``: more thrust when the
    down-pointing altitude error is negative). ``wrap`` takes the error the short way round
    (yaw). ``v0`` is the trim's pseudo-control with ``about_trim`` (a thrust channel), else 0.

    Args:
        vehicle: The vehicle (parameters for the scales, trim for ``about_trim``).
        loops: One mapping per loop with ``out``, ``ref``, ``state``, ``rate``, ``scale``,
            ``k_p`` [1/s²], ``k_i`` [1/s³], ``k_d`` [1/s] and optionally ``wrap``.
        dt: Control period [s] (default the vehicle's).
        about_trim: Add the trim's pseudo-control.
    """

    KEYS = frozenset({"out", "ref", "state", "rate", "scale", "k_p", "k_i", "k_d", "wrap"})

    def __init__(self, vehicle: Any, loops: Sequence[Mapping[str, Any]], dt: float | None = None,
                 about_trim: bool = False) -> None:
        if not loops:
            raise ValueError("loops: at least one loop is needed")
        for k, loop in enumerate(loops):
            unknown = set(loop) - self.KEYS
            missing = self.KEYS - {"wrap"} - set(loop)
            if unknown or missing:
                raise ValueError(f"loops[{k}]: unknown keys {sorted(unknown)}, missing "
                                 f"{sorted(missing)}")
        self.dt = vehicle.control_dt if dt is None else float(dt)
        if not self.dt > 0:
            raise ValueError("dt: must be positive")
        self.n_v = vehicle.n_v

        def col(key: str, kind: type = float) -> np.ndarray:
            return np.array([kind(loop[key]) for loop in loops])

        self.out, self.ref = col("out", int), col("ref", int)
        self.state, self.rate = col("state", int), col("rate", int)
        self.k_p, self.k_i, self.k_d = col("k_p"), col("k_i"), col("k_d")
        self.wrap = np.array([bool(loop.get("wrap", False)) for loop in loops])
        self.scale = np.array([_scale(vehicle, loop["scale"]) for loop in loops])
        self.v0 = np.zeros(self.n_v)
        if about_trim:
            self.v0 = np.asarray(vehicle.pseudo_control(*vehicle.trim()), dtype=float)
        self.reset()

    def reset(self, batch: int = 1) -> None:
        """Zero the integrators."""
        self.integral = np.zeros((batch, len(self.out)))

    def __call__(self, x: np.ndarray, reference: np.ndarray) -> np.ndarray:
        """Pseudo-controls ``(batch, n_v)`` for states ``(batch, n_x)`` and references."""
        err = reference[:, self.ref] - x[:, self.state]
        if self.wrap.any():
            err[:, self.wrap] = (err[:, self.wrap] + np.pi) % (2 * np.pi) - np.pi
        self.integral = self.integral + err * self.dt
        loop = self.scale * (self.k_p * err + self.k_i * self.integral - self.k_d *
                             x[:, self.rate])
        v = np.tile(self.v0, (x.shape[0], 1))
        v[:, self.out] += loop
        return v


def _scale(vehicle: Any, spec: Any) -> float:
    """A loop's output scale: a number, or a (possibly ``-``-prefixed) parameter name."""
    if isinstance(spec, str):
        sign, name = (-1.0, spec[1:]) if spec.startswith("-") else (1.0, spec)
        if not hasattr(vehicle.params, name):
            raise ValueError(f"scale: the {vehicle.name} has no parameter {name!r}")
        return sign * float(getattr(vehicle.params, name))
    return float(spec)
