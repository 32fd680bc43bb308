"""The allocation problem: validated inputs, effective bounds, weights and normalisation.

One :class:`Problem` is one sample: demand, state, current actuators, the bounds that apply
(position limits ∩ rate limits over ``dt``, seed 002 eq. 5; failed actuators held), health,
and the INDI target ``v_n = v − ẏ0 + f(x0, u0)`` (seed 001 eqs. 6–9). Allocators only read it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from tiltbench.vehicles.base import Vehicle


@numba.njit(cache=True)
def _all_finite(a: np.ndarray) -> bool:  # pragma: no cover
    """Whether a 1-D float array holds no NaN or infinity (no temporary, unlike numpy's)."""
    for i in range(a.shape[0]):
        if not np.isfinite(a[i]):
            return False
    return True


def as_floats(name: str, value: Any) -> np.ndarray:
    """``value`` as a float array; strings, complex numbers and other objects are refused.

    Raises:
        ValueError: naming ``name`` when the value is not real numbers.
    """
    if isinstance(value, np.ndarray) and value.dtype.kind in "fiu":
        # C order: the compiled kernels hand these buffers to C by their address
        return value.astype(np.float64, order="C", copy=False)
    if isinstance(value, (str, bytes)):
        raise ValueError(f"{name}: expected numbers, got the string {value!r}")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: cannot convert to a float array ({exc})") from None
    if arr.dtype.kind == "b":
        raise ValueError(f"{name}: expected numbers, got booleans")
    if arr.dtype.kind not in "fiu":
        kind = {"c": "complex numbers", "U": "strings", "S": "strings"}.get(arr.dtype.kind,
                                                                         "objects")
        raise ValueError(f"{name}: expected real numbers, got {kind}")
    return arr.astype(np.float64, order="C", copy=False)


def as_number(name: str, value: Any, *, integer: bool = False, low: float | None = None,
              high: float | None = None, strict: bool = False) -> float:
    """A validated real scalar option (an ``int`` when ``integer``).

    Args:
        name: Option name used in the error message.
        value: The value.
        integer: Require a whole number.
        low: Lower limit (inclusive unless ``strict``).
        high: Upper limit (inclusive unless ``strict``).
        strict: Exclude the limits themselves.

    Raises:
        ValueError: naming ``name`` for a non-number, NaN, infinity, a fraction where an
            integer is needed, or a value out of range.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(
            value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name}: expected a {'whole ' if integer else ''}number, "
                         f"got {value!r}")
    v = float(value)
    if not np.isfinite(v):
        raise ValueError(f"{name}: must be finite, got {value!r}")
    if integer and v != int(v):
        raise ValueError(f"{name}: expected a whole number, got {value!r}")
    if low is not None and (v < low or (strict and v == low)):
        raise ValueError(f"{name}: must be {'>' if strict else '>='} {low:g}, got {value!r}")
    if high is not None and (v > high or (strict and v == high)):
        raise ValueError(f"{name}: must be {'<' if strict else '<='} {high:g}, got {value!r}")
    return int(v) if integer else v


def as_vector(name: str, value: Any, n: int, *, allow_inf: bool = False) -> np.ndarray:
    """A float vector of length ``n`` (a scalar broadcasts), validated.

    Raises:
        ValueError: naming ``name`` for a wrong shape or a NaN (or an infinity when not allowed).
    """
    arr = as_floats(name, value)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {arr.shape}")
    if np.any(np.isnan(arr)) or (not allow_inf and not np.all(np.isfinite(arr))):
        raise ValueError(f"{name}: contains NaN or infinite values")
    return arr


def as_weight(name: str, value: Any, n: int) -> np.ndarray:
    """Diagonal of a weighting matrix: a scalar, a length-``n`` vector or a diagonal matrix.

    Raises:
        ValueError: for a wrong shape, a non-diagonal matrix, NaN or a negative weight.
    """
    arr = as_floats(name, value)
    if arr.ndim == 2:
        if arr.shape != (n, n):
            raise ValueError(f"{name}: expected ({n}, {n}) or ({n},), got {arr.shape}")
        if np.any(arr - np.diag(np.diag(arr))):
            raise ValueError(f"{name}: only diagonal weighting matrices are supported")
        arr = np.diag(arr)
    w = as_vector(name, arr, n)
    if np.any(w < 0):
        raise ValueError(f"{name}: weights must be non-negative")
    return w


def check_bounds(lower: np.ndarray, upper: np.ndarray, lo_name: str = "lower",
                 hi_name: str = "upper") -> None:
    """Raise ``ValueError`` naming the arguments when ``lower > upper`` anywhere."""
    bad = np.flatnonzero(lower > upper)
    if bad.size:
        raise ValueError(f"{lo_name}, {hi_name}: {lo_name} exceeds {hi_name} at index "
                         f"{bad.tolist()}")


def call_bounds(lower: Any, upper: Any, default_lower: np.ndarray,
                default_upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position bounds given for one call (or an allocator), each defaulting to its own.

    Raises:
        ValueError: naming ``lower`` or ``upper`` for a wrong shape, a NaN, or
            ``lower > upper`` (infinities are allowed).
    """
    n = default_lower.shape[0]
    lo = default_lower if lower is None else as_vector("lower", lower, n, allow_inf=True)
    hi = default_upper if upper is None else as_vector("upper", upper, n, allow_inf=True)
    check_bounds(lo, hi)
    return lo, hi


@dataclass(frozen=True)
class Problem:
    """One allocation sample.

    Attributes:
        v: Demanded pseudo-control as given, shape ``(n_v,)``.
        target: Pseudo-control the nonlinear model must produce, ``v − ẏ0 + f(x0, u0)``.
        x: State, shape ``(n_x,)``.
        u0: Current actuators, shape ``(n_u,)`` (inside ``[lower, upper]``).
        f0: ``f(x0, u0)``, shape ``(n_v,)``.
        lower: Effective lower bounds, shape ``(n_u,)``.
        upper: Effective upper bounds, shape ``(n_u,)``.
        health: Actuator health in [0, 1], shape ``(n_u,)``.
        dt: Control step [s] or None.
        jac0: Effectiveness ``∂f/∂u`` at ``(x, u0)``, ``(n_v, n_u)``, when the builder had it
            (single samples); allocators read it through ``Allocator._jacobian``.
    """

    v: np.ndarray
    target: np.ndarray
    x: np.ndarray
    u0: np.ndarray
    f0: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    health: np.ndarray
    dt: float | None
    jac0: np.ndarray | None = None

    @property
    def free(self) -> np.ndarray:
        """Mask of actuators the allocator may move."""
        return self.upper > self.lower


def effective_bounds(lower: np.ndarray, upper: np.ndarray, u0: np.ndarray,
                     rate_limit: np.ndarray, dt: float | None,
                     health: np.ndarray, base: np.ndarray | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Position bounds intersected with rate bounds (seed 002 eq. 5) and failed actuators.

    The rate box is ``base ± rate_limit · dt`` with ``base`` the previous command (default
    ``u0``), so that consecutive commands never move faster than the rate limit. A failed
    actuator (health 0) is held at its current value. When the rate box misses the position
    box, the nearest position bound is used. One sample, all arrays ``(n_u,)``.
    """
    return _bounds_kernel(lower, upper, u0, u0 if base is None else base, rate_limit,
                          -1.0 if dt is None else float(dt), health)


@numba.njit(cache=True)
def _bounds_kernel(lower, upper, u0, base, rate, dt, health):  # pragma: no cover
    """:func:`effective_bounds`, compiled (``dt <= 0``: no rate box)."""
    n = lower.shape[0]
    lo = np.empty(n)
    hi = np.empty(n)
    for j in range(n):
        a, b = lower[j], upper[j]
        if dt > 0:
            step = rate[j] * dt
            a = min(max(max(a, base[j] - step), lower[j]), upper[j])
            b = min(max(min(b, base[j] + step), lower[j]), upper[j])
        if health[j] <= 0.0:
            held = min(max(u0[j], a), b)
            a = held
            b = held
        lo[j] = a
        hi[j] = b
    return lo, hi


def _control_step(dt: Any) -> float:
    """A validated control step [s]: a positive finite real number (not a string or a bool)."""
    if isinstance(dt, (bool, np.bool_)) or not isinstance(dt, (int, float, np.integer,
                                                             np.floating)):
        raise ValueError(f"dt: must be a positive finite control step in seconds, got {dt!r}")
    step = float(dt)
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"dt: must be a positive finite control step in seconds, got {dt!r}")
    return step


def _one(name: str, value: Any, n: int, default: np.ndarray) -> np.ndarray:
    """One sample's vector: the default when None; shape and finiteness checked."""
    if value is None:
        return default
    arr = as_floats(name, value)
    if arr.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {arr.shape}")
    if not _all_finite(arr):
        raise ValueError(f"{name}: contains NaN or infinite values")
    return arr


def build_problem(vehicle: Vehicle, v: np.ndarray, u0: Any, x: Any, dt: Any, health: Any,
                  ydot0: Any, lower: np.ndarray, upper: np.ndarray, held: np.ndarray,
                  trim: tuple[np.ndarray, np.ndarray], rate: np.ndarray,
                  model: Any, u_prev: Any = None) -> Problem:
    """:func:`build_problems` for one sample (``v`` of shape ``(n_v,)``), with less overhead.

    Same checks and the same :class:`Problem`, with ``jac0`` filled; ``model(x, u) -> (v,
    B)`` is the compiled pseudo-control and effectiveness.
    """
    n_v, n_u = vehicle.n_v, vehicle.n_u
    if not _all_finite(v):
        raise ValueError("v: contains NaN or infinite values")
    xb = _one("x", x, vehicle.n_x, trim[0])
    ub = _one("u0", u0, n_u, trim[1])
    ones = _ONES.get(n_u)
    if ones is None:
        ones = _ONES.setdefault(n_u, np.ones(n_u))
    hb = _one("health", health, n_u, ones)
    if health is not None and (hb.min() < 0 or hb.max() > 1):
        raise ValueError("health: values must lie in [0, 1]")
    if dt is not None:
        dt = _control_step(dt)
    ub = np.minimum(np.maximum(ub, lower), upper)
    f0, jac0 = model(xb, ub)
    target = v if ydot0 is None else v - _one("ydot0", ydot0, n_v, f0) + f0
    base = ub if u_prev is None else _one("u_prev", u_prev, n_u, ub)
    if dt is None and health is None:
        lo, hi = lower, upper
    else:
        lo, hi = effective_bounds(lower, upper, ub, rate, dt, hb, base)
    if held.any():
        lo = np.where(held, ub, lo)
        hi = np.where(held, ub, hi)
    return Problem(v=v, target=target, x=xb, u0=ub, f0=f0, lower=lo, upper=hi, health=hb,
                   dt=dt, jac0=jac0)


_ONES: dict[int, np.ndarray] = {}


def sample_rows(vehicle: Vehicle, v: Any, u0: Any, x: Any, health: Any, ydot0: Any,
                u_prev: Any, trim: tuple[np.ndarray, np.ndarray] | None = None,
                finite: bool = False) -> tuple[bool, tuple[np.ndarray, ...]]:
    """The arguments of ``allocate`` as one C-contiguous float64 row per sample.

    Returns:
        Whether ``v`` was batched, and ``(v, x, u0, health, ydot0, u_prev)`` of shape
        ``(batch, n)`` each: a vector given once is repeated over the batch; ``x`` and
        ``u0`` default to ``trim`` (default the vehicle's), ``health`` to ones, ``ydot0`` to
        ``v`` and ``u_prev`` to ``u0`` (the compiled kernels ignore those two unless given).

    Raises:
        ValueError: naming the argument for a wrong shape, an empty batch or values that
            are not real numbers; with ``finite`` also for NaN or infinite values (else the
            compiled kernels check those).
    """
    n_v, n_u, n_x = vehicle.n_v, vehicle.n_u, vehicle.n_x
    va = as_floats("v", v)
    if va.ndim not in (1, 2) or va.shape[-1] != n_v:
        raise ValueError(f"v: expected shape ({n_v},) or (batch, {n_v}), got {va.shape}")
    if va.shape[0] == 0:
        raise ValueError(f"v: an empty batch (shape {va.shape}); pass at least one demand")
    if finite and not np.all(np.isfinite(va)):
        raise ValueError("v: contains NaN or infinite values")
    batched = va.ndim == 2
    vb = np.ascontiguousarray(va.reshape(-1, n_v), dtype=np.float64)
    nb = vb.shape[0]

    def per_sample(name: str, value: Any, n: int, default: np.ndarray) -> np.ndarray:
        if value is None:
            return np.ascontiguousarray(np.broadcast_to(default, (nb, n)), dtype=np.float64)
        arr = as_floats(name, value)
        if arr.shape == (n,):
            arr = np.broadcast_to(arr, (nb, n))
        if arr.shape != (nb, n):
            raise ValueError(f"{name}: expected shape ({n},) or ({nb}, {n}), got {arr.shape}")
        if finite and not np.all(np.isfinite(arr)):
            raise ValueError(f"{name}: contains NaN or infinite values")
        return np.ascontiguousarray(arr, dtype=np.float64)

    x_trim, u_trim = vehicle.trim() if trim is None else trim
    xb = per_sample("x", x, n_x, x_trim)
    ub = per_sample("u0", u0, n_u, u_trim)
    hb = per_sample("health", health, n_u, np.ones(n_u))
    yb = vb if ydot0 is None else per_sample("ydot0", ydot0, n_v, vb[0])
    pb = ub if u_prev is None else per_sample("u_prev", u_prev, n_u, u_trim)
    return batched, (vb, xb, ub, hb, yb, pb)


def build_problems(vehicle: Vehicle, v: Any, u0: Any, x: Any, dt: Any, health: Any,
                   ydot0: Any, lower: np.ndarray, upper: np.ndarray,
                   held: np.ndarray | None = None,
                   trim: tuple[np.ndarray, np.ndarray] | None = None,
                   rate: np.ndarray | None = None,
                   evaluate: Any = None, u_prev: Any = None) -> tuple[list[Problem], bool]:
    """Validate the arguments of ``allocate`` and build one :class:`Problem` per sample.

    Actuators in ``held`` are pinned at ``u0`` like failed ones (but keep their effect).
    ``trim`` (default ``x``, ``u0``), ``rate`` (rate limits) and ``evaluate`` (batched
    pseudo-control) may be passed in by a caller that has them cached.

    Returns:
        The problems and whether the demand was batched.

    Raises:
        ValueError: naming the argument for NaN, wrong shapes, bad ``dt`` or ``health``.
    """
    batched, (vb, xb, ub, hb, yb, pb) = sample_rows(vehicle, v, u0, x, health, ydot0, u_prev,
                                                    trim, finite=True)
    nb = vb.shape[0]
    if np.any(hb < 0) or np.any(hb > 1):
        raise ValueError("health: values must lie in [0, 1]")
    if dt is not None:
        dt = _control_step(dt)
    ub = np.clip(ub, lower, upper)
    pb = None if u_prev is None else pb
    f0 = (vehicle.pseudo_control if evaluate is None else evaluate)(xb, ub)
    target = vb if ydot0 is None else vb - yb + f0
    rate = vehicle.rate_limit if rate is None else rate
    problems = []
    for i in range(nb):
        lo, hi = effective_bounds(lower, upper, ub[i], rate, dt, hb[i],
                                  None if pb is None else pb[i])
        if held is not None and np.any(held):
            lo = np.where(held, ub[i], lo)
            hi = np.where(held, ub[i], hi)
        problems.append(Problem(v=vb[i], target=target[i], x=xb[i], u0=ub[i], f0=f0[i],
                                lower=lo, upper=hi, health=hb[i], dt=dt))
    return problems, batched
