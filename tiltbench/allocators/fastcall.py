"""The compiled single-sample path around every solver: problem build and result, one call each.

:meth:`~tiltbench.allocators.base.Allocator.allocate` for one demand spends most of its time
outside the solver: checking the inputs, clipping ``u0``, evaluating ``f(x, u0)`` and the
effectiveness, intersecting the position, rate and health bounds, and afterwards clipping the
answer, evaluating what it achieves and judging the residual. In Python that was about 20 µs
per call (``allocate()`` minus ``solve_time``, ``benchmarks/bench_neural.py``; about 13 µs
with these kernels) against a few µs of solver for the linear allocators. Here each half is
one numba kernel bound to the vehicle's compiled model:

- :func:`prepare_kernel` — the checks of :func:`tiltbench.allocators.problem.build_problem`
  (every value finite, health in [0, 1]), the clipped ``u0``, ``f0``, ``B0``, the INDI target,
  and the effective bounds (seed 002 eq. 5, failed actuators held, held actuators pinned);
  it returns an error code instead of raising, and the caller then runs the Python builder,
  which raises the ``ValueError`` naming the argument;
- :func:`finish_kernel` — clip, delivered actuators (health), saturation flags, achieved
  pseudo-control through the nonlinear model, residual, and whether the demand is met.

Inputs of another type or shape (lists, float32, wrong lengths) take the Python path, so the
checks and their messages are the same on both.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

from tiltbench.vehicles.compiled import FastModel, numba_functions

ERRORS = ("", "v", "x", "u0", "health", "health", "ydot0", "u_prev")
"""Argument named by each error code of the prepare kernel (0: none)."""

_PREPARE: dict[Any, Any] = {}
_FINISH: dict[Any, Any] = {}


def _key(model: FastModel) -> Any:
    return model.function_pointer or id(model)


def prepare_kernel(model: FastModel) -> Any:
    """``prepare(v, x, u0, health, ydot0, u_prev, flags, lower, upper, rate, dt, held)``.

    ``flags``: bit 0 health given, bit 1 ``ydot0`` given, bit 2 ``u_prev`` given (the array
    passed otherwise is ignored); ``dt <= 0``: no rate box. Returns ``(code, ub, f0, jac0,
    target, lo, hi)``; ``code`` 0, or an index of :data:`ERRORS`.
    """
    key = _key(model)
    if key not in _PREPARE:
        evaluate = numba_functions(model)[0]

        @numba.njit
        def prepare(v, x, u0, health, ydot0, u_prev, flags, lower, upper, rate, dt,
                    held):  # pragma: no cover
            n_v, n_u = v.shape[0], u0.shape[0]
            ub = np.empty(n_u)
            f0 = np.empty(n_v)
            jt = np.empty((n_u, n_v))
            jac = np.empty((n_v, n_u))
            target = np.empty(n_v)
            lo = np.empty(n_u)
            hi = np.empty(n_u)
            for i in range(n_v):
                if not np.isfinite(v[i]):
                    return 1, ub, f0, jac, target, lo, hi
            for i in range(x.shape[0]):
                if not np.isfinite(x[i]):
                    return 2, ub, f0, jac, target, lo, hi
            for j in range(n_u):
                if not np.isfinite(u0[j]):
                    return 3, ub, f0, jac, target, lo, hi
                if flags & 1:
                    if not np.isfinite(health[j]):
                        return 4, ub, f0, jac, target, lo, hi
                    if health[j] < 0.0 or health[j] > 1.0:
                        return 5, ub, f0, jac, target, lo, hi
                if flags & 4 and not np.isfinite(u_prev[j]):
                    return 7, ub, f0, jac, target, lo, hi
                ub[j] = min(max(u0[j], lower[j]), upper[j])
            if flags & 2:
                for i in range(n_v):
                    if not np.isfinite(ydot0[i]):
                        return 6, ub, f0, jac, target, lo, hi
            evaluate(x, ub, f0, jt)
            for i in range(n_v):
                target[i] = v[i] - ydot0[i] + f0[i] if flags & 2 else v[i]
                for j in range(n_u):
                    jac[i, j] = jt[j, i]
            for j in range(n_u):
                a, b = lower[j], upper[j]
                base = u_prev[j] if flags & 4 else ub[j]
                if dt > 0:
                    step = rate[j] * dt
                    a = min(max(max(a, base - step), lower[j]), upper[j])
                    b = min(max(min(b, base + step), lower[j]), upper[j])
                if flags & 1 and health[j] <= 0.0:
                    a = b = min(max(ub[j], a), b)
                if held[j]:
                    a = b = ub[j]
                lo[j] = a
                hi[j] = b
            return 0, ub, f0, jac, target, lo, hi

        _PREPARE[key] = prepare
    return _PREPARE[key]


def finish_kernel(model: FastModel) -> Any:
    """``finish(u, lo, hi, u0, health, tol, x, target, v_tol)``.

    Returns ``(us, delivered, saturated, achieved, residual, met)``: ``us`` the answer
    clipped to ``[lo, hi]``, ``delivered = u0 + health (us − u0)``, ``saturated`` an actuator
    at a bound (within ``tol``) or clipped, ``achieved = f(x, delivered)``, ``residual =
    achieved − target`` and ``met`` whether every ``|residual_i| <= v_tol_i``.
    """
    key = _key(model)
    if key not in _FINISH:
        evaluate = numba_functions(model)[0]

        @numba.njit
        def finish(u, lo, hi, u0, health, tol, x, target, v_tol):  # pragma: no cover
            n_u, n_v = u.shape[0], target.shape[0]
            us = np.empty(n_u)
            delivered = np.empty(n_u)
            sat = np.zeros(n_u, dtype=np.bool_)
            for j in range(n_u):
                c = min(max(u[j], lo[j]), hi[j])
                us[j] = c
                delivered[j] = u0[j] + health[j] * (c - u0[j])
                at = (c <= lo[j] + tol[j] or c >= hi[j] - tol[j]) and hi[j] > lo[j]
                sat[j] = at or u[j] < lo[j] or u[j] > hi[j]
            achieved = np.empty(n_v)
            jt = np.empty((n_u, n_v))
            evaluate(x, delivered, achieved, jt)
            residual = np.empty(n_v)
            met = True
            for i in range(n_v):
                residual[i] = achieved[i] - target[i]
                if not abs(residual[i]) <= v_tol[i]:
                    met = False
            return us, delivered, sat, achieved, residual, met

        _FINISH[key] = finish
    return _FINISH[key]
