"""Nonlinear control allocation by sequential quadratic programming (seed 001 eq. 9, §3).

Minimise ``||γ_u^½ W_u (u − u_d)||² + ||W_v (f(x0, u) − v_n)||²`` over the actuator box, with
``f`` the vehicle's nonlinear pseudo-control (the seed's eq. 18 model for the quad-plane) and
``v_n = v − ẏ0 + f(x0, u0)``. Method:

* each iteration builds the quadratic model of the cost at the iterate and solves the
  box-constrained sub-problem with the active-set kernel of
  :mod:`tiltbench.allocators.activeset`, warm-started from the previous active set. The
  Hessian is exact by default (``method="newton"``: Gauss–Newton plus ``Σ λ_i ∇²f_i`` from the
  compiled model; where it is indefinite its eigenvalues are replaced by their magnitudes);
  ``method="gauss_newton"`` drops the
  curvature term. With the seed's weights (γ_u = 1e-5) that term is as large as the actuator
  term Gauss–Newton keeps, so Gauss–Newton converges only linearly (it hits the 60-iteration
  cap on ordinary demands) while the exact Hessian converges in a few steps;
* far from the answer the exact Hessian is the wrong model: where the demand is met but the
  actuators are still far from the answer, the curvature term makes the Hessian indefinite
  (``benchmarks/sqp_path.py``: at 99 % of such iterates on demands from the whole actuator
  box) and the steps with the eigenvalues' magnitudes stay short. So ``method="newton"``
  starts with Gauss–Newton iterations, whose model is convex and whose steps go straight
  for the nearest point that meets the demand, at most ``gauss_newton_iterations`` (20) of
  them and fewer once one lowers the cost by no more than ``gauss_newton_until`` (1e-4) of
  it; the exact Hessian then converges to the same minimum (measured on 2000 such demands
  by ``benchmarks/bench_full_box.py``: a median 32 iterations against 60, docs/allocators.md);
* the step is taken with backtracking (Armijo on the cost); a step whose evaluation is not
  finite is halved, as the seed's SQP does; every iterate stays inside the bounds (the box is
  convex and both ends of every step are in it);
* it starts from ``u0`` (seed 001 §4.2.3), stops when the step or the cost decrease is
  negligible, at the iteration cap (default 60, the seed's) or at an optional time budget.

The loop runs in numba and calls the vehicle model compiled from its CasADi graph
(:mod:`tiltbench.vehicles.compiled`), so no Python runs between iterations.

``method="ipopt"`` solves the same problem with CasADi's IPOPT (exact Hessian) from the same
start: the reference solver.
"""

from __future__ import annotations

import time
from typing import Any, ClassVar, NamedTuple

import numba
import numpy as np

from tiltbench.allocators.activeset import active_set_lsq, initial_working_set
from tiltbench.allocators.base import WeightedAllocator, register
from tiltbench.allocators.eq9 import Eq9, actuator_term, merit_at
from tiltbench.allocators.linalg import modified_cholesky, symmetric_eig
from tiltbench.allocators.problem import Problem, as_number, as_vector, build_problems
from tiltbench.allocators.result import STATUSES
from tiltbench.vehicles.compiled import model_eval, model_hessian

OPTIMAL, MAX_ITER, FAILED = 0, 1, 2


@numba.njit(cache=True)
def exact_hessian(p, v, jn, ubuf, lam, hf, hes):  # pragma: no cover
    """The exact eq. 9 Hessian of :class:`~tiltbench.allocators.eq9.Eq9` ``p``, into ``hes``.

    ``H = 2 Jnᵀ W_v² Jn + 2 W_us² + D (Σ λ_i ∇²f_i) D`` with ``λ = 2 W_v² (v − v_n)`` and
    ``D = diag(h g)``, in normalised actuator units, at the point whose model value ``v``
    ``(n_v,)``, normalised effectiveness ``jn`` ``(n_v, n_u)`` and delivered actuators
    ``ubuf`` ``(n_u,)`` are given; ``lam`` ``(n_v,)`` and ``hf`` ``(n_u, n_u)`` are scratch.
    Returns the largest diagonal magnitude.
    """
    wv, wus, h, g, target = p.wv, p.wd, p.h, p.g, p.target
    n_v, n_u = jn.shape
    for i in range(n_v):
        lam[i] = 2.0 * wv[i] * wv[i] * (v[i] - target[i])
    model_hessian(p.model, p.x, ubuf, lam, hf)
    diag_max = 0.0
    for j in range(n_u):
        for k in range(n_u):
            s = hf[j, k] * h[j] * g[j] * h[k] * g[k]
            for i in range(n_v):
                s += 2.0 * wv[i] * wv[i] * jn[i, j] * jn[i, k]
            hes[j, k] = s
        hes[j, j] += 2.0 * wus[j] * wus[j]
        diag_max = max(diag_max, abs(hes[j, j]))
    return diag_max


@numba.njit(cache=True)
def hessian_of(p, un):  # pragma: no cover
    """:func:`exact_hessian` of ``p`` at the normalised actuators ``un``, ``(n_u, n_u)``."""
    n_u, n_v = un.shape[0], p.target.shape[0]
    v = np.empty(n_v)
    jt = np.empty((n_u, n_v))
    ubuf = np.empty(n_u)
    merit_at(p, un, v, jt, ubuf)
    jn = np.empty((n_v, n_u))
    for i in range(n_v):
        for j in range(n_u):
            jn[i, j] = jt[j, i] * p.h[j] * p.g[j]
    hes = np.empty((n_u, n_u))
    exact_hessian(p, v, jn, ubuf, np.empty(n_v), np.empty((n_u, n_u)), hes)
    return hes


@numba.njit(cache=True)
def sqp_loop(p, un, ws, max_iter, xtol, ftol, exact, gn_left, gn_until):  # pragma: no cover
    """The SQP iterations on :class:`~tiltbench.allocators.eq9.Eq9` ``p`` from ``un``.

    ``un`` (normalised units, overwritten) the iterate; ``ws`` the active set (kept between
    calls); stops after ``max_iter`` iterations, at a largest normalised step below ``xtol``
    or a relative cost decrease below ``ftol``; ``exact`` the Newton Hessian (else
    Gauss–Newton). With ``exact``, up to ``gn_left`` Gauss–Newton iterations come first,
    ending early once one lowers the cost by no more than ``gn_until`` of it or finds no
    descent; Newton from then on (a Gauss–Newton step that meets the stopping test stops:
    both models share the gradient, so its point is stationary). Returns ``(iterations,
    code, cost, gn_left)``, ``code`` :data:`OPTIMAL`, :data:`MAX_ITER` or :data:`FAILED`,
    ``gn_left`` the Gauss–Newton iterations still allowed (0 once Newton has begun), to
    continue with.
    """
    g, h, target, wv, wus = p.g, p.h, p.target, p.wv, p.wd
    n_u, n_v = un.shape[0], target.shape[0]
    lo_n, hi_n, udn = np.empty(n_u), np.empty(n_u), np.empty(n_u)
    for j in range(n_u):
        lo_n[j] = p.lower[j] / g[j]
        hi_n[j] = p.upper[j] / g[j]
        udn[j] = p.ud[j] / g[j]
    v = np.empty(n_v)
    jt = np.empty((n_u, n_v))
    ubuf = np.empty(n_u)
    jn = np.empty((n_v, n_u))
    grad = np.empty(n_u)
    hes = np.empty((n_u, n_u))
    hf = np.empty((n_u, n_u))
    low = np.zeros((n_u, n_u))
    lam = np.empty(n_v)
    newton = exact and gn_left <= 0
    a_gn = np.zeros((n_v + n_u, n_u))  # Gauss–Newton: [W_v Jn; W_us] δ ≈ [W_v (v_n − f); ·]
    b_gn = np.empty(n_v + n_u)
    a_ex = np.zeros((n_u, n_u))  # Newton: Lᵀ δ ≈ L⁻¹(−g)
    b_ex = np.empty(n_u)
    lo_d = np.empty(n_u)
    hi_d = np.empty(n_u)
    step = np.zeros(n_u)
    trial = np.empty(n_u)
    evals = np.empty(n_u)
    evecs = np.empty((n_u, n_u))
    escratch = np.empty(n_u)
    cost = merit_at(p, un, v, jt, ubuf) + actuator_term(un, udn, wus)
    if not np.isfinite(cost):
        return 0, FAILED, cost, gn_left
    for it in range(max_iter):
        a, b = (a_ex, b_ex) if newton else (a_gn, b_gn)
        for i in range(n_v):
            for j in range(n_u):
                jn[i, j] = jt[j, i] * h[j] * g[j]
        for j in range(n_u):
            s = 2.0 * wus[j] * wus[j] * (un[j] - udn[j])
            for i in range(n_v):
                s += 2.0 * wv[i] * wv[i] * (v[i] - target[i]) * jn[i, j]
            grad[j] = s
            lo_d[j] = lo_n[j] - un[j]
            hi_d[j] = hi_n[j] - un[j]
            step[j] = 0.0
        if newton:
            diag_max = exact_hessian(p, v, jn, ubuf, lam, hf, hes)
            floor = 1e-10 * max(diag_max, 1e-300)
            if modified_cholesky(hes, low, floor) > 0:
                # Not convex here. A uniform shift τI large enough for positive
                # definiteness would swamp the weak (γ_u-sized) curvature along the demand
                # manifold and crawl; replacing each eigenvalue by its magnitude keeps every
                # direction's scale (measured: matches IPOPT's local minimum in as many
                # iterations; pivot-wise modification stalled at the iteration cap).
                if not symmetric_eig(hes, evals, evecs, escratch):
                    ev, vv = np.linalg.eigh(hes)  # LAPACK, should QL not converge
                    evals[:] = ev
                    evecs[:, :] = vv
                for k in range(n_u):
                    evals[k] = max(abs(evals[k]), floor)
                for j in range(n_u):
                    for k in range(n_u):
                        t = 0.0
                        for q in range(n_u):
                            t += evecs[j, q] * evals[q] * evecs[k, q]
                        hes[j, k] = t
                modified_cholesky(hes, low, floor)
            # ½δᵀHδ + gᵀδ = ½||Lᵀδ − b||² + const with L b = −g
            for j in range(n_u):
                s = -grad[j]
                for k in range(j):
                    s -= low[j, k] * b[k]
                b[j] = s / low[j, j]
                for k in range(n_u):
                    a[j, k] = low[k, j]
        else:
            for i in range(n_v):
                b[i] = wv[i] * (target[i] - v[i])
                for j in range(n_u):
                    a[i, j] = wv[i] * jn[i, j]
            for j in range(n_u):
                b[n_v + j] = wus[j] * (udn[j] - un[j])
                for k in range(n_u):
                    a[n_v + j, k] = 0.0
                a[n_v + j, j] = wus[j]
                for k in range(n_u):
                    hes[j, k] = 0.0
                hes[j, j] = 2.0 * wus[j] * wus[j]
            for j in range(n_u):
                for k in range(n_u):
                    s = 0.0
                    for i in range(n_v):
                        s += 2.0 * wv[i] * wv[i] * jn[i, j] * jn[i, k]
                    hes[j, k] += s
        active_set_lsq(a, b, lo_d, hi_d, step, ws, 100)
        predicted = 0.0  # −(gᵀδ + ½ δᵀHδ)
        for j in range(n_u):
            s = 0.0
            for k in range(n_u):
                s += hes[j, k] * step[k]
            predicted -= grad[j] * step[j] + 0.5 * step[j] * s
        alpha = 1.0
        accepted = False
        new_cost = cost
        for _ in range(30):
            for j in range(n_u):
                trial[j] = min(max(un[j] + alpha * step[j], lo_n[j]), hi_n[j])
            new_cost = merit_at(p, trial, v, jt, ubuf) + actuator_term(trial, udn, wus)
            if np.isfinite(new_cost) and new_cost <= cost - 1e-4 * alpha * max(predicted, 0.0):
                accepted = True
                break
            alpha *= 0.5  # also the step halving on a non-finite evaluation
        smax = 0.0
        for j in range(n_u):
            smax = max(smax, abs(alpha * step[j]))
        if not accepted:
            merit_at(p, un, v, jt, ubuf)  # v, jt back at the iterate
            if exact and not newton:
                newton = True  # Gauss–Newton found no descent: Newton from here
                gn_left = 0
                continue
            return it + 1, OPTIMAL, cost, gn_left  # no descent left along the step: stationary
        decrease = cost - new_cost
        for j in range(n_u):
            un[j] = trial[j]
        cost = new_cost
        if smax < xtol or decrease <= ftol * max(cost, 1e-300):
            return it + 1, OPTIMAL, cost, gn_left  # either phase: stationary
        if exact and not newton:
            gn_left -= 1
            if gn_left <= 0 or decrease <= gn_until * max(cost, 1e-300):
                newton = True
                gn_left = 0
    return max_iter, MAX_ITER, cost, gn_left



_OPTIMAL, _INFEASIBLE, _MAX_ITERATIONS, _FAILED = (STATUSES.index(s) for s in (
    "optimal", "infeasible_demand", "max_iterations", "failed"))


class SQPParams(NamedTuple):
    """The configuration of an ``sqp`` row solve (:func:`sqp_row`), built by keyword.

    Attributes:
        wv: Pseudo-control weights ``W_v``, ``(n_v,)``.
        wd: Actuator weights ``γ_u^½ W_u``, ``(n_u,)``.
        ud: Preferred actuators ``u_d``, ``(n_u,)`` (read only where ``has_ud``).
        has_ud: False: the preferred actuators are the row's ``u0``.
        g: Normalising scale per actuator, ``(n_u,)``.
        max_iter: Iteration cap.
        xtol: Step tolerance (normalised units).
        ftol: Relative cost-decrease tolerance.
        exact: Newton (exact Hessian); False: Gauss–Newton.
        gn_iterations: With ``exact``: Gauss–Newton iterations first, at most this many.
        gn_until: ... ending once one lowers the cost by no more than this fraction of it.
        model: The vehicle's :attr:`~tiltbench.vehicles.compiled.FastModel.handle`.
    """

    wv: np.ndarray
    wd: np.ndarray
    ud: np.ndarray
    has_ud: bool
    g: np.ndarray
    max_iter: int
    xtol: float
    ftol: float
    exact: bool
    gn_iterations: int
    gn_until: float
    model: tuple[int, int]


@numba.njit(cache=True)
def sqp_row(jac, target, f0, lo, hi, u0, health, x, state, init, params):  # pragma: no cover
    """:meth:`SQPAllocator._solve` of one row, compiled (:meth:`SQPAllocator.row_solver`).

    ``params``: :class:`SQPParams`; the row's ``state`` is the SQP's active set, set from the
    start point when ``init``.
    """
    wv, wus, ud, has_ud, g, model = (params.wv, params.wd, params.ud, params.has_ud, params.g,
                                     params.model)
    n_u, n_v = u0.shape[0], target.shape[0]
    lo_n, hi_n = lo / g, hi / g
    un = np.empty(n_u)
    for j in range(n_u):
        un[j] = min(max(u0[j] / g[j], lo_n[j]), hi_n[j])
    if init:  # the start point's, as _solve's
        state[:] = initial_working_set(np.zeros(n_u), lo_n - un, hi_n - un)
    p = Eq9(model=model, x=x, u0=u0, g=g, h=health, target=target, wv=wv, wd=wus,
            ud=ud if has_ud else u0, lower=lo, upper=hi)
    it, st, _, _ = sqp_loop(p, un, state, params.max_iter, params.xtol, params.ftol,
                            params.exact, params.gn_iterations, params.gn_until)
    u = un * g
    if st == FAILED:
        return u0.copy(), it, _FAILED, 0
    if st == MAX_ITER:
        return u, it, _MAX_ITERATIONS, 0
    delivered = u0 + health * (u - u0)  # SQPAllocator._classify
    fv = np.empty(n_v)
    jt = np.empty((n_u, n_v))
    model_eval(model, x, delivered, fv, jt)
    r = wv * (fv - target)
    ref = wv * (target - f0)
    at_bound = False
    for j in range(n_u):
        if (u[j] <= lo[j] + 1e-9 or u[j] >= hi[j] - 1e-9) and hi[j] > lo[j]:
            at_bound = True
    if at_bound and np.dot(r, r) > 1e-6 * (1.0 + np.dot(ref, ref)):
        return u, it, _INFEASIBLE, 0
    return u, it, _OPTIMAL, 0


@register
class SQPAllocator(WeightedAllocator):
    """Nonlinear allocation, seed 001 eq. 9 (see the module docstring).

    Options:
        gamma_u: Control-input scale factor γ_u (default 1e-5, seed 001 §4.2.3).
        max_iter: Iteration cap (default 60, the seed's).
        time_budget: Wall-clock budget per call [s] (None: no budget).
        xtol: Stop when the largest normalised step is below this.
        ftol: Stop when the relative cost decrease is below this.
        method: ``"newton"`` (the exact Hessian after a Gauss–Newton phase, default),
            ``"gauss_newton"`` (Gauss–Newton throughout) or ``"ipopt"`` (the reference).
        gauss_newton_iterations: With ``"newton"``: at most this many Gauss–Newton
            iterations first, then the exact Hessian (default 20; 0: the exact Hessian from
            the first iteration).
        gauss_newton_until: ... the Gauss–Newton iterations end early once one lowers the
            cost by no more than this fraction of it (default 1e-4).
        warm_start: Start from ``u0`` (the seed's choice, default) or ``"previous"`` (the last
            solution, clipped to the current bounds).
    """

    name: ClassVar[str] = "sqp"
    NONLINEAR: ClassVar[bool] = True
    WARM_START: ClassVar[bool] = True
    OPTIONS: ClassVar[dict[str, Any]] = {"gamma_u": None, "max_iter": None, "time_budget": None,
                                         "xtol": 1e-9, "ftol": 1e-12, "method": "newton",
                                         "gauss_newton_iterations": 20,
                                         "gauss_newton_until": 1e-4, "warm_start": "u0"}

    def _setup(self) -> None:
        super()._setup()
        opt, d = self.options, self.defaults
        self.gamma_u = as_number("gamma_u", d["gamma_u"] if opt["gamma_u"] is None
                                 else opt["gamma_u"], low=0.0, strict=True)
        self.max_iter = as_number("max_iter", d["max_iter"] if opt["max_iter"] is None
                                  else opt["max_iter"], integer=True, low=1)
        tb = opt["time_budget"]
        self.time_budget = None if tb is None else as_number("time_budget", tb, low=0.0,
                                                             strict=True)
        self.xtol = as_number("xtol", opt["xtol"], low=0.0, strict=True)
        self.ftol = as_number("ftol", opt["ftol"], low=0.0, strict=True)
        self.gn_iterations = as_number("gauss_newton_iterations",
                                       opt["gauss_newton_iterations"], integer=True, low=0)
        self.gn_until = as_number("gauss_newton_until", opt["gauss_newton_until"], low=0.0)
        if opt["method"] not in ("newton", "gauss_newton", "ipopt"):
            raise ValueError(f"method: expected 'newton', 'gauss_newton' or 'ipopt', got "
                             f"{opt['method']!r}")
        if opt["warm_start"] not in ("u0", "previous"):
            raise ValueError(f"warm_start: expected 'u0' or 'previous', got {opt['warm_start']!r}")
        self.method = opt["method"]
        self.exact = self.method == "newton"
        self.wus = np.sqrt(self.gamma_u) * self.W_u
        if self.method == "ipopt":
            self._build_ipopt()
        self._ws: np.ndarray | None = None
        self._prev: np.ndarray | None = None

    TRANSIENT: ClassVar[tuple[str, ...]] = ("model", "_nlp")

    def _rebuild(self) -> None:
        if self.method == "ipopt":
            self._build_ipopt()

    def reset(self) -> None:
        self._ws = None
        self._prev = None

    def row_solver(self) -> tuple[Any, tuple[Any, ...]] | None:
        """The compiled row solve (:func:`sqp_row`).

        None for the ``"previous"`` start, a time budget or IPOPT (the Python path).
        """
        if type(self) is not SQPAllocator or self.method == "ipopt" or \
                self.time_budget is not None or self.options["warm_start"] != "u0":
            return None
        ud = np.zeros(self.vehicle.n_u) if self.u_d is None else self.u_d
        return sqp_row, SQPParams(wv=self.W_v, wd=self.wus, ud=ud, has_ud=self.u_d is not None,
                                  g=self.scale, max_iter=int(self.max_iter),
                                  xtol=float(self.xtol), ftol=float(self.ftol),
                                  exact=bool(self.exact), gn_iterations=int(self.gn_iterations),
                                  gn_until=float(self.gn_until),
                                  model=self.model.handle)

    def row_message(self, status: str, iterations: int, detail: int) -> str:
        return {"failed": "model evaluation not finite at the start",
                "max_iterations": f"iteration cap {self.max_iter} reached",
                "infeasible_demand": "converged; bounds prevent meeting the demand"}.get(
                    status, "converged")

    def _warm_state(self) -> np.ndarray | None:
        ws = self._ws
        return None if ws is None or ws.shape != (self.vehicle.n_u,) else ws

    def _keep_warm_state(self, state: np.ndarray) -> None:
        self._ws = state

    def cost(self, p: Problem, u: np.ndarray) -> float:
        """The eq. 9 cost of ``u`` for a sample (normalised units, health applied)."""
        g = self.scale
        delivered = p.u0 + p.health * (u - p.u0)
        r = self.W_v * (self.model.value(p.x, delivered) - p.target)
        s = self.wus * ((u - self.desired(p)) / g)
        return float(r @ r + s @ s)

    def _eq9(self, p: Problem) -> Eq9:
        """The compiled kernels' view of one problem (this allocator's weights)."""
        return Eq9(model=self.model.handle, x=p.x, u0=p.u0, g=self.scale, h=p.health,
                   target=p.target, wv=self.W_v, wd=self.wus, ud=self.desired(p),
                   lower=p.lower, upper=p.upper)

    def _problem(self, v: np.ndarray, x: np.ndarray, u0: np.ndarray) -> Problem:
        """The eq. 9 problem of one sample, as :meth:`allocate` builds it."""
        return build_problems(self.vehicle, v, u0, x, None, None, None, self.lower, self.upper,
                              held=self.held, trim=self._trim, rate=self._rate,
                              evaluate=self._pseudo_control)[0][0]

    def solve_from(self, v: np.ndarray, x: np.ndarray, u0: np.ndarray,
                   start: np.ndarray) -> tuple[np.ndarray, float, str]:
        """Solve one sample from an arbitrary start point (the seed 001 §5 study).

        Args:
            v: Demand, shape ``(n_v,)``.
            x: State, shape ``(n_x,)``.
            u0: Current actuators (defines the INDI target and the held actuators).
            start: Start point of the optimiser, shape ``(n_u,)``.

        Returns:
            ``(u, cost, status)``.
        """
        p = self._problem(v, x, u0)
        saved = (self._ws, self._prev)
        self._ws = None
        u, _, status, _ = self._solve(p, start=start)
        self._ws, self._prev = saved
        return u, self.cost(p, u), status

    def hessian_at(self, v: np.ndarray, x: np.ndarray, u0: np.ndarray,
                   u: np.ndarray) -> np.ndarray:
        """The exact eq. 9 Hessian the Newton iteration builds at ``u``, before any change.

        ``2 Jᵀ W_v² J + 2 W_us² + Σ_i λ_i ∇²f_i`` with ``λ = 2 W_v² (f − v_n)``, in normalised
        actuator units (actuator ``j`` divided by :attr:`scale` ``[j]``), health applied. Where
        it has negative eigenvalues the iteration uses their magnitudes (module docstring);
        ``benchmarks/sqp_path.py`` reads them along the iterations.

        Args:
            v: Demand, shape ``(n_v,)``.
            x: State, shape ``(n_x,)``.
            u0: Current actuators, shape ``(n_u,)`` (the INDI target and the health blend).
            u: Where to evaluate it, shape ``(n_u,)``.

        Returns:
            Symmetric matrix, shape ``(n_u, n_u)``.
        """
        p = self._problem(v, x, u0)
        u = as_vector("u", u, self.vehicle.n_u)
        return hessian_of(self._eq9(p), u / self.scale)

    def _solve(self, p: Problem, start: np.ndarray | None = None
               ) -> tuple[np.ndarray, int, str, str]:
        if self.method == "ipopt":
            return self._solve_ipopt(p, start)
        g = self.scale
        lo_n, hi_n = p.lower / g, p.upper / g
        if start is None:
            prev = self._prev if self.options["warm_start"] == "previous" else None
            start = p.u0 if prev is None else prev
        un = np.clip(start / g, lo_n, hi_n)
        ws = self._ws if self._ws is not None else initial_working_set(
            np.zeros_like(un), lo_n - un, hi_n - un)
        q = self._eq9(p)
        if self.time_budget is None:
            it, st, cost, _ = sqp_loop(q, un, ws, self.max_iter, self.xtol, self.ftol,
                                       self.exact, self.gn_iterations, self.gn_until)
        else:
            t_end = time.perf_counter() + self.time_budget
            it, st, gn_left = 0, MAX_ITER, self.gn_iterations
            while it < self.max_iter:  # one iteration a call, the phase carried in gn_left
                k, st, cost, gn_left = sqp_loop(q, un, ws, 1, self.xtol, self.ftol, self.exact,
                                                gn_left, self.gn_until)
                it += k
                if st != MAX_ITER or time.perf_counter() >= t_end:
                    break
            if st == MAX_ITER and it < self.max_iter:
                self._ws = ws
                u = un * g
                self._prev = u
                return u, it, "time_budget", f"time budget {self.time_budget:g} s reached"
        self._ws = ws
        u = un * g
        self._prev = u
        if st == FAILED:
            return p.u0.copy(), int(it), "failed", "model evaluation not finite at the start"
        if st == MAX_ITER:
            return u, int(it), "max_iterations", f"iteration cap {self.max_iter} reached"
        return u, int(it), *self._classify(p, u)

    def _classify(self, p: Problem, u: np.ndarray) -> tuple[str, str]:
        delivered = p.u0 + p.health * (u - p.u0)
        r = self.W_v * (self.model.value(p.x, delivered) - p.target)
        ref = self.W_v * (p.target - p.f0)
        at_bound = np.any(((u <= p.lower + 1e-9) | (u >= p.upper - 1e-9)) & p.free)
        if at_bound and float(r @ r) > 1e-6 * (1.0 + float(ref @ ref)):
            return "infeasible_demand", "converged; bounds prevent meeting the demand"
        return "optimal", "converged"

    # -- reference solver ------------------------------------------------------------------
    def _build_ipopt(self) -> None:
        import casadi as ca

        veh = self.vehicle
        n_u, n_v, n_x = veh.n_u, veh.n_v, veh.n_x
        un = ca.SX.sym("un", n_u)
        par = ca.SX.sym("p", n_x + n_v + 3 * n_u)
        x = par[:n_x]
        target = par[n_x:n_x + n_v]
        udn = par[n_x + n_v:n_x + n_v + n_u]
        u0 = par[n_x + n_v + n_u:n_x + n_v + 2 * n_u]
        h = par[n_x + n_v + 2 * n_u:]
        g = ca.DM(self.scale)
        delivered = u0 + h * (un * g - u0)
        f = veh.casadi_function("pseudo_control")(x, delivered)
        r = ca.DM(self.W_v) * (f - target)
        s = ca.DM(self.wus) * (un - udn)
        nlp = {"x": un, "p": par, "f": ca.dot(r, r) + ca.dot(s, s)}
        opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "calc_lam_p": False,
                "ipopt.tol": 1e-12, "ipopt.max_iter": 3000}
        self._nlp = ca.nlpsol("sqp_reference", "ipopt", nlp, opts)

    def _solve_ipopt(self, p: Problem, start: np.ndarray | None = None
                     ) -> tuple[np.ndarray, int, str, str]:
        g = self.scale
        par = np.concatenate([p.x, p.target, self.desired(p) / g, p.u0, p.health])
        x0 = p.u0 if start is None else start
        sol = self._nlp(x0=np.clip(x0 / g, p.lower / g, p.upper / g), p=par,
                        lbx=p.lower / g, ubx=p.upper / g)
        stats = self._nlp.stats()
        u = np.array(sol["x"]).ravel() * g
        it = int(stats.get("iter_count", 0))
        if not stats.get("success", False):
            return u, it, "max_iterations", f"ipopt: {stats.get('return_status')}"
        return u, it, *self._classify(p, u)
