"""Small dense linear-algebra kernels for the allocators, compiled with numba.

The allocation problems are tiny (at most 18 × 12), so plain loops beat LAPACK calls, whose
per-call overhead is larger than the work. Householder least squares serves the active-set
solver; the (modified) Cholesky factorisation serves the SQP Hessian and the minimum-norm
pseudo-inverse.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def householder_lstsq(a: np.ndarray, cols: np.ndarray, k: int, rhs: np.ndarray,
                      work: np.ndarray, y: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """Least-squares solution of ``a[:, cols[:k]] p = rhs`` by Householder QR.

    Args:
        a: Matrix, shape ``(m, n)``.
        cols: Column indices; the first ``k`` are used.
        k: Number of columns.
        rhs: Right-hand side, shape ``(m,)``.
        work: Scratch, shape ``(m, n)`` or larger.
        y: Scratch, shape ``(m,)``.
        out: Solution for the selected columns, shape ``(n,)`` (first ``k`` entries written).
    """
    m = a.shape[0]
    for j in range(k):
        c = cols[j]
        for i in range(m):
            work[i, j] = a[i, c]
    for i in range(m):
        y[i] = rhs[i]
    for j in range(k):
        norm = 0.0
        for i in range(j, m):
            norm += work[i, j] * work[i, j]
        norm = np.sqrt(norm)
        if norm == 0.0:
            continue
        alpha = -norm if work[j, j] >= 0 else norm
        v0 = work[j, j] - alpha
        # Householder vector v = (v0, work[j+1:, j]); H = I - 2 v vᵀ / vᵀv
        vtv = v0 * v0
        for i in range(j + 1, m):
            vtv += work[i, j] * work[i, j]
        if vtv == 0.0:
            continue
        for jj in range(j + 1, k):
            s = v0 * work[j, jj]
            for i in range(j + 1, m):
                s += work[i, j] * work[i, jj]
            s = 2.0 * s / vtv
            work[j, jj] -= s * v0
            for i in range(j + 1, m):
                work[i, jj] -= s * work[i, j]
        s = v0 * y[j]
        for i in range(j + 1, m):
            s += work[i, j] * y[i]
        s = 2.0 * s / vtv
        y[j] -= s * v0
        for i in range(j + 1, m):
            y[i] -= s * work[i, j]
        work[j, j] = alpha
    scale = 0.0
    for j in range(k):
        scale = max(scale, abs(work[j, j]))
    for j in range(k - 1, -1, -1):
        s = y[j]
        for jj in range(j + 1, k):
            s -= work[j, jj] * out[jj]
        d = work[j, j]
        out[j] = s / d if abs(d) > 1e-13 * scale else 0.0  # rank-deficient column: no move



@numba.njit(cache=True)
def modified_cholesky(h: np.ndarray, low: np.ndarray, delta: float) -> int:  # pragma: no cover
    """Cholesky factor of ``h`` with non-positive pivots replaced by ``max(|s|, δ)``.

    ``L Lᵀ = h + E`` with ``E`` diagonal and non-negative: where ``h`` is positive definite
    ``E = 0`` (the exact Newton step); along a direction of negative curvature the pivot takes
    its magnitude, so the step still descends with its natural scale instead of being swamped
    by a uniform shift.

    Returns:
        Number of modified pivots.
    """
    n = h.shape[0]
    modified = 0
    for j in range(n):
        s = h[j, j]
        for k in range(j):
            s -= low[j, k] * low[j, k]
        if not s > delta:
            s = max(abs(s), delta)
            modified += 1
        d = np.sqrt(s)
        low[j, j] = d
        for i in range(j + 1, n):
            t = h[i, j]
            for k in range(j):
                t -= low[i, k] * low[j, k]
            low[i, j] = t / d
        for i in range(j):
            low[i, j] = 0.0
    return modified


@numba.njit(cache=True)
def cholesky_solve(low: np.ndarray, rhs: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover
    """Solve ``L Lᵀ y = rhs`` for a lower-triangular factor ``L`` (forward, then backward)."""
    n = low.shape[0]
    for i in range(n):
        s = rhs[i]
        for k in range(i):
            s -= low[i, k] * out[k]
        out[i] = s / low[i, i]
    for i in range(n - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, n):
            s -= low[k, i] * out[k]
        out[i] = s / low[i, i]
