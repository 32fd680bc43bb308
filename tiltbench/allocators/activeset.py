"""Active-set solver for bounded least squares, compiled with numba.

Solves ``min ||A u − b||²`` subject to ``lo ≤ u ≤ hi`` by the primal active-set method of
Härkegård (CDC 2002, the method seed 001 §2.2 uses for its WLS allocator): keep a working set of
actuators fixed at a bound, solve the equality-constrained least-squares problem on the free
ones, step to the first bound that blocks, drop the constraint whose Lagrange multiplier has the
wrong sign, and stop when none has. Every iterate is feasible. The least-squares sub-problems
are solved by Householder QR on the free columns, so the conditioning is that of ``A``, not of
``AᵀA``.

The working set is passed in and out, so a caller can warm-start from the previous solution's
active set (seed 001 runs the solver at every control step from the current actuators).

This is the only implementation of the algorithm: :func:`tiltbench.allocators.wls.solve_wls`,
the ``wls``/``wls_local`` allocators and the sub-problems of the ``sqp`` allocator all call it.
"""

from __future__ import annotations

import numba
import numpy as np

from tiltbench.allocators.linalg import householder_lstsq

OPTIMAL = 0
MAX_ITERATIONS = 1


@numba.njit(cache=True)
def _residual(a: np.ndarray, b: np.ndarray, u: np.ndarray,
              r: np.ndarray) -> None:  # pragma: no cover
    """``r = b − a u`` without temporaries (BLAS calls cost more than the work here)."""
    m, n = a.shape
    for j in range(m):
        s = b[j]
        for i in range(n):
            s -= a[j, i] * u[i]
        r[j] = s


@numba.njit(cache=True)
def active_set_lsq(a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                   u: np.ndarray, ws: np.ndarray, max_iter: int) -> tuple:  # pragma: no cover
    """Bounded least squares ``min ||a u − b||², lo ≤ u ≤ hi`` from a warm start.

    Args:
        a: Matrix, shape ``(m, n)`` with ``m ≥ n`` for a unique solution.
        b: Right-hand side, shape ``(m,)``.
        lo: Lower bounds, shape ``(n,)``.
        hi: Upper bounds, shape ``(n,)`` (``lo ≤ hi``).
        u: Start point, shape ``(n,)``; overwritten with the solution.
        ws: Working set, shape ``(n,)`` int: -1 at lower, +1 at upper, 0 free; overwritten.
        max_iter: Iteration cap.

    Returns:
        ``(iterations, status)`` with status :data:`OPTIMAL` or :data:`MAX_ITERATIONS`.
    """
    m, n = a.shape
    for i in range(n):
        if lo[i] >= hi[i]:
            ws[i] = -1
            u[i] = lo[i]
        elif ws[i] == -1:
            u[i] = lo[i]
        elif ws[i] == 1:
            u[i] = hi[i]
        else:
            u[i] = min(max(u[i], lo[i]), hi[i])
    r = np.empty(m)
    g = np.empty(n)
    _residual(a, b, u, r)
    cols = np.empty(n, dtype=np.int64)
    p = np.zeros(n)
    step = np.zeros(n)
    work = np.empty((m, n))
    y = np.empty(m)
    tol = 1e-12
    for it in range(max_iter):
        k = 0
        for i in range(n):
            if ws[i] == 0:
                cols[k] = i
                k += 1
        for i in range(n):
            step[i] = 0.0
        if k > 0:
            householder_lstsq(a, cols, k, r, work, y, p)
            for j in range(k):
                step[cols[j]] = p[j]
        # largest feasible fraction of the step
        alpha = 1.0
        block = -1
        for j in range(k):
            i = cols[j]
            if step[i] > 0.0 and u[i] + step[i] > hi[i]:
                t = (hi[i] - u[i]) / step[i]
                if t < alpha:
                    alpha, block = t, i
            elif step[i] < 0.0 and u[i] + step[i] < lo[i]:
                t = (lo[i] - u[i]) / step[i]
                if t < alpha:
                    alpha, block = t, i
        if block < 0:
            for i in range(n):
                u[i] += step[i]
            _residual(a, b, u, r)
            for i in range(n):  # g = aᵀ r = −∇ of ½||a u − b||²
                s = 0.0
                for j in range(m):
                    s += a[j, i] * r[j]
                g[i] = s
            worst, drop = 0.0, -1
            gscale = 0.0
            for i in range(n):
                gscale = max(gscale, abs(g[i]))
            for i in range(n):
                if ws[i] != 0 and lo[i] < hi[i]:
                    lam = ws[i] * g[i]  # must be ≥ 0 at the optimum
                    if lam < worst and lam < -tol * (1.0 + gscale):
                        worst, drop = lam, i
            if drop < 0:
                return it + 1, OPTIMAL
            ws[drop] = 0
        else:
            for i in range(n):
                u[i] += alpha * step[i]
            if step[block] > 0:
                ws[block] = 1
                u[block] = hi[block]
            else:
                ws[block] = -1
                u[block] = lo[block]
            _residual(a, b, u, r)
    return max_iter, MAX_ITERATIONS


@numba.njit(cache=True)
def initial_working_set(u: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Working set of a start point: actuators at a bound are active there (upper first)."""
    ws = np.zeros(u.shape[0], dtype=np.int64)
    for j in range(u.shape[0]):
        if u[j] >= hi[j]:
            ws[j] = 1
        elif u[j] <= lo[j]:
            ws[j] = -1
    return ws
