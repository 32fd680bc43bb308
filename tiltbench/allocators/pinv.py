"""Pseudo-inverse allocators: PIU (seed 001 eq. 7), weighted and redistributed pseudo-inverse.

All work on the linearisation at ``(x0, u0)`` in the normalised coordinates of seed 001 eq. 25,
so that each actuator's travel is 2 and a plain pseudo-inverse does not favour the actuators with
large physical units.
"""

from __future__ import annotations

from typing import ClassVar, NamedTuple

import numba
import numpy as np

from tiltbench.allocators.base import WeightedAllocator, register, unconstrained_message
from tiltbench.allocators.linalg import cholesky_solve, modified_cholesky
from tiltbench.allocators.problem import Problem
from tiltbench.allocators.result import STATUSES
from tiltbench.allocators.rows import OPTIMAL, SATURATED, _outside

INFEASIBLE = STATUSES.index("infeasible_demand")
_INSIDE = "exact solution inside the bounds"
"""The message of an answer inside the bounds (``_solve`` and the row solve alike)."""


@numba.njit(cache=True)
def min_norm_core(B: np.ndarray, dv: np.ndarray, w: np.ndarray, du_d: np.ndarray,
                  out: np.ndarray) -> None:  # pragma: no cover
    """``out = du_d + W⁻¹ B_wᵀ (B_w B_wᵀ + εI)⁻¹ (dv − B du_d)`` with ``B_w = B W⁻¹``.

    The weighted minimum-norm solution of ``B du = dv`` (the pseudo-inverse for ``w = 1``),
    through a Cholesky factorisation of the small ``n_v × n_v`` Gram matrix, regularised by
    ``ε = 1e-12 · trace``: directions whose singular value is below about 1e-6 of the largest
    are not used (the pseudo-inverse's rank cut-off), so rank-deficient ``B`` is handled.
    """
    n_v, n_u = B.shape
    bw = np.empty((n_v, n_u))
    r = np.empty(n_v)
    for i in range(n_v):
        s = dv[i]
        for j in range(n_u):
            bw[i, j] = B[i, j] / w[j]
            s -= B[i, j] * du_d[j]
        r[i] = s
    gram = np.empty((n_v, n_v))
    tr = 0.0
    for i in range(n_v):
        for k in range(i + 1):
            s = 0.0
            for j in range(n_u):
                s += bw[i, j] * bw[k, j]
            gram[i, k] = s
            gram[k, i] = s
        tr += gram[i, i]
    if not tr > 1e-200:  # no actuator has any effect: the desired point is the answer
        for j in range(n_u):
            out[j] = du_d[j]
        return
    eps = 1e-12 * tr
    for i in range(n_v):
        gram[i, i] += eps
    low = np.zeros((n_v, n_v))
    modified_cholesky(gram, low, eps)
    y = np.empty(n_v)
    cholesky_solve(low, r, y)
    for j in range(n_u):
        s = 0.0
        for i in range(n_v):
            s += bw[i, j] * y[i]
        out[j] = du_d[j] + s / w[j]


class LinearParams(NamedTuple):
    """The configuration of :func:`min_norm_row` and :func:`rpi_row`, built by keyword.

    Attributes:
        g: Normalising scale per actuator (seed 001 eq. 25), ``(n_u,)``.
        w: Actuator weights, ``(n_u,)``.
        ud: Preferred actuators ``u_d``, ``(n_u,)`` (read only where ``has_ud``).
        has_ud: False: the preferred actuators are the row's ``u0``.
    """

    g: np.ndarray
    w: np.ndarray
    ud: np.ndarray
    has_ud: bool


@numba.njit(cache=True)
def min_norm_row(jac, target, f0, lo, hi, u0, health, x, state, init,
                 params):  # pragma: no cover
    """The weighted minimum-norm change meeting the linearised demand (``piu``, ``wpi``).

    ``params``: :class:`LinearParams`. In the normalised increments of seed 001
    eq. 25 around ``u0``, failed and fixed actuators removed, then denormalised; bounds
    only judged (``saturated``), as ``_LinearisedAllocator._min_norm``. Returns ``(u, 1,
    code, actuators out of bounds)``.
    """
    g, w, ud, has_ud = params.g, params.w, params.ud, params.has_ud
    n_v, n_u = jac.shape
    bn = np.empty((n_v, n_u))
    dud = np.empty(n_u)
    u0n = np.empty(n_u)
    for j in range(n_u):
        free = hi[j] > lo[j]
        hg = health[j] * g[j]
        for i in range(n_v):
            bn[i, j] = jac[i, j] * hg if free else 0.0
        u0n[j] = u0[j] / g[j]
        dud[j] = ((ud[j] if has_ud else u0[j]) / g[j] - u0n[j]) if free else 0.0
    dv = np.empty(n_v)
    for i in range(n_v):
        dv[i] = target[i] - f0[i]
    du = np.empty(n_u)
    min_norm_core(bn, dv, w, dud, du)
    u = np.empty(n_u)
    for j in range(n_u):
        u[j] = (u0n[j] + (du[j] if hi[j] > lo[j] else 0.0)) * g[j]
    out = _outside(u, lo, hi)
    return u, 1, SATURATED if out else OPTIMAL, out


def solve_piu(B: np.ndarray, dv: np.ndarray, du_d: np.ndarray) -> np.ndarray:
    """Seed 001 eq. 7 for an increment: ``du = du_d + B⁺ (dv − B du_d)``.

    The minimum-norm change from the desired point that meets ``B du = dv`` exactly (least
    squares when ``B`` is rank-deficient), with no bounds: :func:`solve_wpi` with unit weights.

    Args:
        B: Effectiveness, shape ``(n_v, n_u)``.
        dv: Demanded pseudo-control increment, shape ``(n_v,)``.
        du_d: Desired actuator increment ``u_d − u0``, shape ``(n_u,)``.
    """
    return solve_wpi(B, dv, np.ones(np.shape(B)[1]), du_d)


class _LinearisedAllocator(WeightedAllocator):
    """Shared set-up: normalised, health-weighted effectiveness and increments."""

    def _min_norm(self, p: Problem, w: np.ndarray) -> tuple[np.ndarray, int, str, str]:
        """Weighted minimum-norm change meeting the linearised demand, then clipped."""
        bn, dv, dud, _, _ = self._linearise(p)
        du = solve_wpi(bn, dv, w, np.where(p.free, dud, 0.0))
        du[~p.free] = 0.0
        u = (p.u0 / self.scale + du) * self.scale
        return self._unconstrained_result(p, u, inside=_INSIDE)

    def _linearise(self, p: Problem) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                               np.ndarray]:
        """``(B_n, dv, du_d_n, lo_n, hi_n)`` in normalised increments around ``u0``."""
        jac = self._jacobian(p)
        g = self.scale
        bn = jac * (p.health * g)[None, :]
        bn[:, ~p.free] = 0.0  # failed or pinned actuators cannot help
        u0n = p.u0 / g
        return (bn, p.target - p.f0, self.desired(p) / g - u0n, p.lower / g - u0n,
                p.upper / g - u0n)


    def row_message(self, status: str, iterations: int, detail: int) -> str:
        return unconstrained_message(status, detail, _INSIDE)

    def _row_params(self, w: np.ndarray) -> tuple:
        ud = np.zeros(self.vehicle.n_u) if self.u_d is None else self.u_d
        return min_norm_row, LinearParams(g=np.ascontiguousarray(self.scale, dtype=float),
                                          w=np.ascontiguousarray(w, dtype=float), ud=ud,
                                          has_ud=self.u_d is not None)


@register
class PIUAllocator(_LinearisedAllocator):
    """Pseudo-inverse unconstrained (PIU), seed 001 eq. 7.

    ``u = u_d + B⁺ (v − ẏ0 + B (u0 − u_d))``; bounds are ignored while solving, then the
    solution is clipped: the status is ``saturated`` and ``saturated`` flags the clipped
    actuators when it left them (seed 001 Eq. 16: PIU asks for 1161 rad/s).
    """

    name: ClassVar[str] = "piu"

    def row_solver(self) -> tuple | None:
        return self._row_params(np.ones(self.vehicle.n_u)) if type(self) is PIUAllocator \
            else None

    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        return self._min_norm(p, np.ones(self.vehicle.n_u))


def solve_wpi(B: np.ndarray, dv: np.ndarray, w: np.ndarray, du_d: np.ndarray) -> np.ndarray:
    """Weighted pseudo-inverse: ``min ||W (du − du_d)||`` subject to ``B du = dv``.

    Args:
        B: Effectiveness, shape ``(n_v, n_u)``.
        dv: Demanded increment, shape ``(n_v,)``.
        w: Positive actuator weights, shape ``(n_u,)``.
        du_d: Desired increment, shape ``(n_u,)``.
    """
    out = np.empty(B.shape[1])
    min_norm_core(np.ascontiguousarray(B, dtype=np.float64), np.asarray(dv, np.float64),
                  np.asarray(w, np.float64), np.asarray(du_d, np.float64), out)
    return out


@register
class WPIAllocator(_LinearisedAllocator):
    """Weighted pseudo-inverse with the actuator weights ``W_u``; bounds applied by clipping."""

    name: ClassVar[str] = "wpi"

    def row_solver(self) -> tuple | None:
        return self._row_params(self.W_u_floored) if type(self) is WPIAllocator else None

    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        return self._min_norm(p, self.W_u_floored)


@numba.njit(cache=True)
def rpi_core(B: np.ndarray, dv: np.ndarray, w: np.ndarray, du_d: np.ndarray, lo: np.ndarray,
             hi: np.ndarray, du: np.ndarray) -> tuple[int, bool]:  # pragma: no cover
    """:func:`solve_rpi` compiled: ``du`` receives the increment; returns ``(it, met)``."""
    n_v, n_u = B.shape
    free = np.empty(n_u, dtype=np.bool_)
    dud = np.empty(n_u)
    for j in range(n_u):
        free[j] = hi[j] > lo[j]
        du[j] = 0.0 if free[j] else lo[j]
        dud[j] = min(max(du_d[j], lo[j]), hi[j])
    it = 0
    for k in range(1, n_u + 2):
        it = k
        idx = np.flatnonzero(free)
        nf = idx.shape[0]
        if nf == 0:
            break
        bf = np.empty((n_v, nf))
        rest = dv.copy()
        for i in range(n_v):
            for c in range(nf):
                bf[i, c] = B[i, idx[c]]
            for j in range(n_u):
                if not free[j]:
                    rest[i] -= B[i, j] * du[j]
        trial = np.empty(nf)
        min_norm_core(bf, rest, w[idx], dud[idx], trial)
        violated = False
        for c in range(nf):
            j = idx[c]
            t = trial[c]
            if t < lo[j] - 1e-12 or t > hi[j] + 1e-12:
                violated = True
                free[j] = False  # fixed at its bound from the next pass on
            du[j] = min(max(t, lo[j]), hi[j])
        if not violated:
            break
    miss = 0.0
    size = 0.0
    for i in range(n_v):
        s = -dv[i]
        for j in range(n_u):
            s += B[i, j] * du[j]
        miss += s * s
        size += dv[i] * dv[i]
    return it, np.sqrt(miss) <= 1e-8 * (1.0 + np.sqrt(size))


def solve_rpi(B: np.ndarray, dv: np.ndarray, w: np.ndarray, du_d: np.ndarray, lo: np.ndarray,
              hi: np.ndarray) -> tuple[np.ndarray, int, bool]:
    """Redistributed pseudo-inverse (cascaded generalised inverse).

    Solve the weighted pseudo-inverse on the free actuators; those that violate a bound are
    fixed at it, their effect is removed from the demand, and the rest is redistributed over
    the remaining actuators, until nothing violates or no actuator is left (compiled:
    :func:`rpi_core`).

    Args:
        B: Effectiveness, shape ``(n_v, n_u)``.
        dv: Demanded increment, shape ``(n_v,)``.
        w: Positive weights, shape ``(n_u,)``.
        du_d: Desired increment, shape ``(n_u,)``.
        lo: Lower increment bounds, shape ``(n_u,)``.
        hi: Upper increment bounds, shape ``(n_u,)``.

    Returns:
        ``(du, iterations, met)`` with ``met`` False when the demand could not be met.
    """
    du = np.empty(np.shape(B)[1])
    f64 = np.float64
    it, met = rpi_core(np.ascontiguousarray(B, dtype=f64), np.ascontiguousarray(dv, f64),
                       np.ascontiguousarray(w, f64), np.ascontiguousarray(du_d, f64),
                       np.ascontiguousarray(lo, f64), np.ascontiguousarray(hi, f64), du)
    return du, int(it), bool(met)


@numba.njit(cache=True)
def rpi_row(jac, target, f0, lo, hi, u0, health, x, state, init, params):  # pragma: no cover
    """:meth:`RPIAllocator._solve` of one row (``params`` as :func:`min_norm_row`'s)."""
    g, w, ud, has_ud = params.g, params.w, params.ud, params.has_ud
    n_v, n_u = jac.shape
    bn = np.empty((n_v, n_u))
    dud = np.empty(n_u)
    lo_n = np.empty(n_u)
    hi_n = np.empty(n_u)
    for j in range(n_u):  # _LinearisedAllocator._linearise
        free = hi[j] > lo[j]
        hg = health[j] * g[j]
        for i in range(n_v):
            bn[i, j] = jac[i, j] * hg if free else 0.0
        u0n = u0[j] / g[j]
        dud[j] = (ud[j] if has_ud else u0[j]) / g[j] - u0n
        lo_n[j] = lo[j] / g[j] - u0n
        hi_n[j] = hi[j] / g[j] - u0n
    dv = target - f0
    du = np.empty(n_u)
    it, met = rpi_core(bn, dv, w, dud, lo_n, hi_n, du)
    u = (u0 / g + du) * g
    return u, it, OPTIMAL if met else INFEASIBLE, 0


@register
class RPIAllocator(_LinearisedAllocator):
    """Redistributed pseudo-inverse / cascaded generalised inverse (seed 001 ref. [6])."""

    name: ClassVar[str] = "rpi"

    def row_solver(self) -> tuple | None:
        if type(self) is not RPIAllocator:
            return None
        return rpi_row, self._row_params(self.W_u_floored)[1]

    def row_message(self, status: str, iterations: int, detail: int) -> str:
        if status == "infeasible_demand":
            return "demand left after redistributing to all actuators"
        return "demand met inside the bounds"

    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        bn, dv, dud, lo, hi = self._linearise(p)
        du, it, met = solve_rpi(bn, dv, self.W_u_floored, dud, lo, hi)
        u = (p.u0 / self.scale + du) * self.scale
        if not met:
            return u, it, "infeasible_demand", "demand left after redistributing to all actuators"
        return u, it, "optimal", "demand met inside the bounds"
