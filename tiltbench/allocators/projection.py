"""Demand projection: a few damped Gauss–Newton steps that make an answer meet the demand.

The distilled network (:mod:`tiltbench.allocators.neural`) lands near the teacher's solution,
but with seed 001's weights the eq. 9 cost is dominated by whatever demand the answer misses
(the quad-plane network misses by ``|W_v r|² ≈ 0.17`` at the median; the teacher by 4e-5).
Each projection step solves the linearised, bounded, damped least-squares problem

``min_δ ||W_v (f(x, u) + J δ − v_n)||² + ||γ_u^½ W_u δ||²``, ``lo ≤ u + δ ≤ hi``

in the teacher's normalised actuator units (seed 001 eq. 9 without the pull toward ``u_d``:
the network already chose the trade-off; the step only removes the residual with the smallest
weighted change). ``J`` is the compiled model's effectiveness at the iterate, the sub-problem
is solved by :func:`damped_step` (``n_v × n_v`` Cholesky solves in a primal–dual active set
over the box), and a step that does
not lower the residual is halved (at most 8 times; then the projection stops). It stops after
``steps`` steps, when the residual term is below ``rtol`` times the actuator term
``||γ_u^½ W_u (u − u_d)||²`` (it no longer matters to the cost), or when a step lowered the
residual by less than the share ``rtol`` (a demand the bounds do not allow). Every iterate
stays in the box.

Unlike a full SQP iteration this step ignores the curvature of ``f`` and the actuator term's
pull, so it stays in the basin (local minimum) the network picked instead of jumping between
them (see ``neural_refined``). With ``pull`` the damping acts on ``u + δ − u_d`` instead of
``δ`` and the line search on the whole eq. 9 cost: the Gauss–Newton step of seed 001 eq. 9,
right where ``u_d = u0`` (a minimum-change cost) and the curvature of ``f`` is small.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from tiltbench.allocators.activeset import active_set_lsq
from tiltbench.allocators.eq9 import actuator_term, merit_at
from tiltbench.allocators.linalg import cholesky_solve, modified_cholesky


class StepWork(NamedTuple):
    """Work arrays of :func:`damped_step` and :func:`bounded_damped_step` (:func:`step_work`).

    Attributes:
        aw: ``(n_v, n_u)``.
        m: ``(n_v, n_v)``.
        low: ``(n_v, n_v)``.
        y: ``(n_v,)``.
        rhs: ``(n_v,)``.
        a_s: ``(n_v + n_u, n_u)``, its lower block ``diag(wd)`` (the stacked problem).
        b_s: ``(n_v + n_u,)``, its lower block zero.
        ws: ``int64 (n_u,)``, the active set's working set.
    """

    aw: np.ndarray
    m: np.ndarray
    low: np.ndarray
    y: np.ndarray
    rhs: np.ndarray
    a_s: np.ndarray
    b_s: np.ndarray
    ws: np.ndarray


def step_work(n_v: int, n_u: int, wd: np.ndarray) -> StepWork:
    """Fresh :class:`StepWork` for damping weights ``wd`` ``(n_u,)``."""
    a_s = np.zeros((n_v + n_u, n_u))
    a_s[n_v:] = np.diag(wd)
    return StepWork(aw=np.empty((n_v, n_u)), m=np.zeros((n_v, n_v)), low=np.zeros((n_v, n_v)),
                    y=np.empty(n_v), rhs=np.empty(n_v), a_s=a_s, b_s=np.zeros(n_v + n_u),
                    ws=np.zeros(n_u, dtype=np.int64))


@numba.njit(cache=True)
def damped_step(a: np.ndarray, c: np.ndarray, wd: np.ndarray, lo_d: np.ndarray,
                hi_d: np.ndarray, step: np.ndarray, state: np.ndarray,
                w: StepWork) -> bool:  # pragma: no cover
    """``min_δ ||a δ − c||² + ||diag(wd) δ||²`` with ``lo_d ≤ δ ≤ hi_d`` (primal–dual active set).

    With the actuators not at a bound free, the minimiser is ``δ = D⁻² aᵀ (a D⁻² aᵀ + I)⁻¹ r``
    (``D = diag(wd)``, ``r`` the residual left by the fixed ones): one ``n_v × n_v`` Cholesky
    solve instead of a QR of the ``(n_v + n_u) × n_u`` stacked problem. Each round fixes the
    free actuators whose step leaves the box at the bound they cross; when none does, it
    releases the fixed ones whose multiplier has the wrong sign (the objective would fall by
    moving them inside). It stops at a KKT point — the box optimum, the problem being strictly
    convex — or after ``2 n_u + 2`` rounds.

    Args:
        a: Weighted effectiveness ``W_v J``, shape ``(n_v, n_u)``.
        c: Weighted residual ``W_v (v_n − f)``, shape ``(n_v,)``.
        wd: Damping weight per actuator, positive, ``(n_u,)``.
        lo_d: Lower step bound, ``(n_u,)``.
        hi_d: Upper step bound, ``(n_u,)`` (``lo_d = hi_d``: a held actuator).
        step: Output ``δ``, ``(n_u,)``.
        state: Output ``(n_u,)`` int: 0 free, −1 at the lower bound, +1 at the upper, 2 held.
        w: Work arrays (:class:`StepWork`; ``aw``, ``m``, ``low``, ``y``, ``rhs`` used here).

    Returns:
        True at a KKT point; False when the round cap stopped it (``step`` is feasible).
    """
    aw, m, low, y, rhs = w.aw, w.m, w.low, w.y, w.rhs
    n_v, n_u = a.shape
    for j in range(n_u):
        state[j] = 2 if lo_d[j] >= hi_d[j] else 0
        step[j] = lo_d[j] if state[j] == 2 else 0.0
        for i in range(n_v):
            aw[i, j] = a[i, j] / (wd[j] * wd[j])
    free = np.empty(n_u, dtype=np.int64)
    for _ in range(2 * n_u + 2):
        n_free = 0
        for j in range(n_u):
            if state[j] == 0:
                free[n_free] = j
                n_free += 1
        for i in range(n_v):
            s = c[i]
            for j in range(n_u):
                if state[j] != 0:
                    s -= a[i, j] * step[j]
            rhs[i] = s
            for k in range(i + 1):
                t = 1.0 if i == k else 0.0
                for q in range(n_free):
                    t += a[i, free[q]] * aw[k, free[q]]
                m[i, k] = t
        modified_cholesky(m, low, 1e-300)  # I + a D⁻² aᵀ: positive definite
        cholesky_solve(low, rhs, y)
        changed = False
        for j in range(n_u):
            if state[j] != 0:
                continue
            d = 0.0
            for i in range(n_v):
                d += aw[i, j] * y[i]
            if d < lo_d[j]:
                step[j], state[j], changed = lo_d[j], -1, True
            elif d > hi_d[j]:
                step[j], state[j], changed = hi_d[j], 1, True
            else:
                step[j] = d
        if changed:
            continue
        for i in range(n_v):  # y ← a δ − c, for the multipliers of the fixed actuators
            s = -c[i]
            for j in range(n_u):
                s += a[i, j] * step[j]
            y[i] = s
        for j in range(n_u):
            if state[j] == 1 or state[j] == -1:
                # ∂/∂δ_j of ½ the objective: not negative at the lower bound, not positive at
                # the upper one, or moving the actuator inside lowers the objective
                gj = wd[j] * wd[j] * step[j]
                for i in range(n_v):
                    gj += a[i, j] * y[i]
                tol = 1e-12 * (1.0 + abs(wd[j] * wd[j] * step[j]))
                if gj * state[j] > tol:
                    state[j], changed = 0, True
        if not changed:
            return True
    return False


@numba.njit(cache=True)
def bounded_damped_step(a, c, wd, lo_d, hi_d, step, state, w):  # pragma: no cover
    """:func:`damped_step`, with the active-set kernel where its rounds ran out.

    The stacked problem ``[a; D] δ ≈ [c; 0]`` then goes to
    :func:`tiltbench.allocators.activeset.active_set_lsq` (in ``w.a_s``, ``w.b_s``),
    warm-started from the last state (``w.ws``), so the step is always the exact bounded
    least-squares one. Returns whether the active set was needed.
    """
    if damped_step(a, c, wd, lo_d, hi_d, step, state, w):
        return False
    a_s, b_s, ws = w.a_s, w.b_s, w.ws
    n_v, n_u = a.shape
    for i in range(n_v):
        b_s[i] = c[i]
        for j in range(n_u):
            a_s[i, j] = a[i, j]
    for j in range(n_u):
        ws[j] = -1 if state[j] == 2 else state[j]  # a held actuator sits at its (one) bound
    active_set_lsq(a_s, b_s, lo_d, hi_d, step, ws, 100)
    return True


@numba.njit(cache=True)
def project(p, f0, u, steps, rtol, pull):  # pragma: no cover
    """Project ``u`` (overwritten) onto the demand; ``(steps taken, |W_v r|², infeasible)``.

    ``p``: the :class:`~tiltbench.allocators.eq9.Eq9` problem; ``f0`` ``(n_v,)`` the
    pseudo-control at ``u0``; at most ``steps`` steps, ``rtol`` and ``pull`` as in the
    module docstring. ``infeasible``: the residual is still above 1e-6 of
    ``1 + |W_v (v_n − f0)|²`` with a free actuator at a bound (the ``sqp`` allocator's test).
    """
    g, h, target, wv, wd = p.g, p.h, p.target, p.wv, p.wd
    lower, upper, ud = p.lower, p.upper, p.ud
    n_u, n_v = u.shape[0], target.shape[0]
    # one zeroed buffer cut into the work arrays: 23 allocations cost ~1.5 µs a call
    buf = np.zeros(10 * n_u + 4 * n_v + 3 * n_u * n_v + 2 * n_v * n_v
                   + (n_v + n_u) * (n_u + 1))
    o = 0
    un, o = buf[o:o + n_u], o + n_u
    lo_n, o = buf[o:o + n_u], o + n_u
    hi_n, o = buf[o:o + n_u], o + n_u
    udn, o = buf[o:o + n_u], o + n_u
    ubuf, o = buf[o:o + n_u], o + n_u
    lo_d, o = buf[o:o + n_u], o + n_u
    hi_d, o = buf[o:o + n_u], o + n_u
    step, o = buf[o:o + n_u], o + n_u
    trial, o = buf[o:o + n_u], o + n_u
    e, o = buf[o:o + n_u], o + n_u
    v, o = buf[o:o + n_v], o + n_v
    b, o = buf[o:o + n_v], o + n_v
    y, o = buf[o:o + n_v], o + n_v
    rhs, o = buf[o:o + n_v], o + n_v
    jt, o = buf[o:o + n_u * n_v].reshape((n_u, n_v)), o + n_u * n_v
    a, o = buf[o:o + n_v * n_u].reshape((n_v, n_u)), o + n_v * n_u
    aw, o = buf[o:o + n_v * n_u].reshape((n_v, n_u)), o + n_v * n_u
    m, o = buf[o:o + n_v * n_v].reshape((n_v, n_v)), o + n_v * n_v
    low, o = buf[o:o + n_v * n_v].reshape((n_v, n_v)), o + n_v * n_v
    a_s, o = buf[o:o + (n_v + n_u) * n_u].reshape((n_v + n_u, n_u)), o + (n_v + n_u) * n_u
    b_s = buf[o:o + n_v + n_u]
    ibuf = np.zeros(2 * n_u, dtype=np.int64)
    state, ws = ibuf[:n_u], ibuf[n_u:]
    w = StepWork(aw=aw, m=m, low=low, y=y, rhs=rhs, a_s=a_s, b_s=b_s, ws=ws)
    for j in range(n_u):
        a_s[n_v + j, j] = wd[j]
        udn[j] = ud[j] / g[j]
        lo_n[j] = lower[j] / g[j]
        hi_n[j] = upper[j] / g[j]
        un[j] = min(max(u[j] / g[j], lo_n[j]), hi_n[j])
    resid = merit_at(p, un, v, jt, ubuf)
    act = actuator_term(un, udn, wd)
    merit = resid + act if pull else resid  # what the line search lowers
    k = 0
    if np.isfinite(merit):
        for it in range(steps):
            for i in range(n_v):
                b[i] = wv[i] * (target[i] - v[i])
                for j in range(n_u):
                    a[i, j] = wv[i] * jt[j, i] * h[j] * g[j]
            for j in range(n_u):
                # with the pull, δ = e + δ' and the damping acts on δ' (e = u_d − u)
                e[j] = udn[j] - un[j] if pull else 0.0
                lo_d[j] = lo_n[j] - un[j] - e[j]
                hi_d[j] = hi_n[j] - un[j] - e[j]
            for i in range(n_v):
                for j in range(n_u):
                    b[i] -= a[i, j] * e[j]
            bounded_damped_step(a, b, wd, lo_d, hi_d, step, state, w)
            for j in range(n_u):
                step[j] += e[j]
            alpha = 1.0
            accepted = False
            new, new_resid, new_act = merit, resid, act
            for _ in range(9):
                for j in range(n_u):
                    trial[j] = min(max(un[j] + alpha * step[j], lo_n[j]), hi_n[j])
                new_resid = merit_at(p, trial, v, jt, ubuf)
                new_act = actuator_term(trial, udn, wd)
                new = new_resid + new_act if pull else new_resid
                if np.isfinite(new) and new < merit:
                    accepted = True
                    break
                alpha *= 0.5
            if not accepted:
                break
            k = it + 1
            for j in range(n_u):
                un[j] = trial[j]
            stalled = new > (1.0 - rtol) * merit
            merit, resid, act = new, new_resid, new_act
            if (not pull and resid <= rtol * act) or stalled:
                break
    ref = 1.0
    for i in range(n_v):
        r = wv[i] * (target[i] - f0[i])
        ref += r * r
    at_bound = False
    for j in range(n_u):
        u[j] = un[j] * g[j]
        if lower[j] < upper[j] and (u[j] <= lower[j] + 1e-9 * g[j]
                                    or u[j] >= upper[j] - 1e-9 * g[j]):
            at_bound = True
    return k, resid, at_bound and resid > 1e-6 * ref
