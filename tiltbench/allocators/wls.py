"""Weighted least-squares allocation by the active-set method (seed 001 eq. 8, eq. 21).

``solve_wls`` is the bare solver for a given matrix; the ``wls`` and ``wls_local`` allocators
linearise the vehicle at ``(x0, u0)`` and call it in the normalised coordinates of eq. 25.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, NamedTuple

import numba
import numpy as np

from tiltbench.allocators.activeset import MAX_ITERATIONS, active_set_lsq
from tiltbench.allocators.base import WeightedAllocator, register
from tiltbench.allocators.linalg import householder_lstsq
from tiltbench.allocators.problem import Problem, as_number
from tiltbench.allocators.result import STATUSES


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


# error codes of the compiled entry point, mapped to the argument they name
_ERRORS = {1: ("B", "contains NaN or infinite values"), 2: ("v", "contains NaN or infinite values"),
           3: ("lower", "contains NaN or infinite values"),
           4: ("upper", "contains NaN or infinite values"),
           5: ("lower, upper", "lower exceeds upper"),
           6: ("W_v", "weights must be finite and >= 0"),
           7: ("W_u", "weights must be finite and >= 0"), 8: ("u_d", "contains NaN values"),
           9: ("u0", "contains NaN values"), 10: ("working_set", "entries must be -1, 0 or 1")}


@numba.njit(cache=True)
def _sq_residual(a: np.ndarray, b: np.ndarray, u: np.ndarray,
                 rows: int) -> float:  # pragma: no cover
    """``Σ_{i < rows} (a u − b)_i²``."""
    s = 0.0
    for i in range(rows):
        r = -b[i]
        for j in range(a.shape[1]):
            r += a[i, j] * u[j]
        s += r * r
    return s


@numba.njit(cache=True)
def wls_core(B: np.ndarray, v: np.ndarray, lo: np.ndarray, hi: np.ndarray, wv: np.ndarray,
             wu: np.ndarray, ud: np.ndarray, gamma: float, u: np.ndarray, ws: np.ndarray,
             init_ws: bool, max_iter: int,
             check: bool) -> tuple[int, int, float, int, float, float]:  # pragma: no cover
    """Validate, stack and solve the WLS problem in one compiled call.

    Returns:
        ``(iterations, status, cost, error, r_bounded, r_free)``: ``error`` is 0 or a code of
        ``_ERRORS``; ``r_bounded``/``r_free`` are the weighted demand residuals of the bounded
        solution and of the same problem without bounds (the latter only when a bound is
        active, else equal).
    """
    n_v, n_u = B.shape
    if check:
        for i in range(n_v):
            if not np.isfinite(v[i]):
                return 0, 0, 0.0, 2, 0.0, 0.0
            if not (np.isfinite(wv[i]) and wv[i] >= 0):
                return 0, 0, 0.0, 6, 0.0, 0.0
            for j in range(n_u):
                if not np.isfinite(B[i, j]):
                    return 0, 0, 0.0, 1, 0.0, 0.0
        for j in range(n_u):
            if not np.isfinite(lo[j]):
                return 0, 0, 0.0, 3, 0.0, 0.0
            if not np.isfinite(hi[j]):
                return 0, 0, 0.0, 4, 0.0, 0.0
            if lo[j] > hi[j]:
                return 0, 0, 0.0, 5, 0.0, 0.0
            if not (np.isfinite(wu[j]) and wu[j] >= 0):
                return 0, 0, 0.0, 7, 0.0, 0.0
            if not np.isfinite(ud[j]):
                return 0, 0, 0.0, 8, 0.0, 0.0
            if not np.isfinite(u[j]):
                return 0, 0, 0.0, 9, 0.0, 0.0
            if ws[j] < -1 or ws[j] > 1:
                return 0, 0, 0.0, 10, 0.0, 0.0
    sg = np.sqrt(gamma)
    wmax = 0.0
    for j in range(n_u):
        wmax = max(wmax, wu[j])
    floor = 1e-9 * max(wmax, 1e-300)  # zero weights: keep every sub-problem unique
    m = n_v + n_u
    a = np.zeros((m, n_u))
    b = np.empty(m)
    for i in range(n_v):
        for j in range(n_u):
            a[i, j] = sg * wv[i] * B[i, j]
        b[i] = sg * wv[i] * v[i]
    for j in range(n_u):
        w = max(wu[j], floor)
        a[n_v + j, j] = w
        b[n_v + j] = w * ud[j]
        u[j] = min(max(u[j], lo[j]), hi[j])
        if init_ws:
            ws[j] = -1 if u[j] <= lo[j] else (1 if u[j] >= hi[j] else 0)
    it, st = active_set_lsq(a, b, lo, hi, u, ws, max_iter)
    r_b = _sq_residual(a, b, u, n_v)
    cost = r_b + _sq_residual(a[n_v:], b[n_v:], u, n_u)
    r_f = r_b
    active = False
    for j in range(n_u):
        if ws[j] != 0 and lo[j] < hi[j]:
            active = True
    if active:
        cols = np.arange(n_u)
        p = np.zeros(n_u)
        householder_lstsq(a, cols, n_u, b, np.empty((m, n_u)), np.empty(m), p)
        r_f = _sq_residual(a, b, p, n_v)
    return it, st, cost, 0, np.sqrt(r_b) / sg, np.sqrt(r_f) / sg


def _vec(name: str, value: Any, n: int) -> np.ndarray:
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (n,):
        return value  # fast path: the common case costs no conversion
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {arr.shape}")
    return arr


def _weights(name: str, value: Any, n: int) -> np.ndarray:
    if value is None:
        return np.ones(n)
    if type(value) is not np.ndarray or value.ndim != 1:
        arr = np.asarray(value, dtype=np.float64)
        if arr.ndim == 2:
            if arr.shape != (n, n) or np.any(arr - np.diag(np.diag(arr))):
                raise ValueError(f"{name}: expected a diagonal ({n}, {n}) matrix or ({n},)")
            return np.diag(arr).copy()
        value = arr
    return _vec(name, value, n)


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
        ValueError: naming the argument for a wrong shape, NaN, ``lower > upper``, a negative
            weight or a bad ``gamma``/``max_iter``.
    """
    Ba = B if type(B) is np.ndarray and B.dtype == np.float64 else np.asarray(B, np.float64)
    if Ba.ndim != 2:
        raise ValueError(f"B: expected a 2-D matrix, got shape {Ba.shape}")
    n_v, n_u = Ba.shape
    va = _vec("v", v, n_v)
    lo = _vec("lower", lower, n_u)
    hi = _vec("upper", upper, n_u)
    wv = _weights("W_v", W_v, n_v)
    wu = _weights("W_u", W_u, n_u)
    ud = np.zeros(n_u) if u_d is None else _vec("u_d", u_d, n_u)
    if not (math.isfinite(gamma) and gamma > 0):
        raise ValueError(f"gamma: must be positive and finite, got {gamma!r}")
    if int(max_iter) < 1:
        raise ValueError(f"max_iter: must be >= 1, got {max_iter!r}")
    u = (ud if u0 is None else _vec("u0", u0, n_u)).copy()
    if working_set is None:
        ws = np.zeros(n_u, dtype=np.int64)
    else:
        ws = np.array(working_set, dtype=np.int64)
        if ws.shape != (n_u,):
            raise ValueError(f"working_set: expected shape ({n_u},), got {ws.shape}")
    if not Ba.flags.c_contiguous:
        Ba = np.ascontiguousarray(Ba)
    it, st, cost, err, _, _ = wls_core(Ba, va, lo, hi, wv, wu, ud,
                                       float(gamma), u, ws, working_set is None,
                                       int(max_iter), True)
    if err:
        name, what = _ERRORS[err]
        raise ValueError(f"{name}: {what}")
    info = {
        "iterations": int(it),
        "status": "max_iterations" if st == MAX_ITERATIONS else "optimal",
        "working_set": ws,
        "cost": float(cost),
    }
    return u, info


def demand_unmet(B: np.ndarray, dv: np.ndarray, du: np.ndarray, W_v: np.ndarray,
                 W_u: np.ndarray, du_d: np.ndarray, gamma: float, ws: np.ndarray,
                 tol: float = 1e-6) -> bool:
    """True when bounds make the solution miss the demand more than the weights alone do.

    Compares the weighted demand residual of the bounded solution ``du`` with that of the same
    least-squares problem without bounds (only when a bound is active). Used by ``qp``;
    :func:`wls_core` computes the same comparison inside the compiled solve.
    """
    if not np.any(ws != 0):
        return False
    a, b = _stack(B, dv, W_v, W_u, du_d, gamma)
    free, *_ = np.linalg.lstsq(a, b, rcond=None)
    r_bounded = np.linalg.norm(W_v * (B @ du - dv))
    r_free = np.linalg.norm(W_v * (B @ free - dv))
    return bool(r_bounded > r_free + tol * (1.0 + np.linalg.norm(W_v * dv)))


class WLSParams(NamedTuple):
    """The configuration of a ``wls`` row solve (:func:`_wls_row`), built by keyword.

    Attributes:
        g: Normalising scale per actuator (seed 001 eq. 25), ``(n_u,)``.
        ud: Preferred actuators ``u_d``, ``(n_u,)`` (read only where ``has_ud``).
        has_ud: False: the preferred actuators are the row's ``u0``.
        wv: Pseudo-control weights ``W_v``, ``(n_v,)``.
        wu: Actuator weights ``W_u``, ``(n_u,)``.
        gamma: γ_v.
        max_iter: Active-set iteration cap.
    """

    g: np.ndarray
    ud: np.ndarray
    has_ud: bool
    wv: np.ndarray
    wu: np.ndarray
    gamma: float
    max_iter: int


_OPTIMAL, _INFEASIBLE, _MAX_ITERATIONS = (STATUSES.index(s) for s in (
    "optimal", "infeasible_demand", "max_iterations"))
_MESSAGES = {"max_iterations": "active set not converged in {} iterations",
             "infeasible_demand": "bounds prevent meeting the demand", "optimal": "converged"}


@numba.njit(cache=True)
def _wls_row(jac, target, f0, lo, hi, u0, health, x, ws, init, params):  # pragma: no cover
    """:meth:`WLSAllocator._solve` of one row: ``(u, iterations, code, 0)``.

    Normalises (seed 001 eq. 25), solves for the increment with :func:`wls_core` and
    denormalises. ``params``: :class:`WLSParams`; ``ws`` the row's working set, zeroed when
    ``init``.
    """
    g, wv = params.g, params.wv
    if init:
        ws[:] = 0
    ud = params.ud if params.has_ud else u0
    n_v, n_u = jac.shape
    bn = np.empty((n_v, n_u))
    for i in range(n_v):
        for j in range(n_u):
            bn[i, j] = jac[i, j] * health[j] * g[j]
    dv = target - f0
    u0n = u0 / g
    lo_n = lo / g - u0n
    hi_n = hi / g - u0n
    ud_n = ud / g - u0n
    du = np.zeros(n_u)
    it, st, _, _, r_b, r_f = wls_core(bn, dv, lo_n, hi_n, wv, params.wu, ud_n, params.gamma, du,
                                      ws, init, params.max_iter, False)
    u = (u0n + du) * g
    if st == MAX_ITERATIONS:
        return u, it, _MAX_ITERATIONS, 0
    s = 0.0
    for i in range(target.shape[0]):
        s += (wv[i] * (target[i] - f0[i])) ** 2
    if r_b > r_f + 1e-6 * (1.0 + np.sqrt(s)):
        return u, it, _INFEASIBLE, 0
    return u, it, _OPTIMAL, 0


class WLSLocalParams(NamedTuple):
    """The configuration of a ``wls_local`` row solve (:func:`_wls_local_row`).

    Attributes:
        wls: The ``wls`` configuration (:class:`WLSParams`).
        angular: True for an angular actuator (unit ``rad``), ``bool (n_u,)``.
        delta_c: The local constraint's half-width [rad].
    """

    wls: WLSParams
    angular: np.ndarray
    delta_c: float


@numba.njit(cache=True)
def _wls_local_row(jac, target, f0, lo, hi, u0, health, x, ws, init,
                   params):  # pragma: no cover
    """:meth:`WLSLocalAllocator._solve` of one row: :func:`_wls_row` in the local bounds.

    ``params``: :class:`WLSLocalParams`; an angular actuator's bounds are narrowed to
    ``u0 ± delta_c`` (seed 001 eq. 21, :meth:`WLSLocalAllocator._bounds`).
    """
    angular, delta_c = params.angular, params.delta_c
    lo_l, hi_l = lo.copy(), hi.copy()
    for j in range(lo.shape[0]):
        if angular[j]:
            lo_l[j] = max(lo[j], min(u0[j] - delta_c, hi[j]))
            hi_l[j] = min(hi[j], max(u0[j] + delta_c, lo[j]))
    return _wls_row(jac, target, f0, lo_l, hi_l, u0, health, x, ws, init, params.wls)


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
    WARM_START: ClassVar[bool] = True
    OPTIONS: ClassVar[dict[str, Any]] = {"gamma": None, "max_iter": 100}

    def _setup(self) -> None:
        super()._setup()
        g = self.defaults["gamma_v"] if self.options["gamma"] is None else self.options["gamma"]
        self.gamma = as_number("gamma", g, low=0.0, strict=True)
        self.max_iter = as_number("max_iter", self.options["max_iter"], integer=True, low=1)
        self._ws: np.ndarray | None = None
        ud = np.zeros(self.vehicle.n_u) if self.u_d is None else self.u_d
        self._params = WLSParams(g=self.scale, ud=ud, has_ud=self.u_d is not None, wv=self.W_v,
                                 wu=self.W_u, gamma=float(self.gamma),
                                 max_iter=int(self.max_iter))

    def reset(self) -> None:
        self._ws = None

    def _bounds(self, p: Problem) -> tuple[np.ndarray, np.ndarray]:
        return p.lower, p.upper

    def row_solver(self) -> tuple[Any, tuple[Any, ...]] | None:
        if type(self) is not WLSAllocator:  # wls_local's bounds, qp's solver are their own
            return None
        return _wls_row, self._params

    def row_message(self, status: str, iterations: int, detail: int) -> str:
        return _MESSAGES[status].format(iterations)

    def _warm_state(self) -> np.ndarray | None:
        ws = self._ws
        return None if ws is None or ws.shape != (self.vehicle.n_u,) else ws

    def _keep_warm_state(self, state: np.ndarray) -> None:
        self._ws = state

    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        lo, hi = self._bounds(p)
        ws = self._ws
        init = ws is None or ws.shape != p.u0.shape
        ws = np.zeros(p.u0.shape, dtype=np.int64) if init else ws.copy()
        # the row solve: B diag(h) G normalised and health-weighted, solved for the increment
        u, it, code, _ = _wls_row(self._jacobian(p), p.target, p.f0, lo, hi, p.u0, p.health,
                                  p.x, ws, init, self._params)
        self._ws = ws
        status = STATUSES[code]
        return u, int(it), status, self.row_message(status, int(it), 0)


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
        self.delta_c = as_number("delta_c", self.options["delta_c"], low=0.0, strict=True)
        self._angular = np.array([unit == "rad" for unit in self.vehicle.actuator_units])

    def row_solver(self) -> tuple[Any, tuple[Any, ...]] | None:
        if type(self) is not WLSLocalAllocator:
            return None
        return _wls_local_row, WLSLocalParams(wls=self._params, angular=self._angular,
                                              delta_c=float(self.delta_c))

    def _bounds(self, p: Problem) -> tuple[np.ndarray, np.ndarray]:
        lo = np.where(self._angular, np.maximum(p.lower, np.minimum(p.u0 - self.delta_c, p.upper)),
                      p.lower)
        hi = np.where(self._angular, np.minimum(p.upper, np.maximum(p.u0 + self.delta_c, p.lower)),
                      p.upper)
        return lo, hi
