"""Metrics: pure functions of a :class:`~tiltbench.control.closed_loop.TrajectoryLog`.

The quantities the benchmark compares allocators and policies on:

* tracking MSE on the commanded channels and cross-coupling MSE on the others (seed 000
  Table 5), angles in deg², positions in m², and their percentage change between two runs;
* allocation residual through the nonlinear model (allocated − demanded pseudo-control): RMS,
  max and the angle between the demanded and achieved vectors;
* actuator use: fraction of time at a bound, tilt-command variation per second and the share
  of the tilt commands' power above a cut-off frequency (the oscillation of seed 001 §4.5);
* energy from a power model (seed 002 eqs. 18–35), total and per flight phase;
* solve time per call (median, p99);
* success: the run stayed in the envelope and its tracking error stayed under a bound.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from tiltbench.control.closed_loop import TrajectoryLog

ANGLE_CHANNELS = frozenset({"phi", "theta", "psi", "A_rl"})
"""Reference channels measured in radians (reported in degrees)."""


def _errors(log: TrajectoryLog) -> np.ndarray:
    """Measured − reference per channel, ``(N, n_channels)``, angles in degrees."""
    idx = list(log.meta["state_index"])
    err = log.x[:, idx] - log.reference
    scale = np.array([np.degrees(1.0) if c in ANGLE_CHANNELS else 1.0 for c in log.channels])
    return err * scale


def tracking_mse(log: TrajectoryLog) -> dict[str, float]:
    """MSE of the error on each commanded channel (deg² for angles, m² for positions)."""
    err = _errors(log)
    return {c: float(np.mean(err[:, i] ** 2)) for i, c in enumerate(log.channels)
            if log.commanded[i]}


def cross_coupling_mse(log: TrajectoryLog) -> dict[str, float]:
    """MSE of the error on each channel the scenario does not command (seed 000 Table 5)."""
    err = _errors(log)
    return {c: float(np.mean(err[:, i] ** 2)) for i, c in enumerate(log.channels)
            if not log.commanded[i]}


def percent_change(reference: float, value: float) -> float:
    """``100 (value − reference) / reference`` (negative: a reduction).

    Raises:
        ValueError: for a zero reference.
    """
    if reference == 0:
        raise ValueError("reference: a percentage change needs a non-zero reference")
    return 100.0 * (value - reference) / reference


def vector_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle between the rows of ``a`` and ``b`` [rad], accurate near 0 and π.

    Kahan's ``2·atan2(|â − b̂|, |â + b̂|)`` of the unit vectors: ``arccos`` of the cosine
    loses half the digits near 0 (an angle of 1e-8 rad reads as 0 or 1.5e-8 by rounding).

    Args:
        a: Vectors, shape ``(n, d)``, none zero.
        b: Vectors, shape ``(n, d)``, none zero.

    Returns:
        Angles, shape ``(n,)``, in ``[0, π]``.
    """
    ua = a / np.linalg.norm(a, axis=1, keepdims=True)
    ub = b / np.linalg.norm(b, axis=1, keepdims=True)
    return 2.0 * np.arctan2(np.linalg.norm(ua - ub, axis=1), np.linalg.norm(ua + ub, axis=1))


def residual_stats(log: TrajectoryLog) -> dict[str, float]:
    """Allocation residual ``v_allocated − v_demand``: RMS, max and direction error.

    Returns the RMS and max of the residual's norm and the mean angle between the demanded and
    allocated pseudo-control vectors [deg] (samples with a zero demand or zero answer are left
    out of the angle).
    """
    res = log.v_allocated - log.v_demand
    norm = np.linalg.norm(res, axis=1)
    d = np.linalg.norm(log.v_demand, axis=1)
    a = np.linalg.norm(log.v_allocated, axis=1)
    ok = (d > 1e-12) & (a > 1e-12)
    angle = float(np.degrees(np.mean(vector_angle(log.v_demand[ok], log.v_allocated[ok])))) \
        if ok.any() else 0.0
    return {"residual_rms": float(np.sqrt(np.mean(norm**2))), "residual_max": float(norm.max()),
            "residual_angle_deg": angle}


def saturation_fraction(log: TrajectoryLog, lower: np.ndarray, upper: np.ndarray,
                        tol: float = 1e-9) -> float:
    """Fraction of samples with at least one actuator command at a bound.

    Args:
        log: Trajectory log.
        lower: Actuator lower bounds, ``(n_u,)``.
        upper: Actuator upper bounds, ``(n_u,)``.
        tol: Tolerance, as a fraction of each actuator's travel.
    """
    span = np.maximum(upper - lower, 1e-12) * tol
    at = (log.u_command <= lower + span) | (log.u_command >= upper - span)
    return float(np.mean(at.any(axis=1)))


def tilt_variation(log: TrajectoryLog, indices: list[int] | np.ndarray) -> float:
    """Total variation of the tilt commands per second [rad/s] (seed 001 §4.5).

    Args:
        log: Trajectory log.
        indices: Actuator indices of the tilts.
    """
    cmd = log.u_command[:, list(indices)]
    duration = len(log.t) * log.meta["dt"]
    return float(np.abs(np.diff(cmd, axis=0)).sum() / duration)


def high_frequency_share(signal: np.ndarray, dt: float, cutoff_hz: float) -> float:
    """Share of a signal's power above ``cutoff_hz`` (mean removed; per column, summed).

    Args:
        signal: Samples, ``(N,)`` or ``(N, k)``.
        dt: Sample time [s].
        cutoff_hz: Cut-off frequency [Hz].
    """
    x = np.asarray(signal, dtype=float)
    x = x.reshape(len(x), -1)
    x = x - x.mean(axis=0)
    power = np.abs(np.fft.rfft(x, axis=0)) ** 2
    freq = np.fft.rfftfreq(len(x), dt)
    total = power[1:].sum()
    if total == 0:
        return 0.0
    return float(power[freq > cutoff_hz].sum() / total)


def energy(log: TrajectoryLog, power: Callable[[np.ndarray, np.ndarray], np.ndarray],
           phase: Callable[[np.ndarray], str] | None = None) -> dict[str, float]:
    """Energy [J] of the actuator trajectory through a power model, total and per phase.

    Args:
        log: Trajectory log.
        power: ``power(x (N, n_x), u (N, n_u)) -> (N, …)`` electrical power [W] (summed over
            its last axis), e.g. ``Tiltrotor.power``.
        phase: ``phase(x) -> name`` to split the total by flight phase.

    Returns:
        ``{"total": J, phase name: J, …}`` (rectangle rule at the control period).
    """
    p = np.asarray(power(log.x, log.u), dtype=float)
    p = p.reshape(len(log.t), -1).sum(axis=1)
    dt = log.meta["dt"]
    out = {"total": float(p.sum() * dt)}
    if phase is not None:
        names = [phase(x) for x in log.x]
        for name in dict.fromkeys(names):
            mask = np.array([n == name for n in names])
            out[name] = float(p[mask].sum() * dt)
    return out


def solve_time_stats(log: TrajectoryLog) -> dict[str, float]:
    """Median and 99th percentile of the allocator's solve time per call [µs]."""
    t = np.asarray(log.solve_time, dtype=float) * 1e6
    return {"solve_time_us_median": float(np.median(t)),
            "solve_time_us_p99": float(np.percentile(t, 99))}


def failure_reason(log: TrajectoryLog, max_tracking_rms: dict[str, float]) -> str | None:
    """Why :func:`success` is False (None when it is True).

    ``"left the envelope at t = … s"``, or every channel whose RMS error passed its bound,
    with both numbers (deg or m).
    """
    if log.terminated:
        return f"left the envelope at t = {float(log.t[-1]):.2f} s"
    err = _errors(log)
    over = []
    for name, bound in max_tracking_rms.items():
        rms = float(np.sqrt(np.mean(err[:, log.channels.index(name)] ** 2)))
        if rms > bound:
            over.append(f"{name} RMS {rms:.3g} > {bound:g}")
    return ("tracking: " + ", ".join(over)) if over else None


def success(log: TrajectoryLog, max_tracking_rms: dict[str, float]) -> bool:
    """True when the run stayed in the envelope and tracked well enough.

    Each listed channel's RMS error must stay below its bound (deg or m).

    Args:
        log: Trajectory log.
        max_tracking_rms: Bound on the RMS error per channel name.
    """
    if log.terminated:
        return False
    err = _errors(log)
    for name, bound in max_tracking_rms.items():
        i = log.channels.index(name)
        if np.sqrt(np.mean(err[:, i] ** 2)) > bound:
            return False
    return True
