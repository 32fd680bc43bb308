"""Weighted least-squares allocation by the active-set method (seed 001 eq. 8, eq. 21).

``solve_wls`` is the bare solver for a given matrix; the ``wls`` and ``wls_local`` allocators
linearise the vehicle at ``(x0, u0)`` and call it in the normalised coordinates of eq. 25.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from tiltbench.allocators.activeset import (
    MAX_ITERATIONS,
    active_set_lsq,
    initial_working_set,
)
from tiltbench.allocators.base import WeightedAllocator, register
from tiltbench.allocators.problem import Problem, as_vector, as_weight, check_bounds


def _stack(B: np.ndarray, v: np.ndarray, W_v: np.ndarray, W_u: np.ndarray, u_d: np.ndarray,
           gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """``A = [√γ W_v B; W_u]``, ``b = [√γ W_v v; W_u u_d]`` (seed 001 eq. 8)."""
    g = np.sqrt(gamma) * W_v
    a = np.vstack([g[:, None] * B, np.diag(W_u)])
    b = np.concatenate([g * v, W_u * u_d])
    return a, b


def wls_cost(B: np.ndarray, v: np.ndarray, u: np.ndarray, W_v: np.ndarray, W_u: np.ndarray,
             u_d: np.ndarray, gamma: float) -> float:
    """``γ ||W_v (B u − v)||² + ||W_u (u − u_d)||²``."""
    return float(gamma * np.sum((W_v * (B @ u - v)) ** 2) + np.sum((W_u * (u - u_d)) ** 2))


def solve_wls(B: Any, v: Any, lower: Any, upper: Any, W_v: Any = None, W_u: Any = None,
              u_d: Any = None, gamma: float = 1e5, u0: Any = None, max_iter: int = 100,
              working_set: Any = None) -> tuple[np.ndarray, dict[str, Any]]:
    """Minimise ``γ ||W_v (B u − v)||² + ||W_u (u − u_d)||²`` over ``lower ≤ u ≤ upper``.

    Seed 001 eq. 8, solved exactly by Härkegård's active-set method
    (:func:`tiltbench.allocators.activeset.active_set_lsq`).

    Args:
        B: Effectiveness, shape ``(n_v, n_u)``.
        v: Demand, shape ``(n_v,)``.
        lower: Lower bounds, shape ``(n_u,)``.
        upper: Upper bounds, shape ``(n_u,)``.
        W_v: Pseudo-control weights (diagonal), ``(n_v,)``; default ones.
        W_u: Actuator weights (diagonal), ``(n_u,)``; default ones. Zero weights are raised to
            1e-9 times the largest so that every sub-problem has a unique solution.
        u_d: Desired actuators, ``(n_u,)``; default zeros.
        gamma: Priority of the demand over the actuator objective (γ_v), > 0.
        u0: Start point, ``(n_u,)``; default ``u_d`` clipped to the bounds.
        max_iter: Iteration cap.
        working_set: Warm-start working set from a previous call (``info["working_set"]``).

    Returns:
        ``(u, info)`` with ``info`` holding ``iterations``, ``status`` (``"optimal"`` or
        ``"max_iterations"``), ``working_set`` and ``cost``.

    Raises:
        ValueError: naming the argument for a wrong shape, NaN, ``lower > upper`` or a bad
            ``gamma``/``max_iter``.
    """
    Ba = np.asarray(B, dtype=float)
    if Ba.ndim != 2:
        raise ValueError(f"B: expected a 2-D matrix, got shape {Ba.shape}")
    if not np.all(np.isfinite(Ba)):
        raise ValueError("B: contains NaN or infinite values")
    n_v, n_u = Ba.shape
    va = as_vector("v", v, n_v)
    lo = as_vector("lower", lower, n_u)
    hi = as_vector("upper", upper, n_u)
    check_bounds(lo, hi)
    wv = np.ones(n_v) if W_v is None else as_weight("W_v", W_v, n_v)
    wu = np.ones(n_u) if W_u is None else as_weight("W_u", W_u, n_u)
    wu = np.maximum(wu, 1e-9 * max(wu.max(), 1e-300))
    ud = np.zeros(n_u) if u_d is None else as_vector("u_d", u_d, n_u)
    if not (np.isfinite(gamma) and gamma > 0):
        raise ValueError(f"gamma: must be positive and finite, got {gamma!r}")
    if int(max_iter) < 1:
        raise ValueError(f"max_iter: must be >= 1, got {max_iter!r}")
    u = np.clip(ud if u0 is None else as_vector("u0", u0, n_u), lo, hi)
    if working_set is None:
        ws = initial_working_set(u, lo, hi)
    else:
        ws = np.asarray(working_set, dtype=np.int64).copy()
        if ws.shape != (n_u,) or np.any(np.abs(ws) > 1):
            raise ValueError(f"working_set: expected ({n_u},) entries in {{-1, 0, 1}}")
    a, b = _stack(Ba, va, wv, wu, ud, float(gamma))
    it, st = active_set_lsq(a, b, lo, hi, u, ws, int(max_iter))
    info = {
        "iterations": int(it),
        "status": "max_iterations" if st == MAX_ITERATIONS else "optimal",
        "working_set": ws,
        "cost": wls_cost(Ba, va, u, wv, wu, ud, float(gamma)),
    }
    return u, info


def demand_unmet(B: np.ndarray, dv: np.ndarray, du: np.ndarray, W_v: np.ndarray,
                 W_u: np.ndarray, du_d: np.ndarray, gamma: float, ws: np.ndarray,
                 tol: float = 1e-6) -> bool:
    """True when bounds make the solution miss the demand more than the weights alone do.

    Compares the weighted demand residual of the bounded solution ``du`` with that of the same
    least-squares problem without bounds (only when a bound is active).
    """
    if not np.any(ws != 0):
        return False
    a, b = _stack(B, dv, W_v, W_u, du_d, gamma)
    free, *_ = np.linalg.lstsq(a, b, rcond=None)
    r_bounded = np.linalg.norm(W_v * (B @ du - dv))
    r_free = np.linalg.norm(W_v * (B @ free - dv))
    return bool(r_bounded > r_free + tol * (1.0 + np.linalg.norm(W_v * dv)))


@register
class WLSAllocator(WeightedAllocator):
    """WLS allocation of seed 001 eq. 8 around the current point (INDI form).

    Minimises ``γ_v ||W_v (B(x0,u0) (u − u0) − Δv)||² + ||W_u (u − u_d)||²`` in the normalised
    coordinates of eq. 25 over the position (and, with ``dt``, rate) bounds, where
    ``Δv = v − ẏ0`` (``target − f(x0, u0)``). Warm-started from the previous call's active set.

    Options:
        gamma: γ_v (default 1e5, seed 001 §4.2.3).
        max_iter: Active-set iteration cap (default 100).
    """

    name: ClassVar[str] = "wls"
    OPTIONS: ClassVar[dict[str, Any]] = {"gamma": None, "max_iter": 100}

    def _setup(self) -> None:
        super()._setup()
        g = self.defaults["gamma_v"] if self.options["gamma"] is None else self.options["gamma"]
        if not (np.isfinite(g) and g > 0):
            raise ValueError(f"gamma: must be positive and finite, got {g!r}")
        self.gamma = float(g)
        self.max_iter = int(self.options["max_iter"])
        if self.max_iter < 1:
            raise ValueError("max_iter: must be >= 1")
        self._ws: np.ndarray | None = None

    def reset(self) -> None:
        self._ws = None

    def _bounds(self, p: Problem) -> tuple[np.ndarray, np.ndarray]:
        return p.lower, p.upper

    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        _, jac = self.model(p.x, p.u0)
        g = self.scale
        bn = jac * (p.health * g)[None, :]  # B diag(h) G: normalised, health-weighted
        dv = p.target - p.f0
        lo, hi = self._bounds(p)
        u0n = p.u0 / g
        lo_n, hi_n = lo / g - u0n, hi / g - u0n  # solve for the increment du_n
        ud_n = self.desired(p) / g - u0n
        wu = np.maximum(self.W_u, 1e-9 * max(self.W_u.max(), 1e-300))
        ws = self._ws if self._ws is not None else None
        du = np.zeros_like(u0n)
        if ws is None or ws.shape != du.shape:
            ws = initial_working_set(du, lo_n, hi_n)
        else:
            ws = ws.copy()
        a, b = _stack(bn, dv, self.W_v, wu, ud_n, self.gamma)
        it, st = active_set_lsq(a, b, lo_n, hi_n, du, ws, self.max_iter)
        self._ws = ws
        u = (u0n + du) * g
        if st == MAX_ITERATIONS:
            return u, int(it), "max_iterations", f"active set not converged in {it} iterations"
        if demand_unmet(bn, dv, du, self.W_v, wu, ud_n, self.gamma, ws):
            return u, int(it), "infeasible_demand", "bounds prevent meeting the demand"
        return u, int(it), "optimal", "converged"


@register
class WLSLocalAllocator(WLSAllocator):
    """WLS with the local tilting constraint of seed 001 eq. 21.

    Angular actuators (tilts and surfaces, unit ``rad``) may move at most ``delta_c`` from
    their current value in one allocation: bounds ``[max(u_min, u0 − δc), min(u_max, u0 + δc)]``.

    Options:
        delta_c: Local constraint half-width [rad] (default 10° as in the seed; 5° also flown).
    """

    name: ClassVar[str] = "wls_local"
    OPTIONS: ClassVar[dict[str, Any]] = {**WLSAllocator.OPTIONS, "delta_c": float(np.radians(10))}

    def _setup(self) -> None:
        super()._setup()
        dc = float(self.options["delta_c"])
        if not (np.isfinite(dc) and dc > 0):
            raise ValueError(f"delta_c: must be a positive angle in rad, got {dc!r}")
        self.delta_c = dc
        self._angular = np.array([unit == "rad" for unit in self.vehicle.actuator_units])

    def _bounds(self, p: Problem) -> tuple[np.ndarray, np.ndarray]:
        lo = np.where(self._angular, np.maximum(p.lower, np.minimum(p.u0 - self.delta_c, p.upper)),
                      p.lower)
        hi = np.where(self._angular, np.minimum(p.upper, np.maximum(p.u0 + self.delta_c, p.lower)),
                      p.upper)
        return lo, hi
