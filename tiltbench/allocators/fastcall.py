"""The one compiled implementation of ``allocate()``: :func:`row`, for a sample or a batch.

:meth:`~tiltbench.allocators.base.Allocator.allocate` for one demand spends most of its time
outside a linear allocator's solver: checking the inputs, clipping ``u0``, evaluating
``f(x, u0)`` and the effectiveness, intersecting the position, rate and health bounds, and
afterwards clipping the answer, evaluating what it achieves and judging the residual
(``allocate()`` minus ``solve_time`` in ``benchmarks/bench_overhead.py``). :func:`row` does
all of it around the allocator's compiled row solve, in one numba call that receives the
vehicle's compiled model as data (its :attr:`~tiltbench.vehicles.compiled.FastModel.handle`),
so numba caches it on disk. Its pieces:

- :func:`prepare_into` — the checks of :func:`tiltbench.allocators.problem.build_problem`
  (every value finite, health in [0, 1]), the clipped ``u0``, ``f0``, ``B0``, the INDI target,
  and the effective bounds (seed 002 eq. 5, failed actuators held, held actuators pinned);
  it returns an error code instead of raising, and the caller then runs the Python builder,
  which raises the ``ValueError`` naming the argument;
- :func:`settle_into` — a non-finite answer becomes ``failed``, then :func:`finish_into`
  (clip, delivered actuators, saturation flags, achieved pseudo-control through the
  nonlinear model, residual) and the status judgement.

:func:`one` runs :func:`row` for a single call, :func:`rows` for every row of a batch, and
:class:`FusedCall` is the Python side of both. The Python path of allocators without a row
solve (``qp``, ``edms``) uses :func:`prepare` and :func:`finish`, the same kernels into fresh
arrays.

What the kernels read travels in named tuples, read by field name and built by keyword: the
allocator's part of every call (:class:`Contract`: its row solve, that solve's configuration,
the clock and the :class:`Limits`), one call's inputs (:class:`Sample`), the problem posed to
the solve (:class:`Posed`) and what is made of its answer (:class:`Answer`). Only :func:`one`,
the boundary from Python, takes ``allocate()``'s vectors one by one.
"""

from __future__ import annotations

import ctypes
import math
import os
import time
from typing import Any, NamedTuple

import numba
import numpy as np
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

from tiltbench.allocators.problem import (
    _control_step,
    build_problem,
    call_bounds,
    sample_rows,
)
from tiltbench.allocators.result import STATUSES, BatchResult, PackedResult, _layout
from tiltbench.kernels import Kernel, call
from tiltbench.vehicles.compiled import model_eval

ERRORS = ("", "v", "x", "u0", "health", "health", "ydot0", "u_prev")
"""Argument named by each error code of the prepare kernel (0: none)."""


@numba.njit(cache=True)
def _met(residual, tol):  # pragma: no cover
    """Whether ``|residual_i| <= tol_i`` for every channel (a NaN is not met)."""
    for i in range(residual.shape[0]):
        if not abs(residual[i]) <= tol[i]:
            return False
    return True


@numba.njit(cache=True)
def _reducible(jac, residual, tol, u, lower, upper, health, utol):  # pragma: no cover
    """Actuators that could still reduce ``½ Σ (r_i / tol_i)²`` to first order.

    An actuator counts when it is free (``upper > lower``, health > 0), the descent direction
    ``−h_j ∂/∂u_j`` is not blocked by the bound it sits on, and its gradient is at least 1e-6
    of the largest possible over its half-travel.
    """
    n_v, n_u = jac.shape
    g = np.zeros(n_u)
    total = 0.0
    for i in range(n_v):
        w = residual[i] / (tol[i] * tol[i])
        total += (residual[i] / tol[i]) ** 2
        for j in range(n_u):
            g[j] += jac[i, j] * w
    count = 0
    for j in range(n_u):
        if not (upper[j] > lower[j]) or health[j] <= 0.0:
            continue
        gj = health[j] * g[j]
        half = 0.5 * (upper[j] - lower[j])
        if abs(gj) * half <= 1e-6 * total:
            continue
        if gj > 0.0 and u[j] <= lower[j] + utol[j]:
            continue
        if gj < 0.0 and u[j] >= upper[j] - utol[j]:
            continue
        count += 1
    return count


def given_flags(health: Any, ydot0: Any, u_prev: Any) -> int:
    """:class:`Sample`'s ``flags``: bit 0 ``health``, bit 1 ``ydot0``, bit 2 ``u_prev`` given."""
    return (health is not None) | (ydot0 is not None) << 1 | (u_prev is not None) << 2


class Limits(NamedTuple):
    """An allocator's model, bounds and tolerances, as the compiled ``allocate()`` reads them.

    Attributes:
        model: The vehicle's :attr:`~tiltbench.vehicles.compiled.FastModel.handle`.
        lower: Position lower limits, ``(n_u,)``.
        upper: Position upper limits, ``(n_u,)``.
        rate: Rate limits [unit/s], ``(n_u,)``.
        held: True where an actuator is held at ``u0``, ``bool (n_u,)``.
        tol: Saturation tolerance per actuator, ``(n_u,)``.
        v_tol: Residual tolerance per pseudo-control channel, ``(n_v,)``.
    """

    model: tuple[int, int]
    lower: np.ndarray
    upper: np.ndarray
    rate: np.ndarray
    held: np.ndarray
    tol: np.ndarray
    v_tol: np.ndarray


def limits_of(alloc: Any) -> Limits:
    """The :class:`Limits` of an allocator (C-contiguous copies of its arrays)."""
    f = np.ascontiguousarray
    return Limits(model=alloc.model.handle, lower=f(alloc.lower, dtype=np.float64),
                  upper=f(alloc.upper, dtype=np.float64), rate=f(alloc._rate, dtype=np.float64),
                  held=f(alloc.held, dtype=np.bool_), tol=f(alloc._tol, dtype=np.float64),
                  v_tol=f(alloc._v_tol, dtype=np.float64))


class Sample(NamedTuple):
    """One call's inputs (``allocate()``'s arguments, checked by :func:`prepare_into`).

    Attributes:
        v: Demand, ``(n_v,)``.
        x: State, ``(n_x,)``.
        u0: Current actuators, ``(n_u,)``.
        health: Effectiveness factors in [0, 1], ``(n_u,)`` (read where ``flags`` bit 0).
        ydot0: Measured pseudo-control, ``(n_v,)`` (read where bit 1: the INDI target).
        u_prev: Previous commands, ``(n_u,)`` (read where bit 2: the rate box's centre).
        flags: :func:`given_flags`.
        dt: The control step [s]; ``<= 0``: no rate box.
    """

    v: np.ndarray
    x: np.ndarray
    u0: np.ndarray
    health: np.ndarray
    ydot0: np.ndarray
    u_prev: np.ndarray
    flags: int
    dt: float


class Posed(NamedTuple):
    """The problem :func:`prepare_into` poses for the row solve (arrays it writes).

    Attributes:
        u0: ``u0`` clipped to the position bounds, ``(n_u,)``.
        f0: ``f(x, u0)``, ``(n_v,)``.
        jac: The effectiveness there, ``(n_v, n_u)``.
        target: The demand the solve meets (INDI: ``v − ẏ0 + f0``), ``(n_v,)``.
        lo: This call's lower bounds (position, rate, health and held), ``(n_u,)``.
        hi: Its upper bounds, ``(n_u,)``.
    """

    u0: np.ndarray
    f0: np.ndarray
    jac: np.ndarray
    target: np.ndarray
    lo: np.ndarray
    hi: np.ndarray


class Answer(NamedTuple):
    """What :func:`finish_into` makes of a solve's answer (arrays it writes).

    Attributes:
        us: The answer clipped to ``[lo, hi]``, ``(n_u,)``.
        delivered: ``u0 + health (us − u0)``, ``(n_u,)``.
        sat: An actuator at a bound (within ``tol``) or clipped, ``bool (n_u,)``.
        achieved: ``f(x, delivered)``, ``(n_v,)``.
        residual: ``achieved − target``, ``(n_v,)``.
        jt: The transposed effectiveness at ``delivered``, ``(n_u, n_v)``.
    """

    us: np.ndarray
    delivered: np.ndarray
    sat: np.ndarray
    achieved: np.ndarray
    residual: np.ndarray
    jt: np.ndarray


@numba.njit(cache=True)
def prepare(lim, s):  # pragma: no cover
    """The checked problem of one :class:`Sample`: ``(code, ub, f0, jac0, target, lo, hi)``.

    ``lim``: the allocator's :class:`Limits`. ``code`` 0, or an index of :data:`ERRORS`.
    The work is :func:`prepare_into`'s, into fresh arrays.
    """
    n_v, n_u = s.v.shape[0], s.u0.shape[0]
    q = Posed(u0=np.empty(n_u), f0=np.empty(n_v), jac=np.empty((n_v, n_u)),
              target=np.empty(n_v), lo=np.empty(n_u), hi=np.empty(n_u))
    code = prepare_into(lim, s, q)
    return code, q.u0, q.f0, q.jac, q.target, q.lo, q.hi


@numba.njit(cache=True)
def prepare_into(lim, s, q):  # pragma: no cover
    """:func:`prepare`, writing into the :class:`Posed` arrays ``q``: ``code``.

    The fused single call passes views of its result buffer, so nothing is copied into it
    afterwards.
    """
    v, x, u0, health, ydot0, u_prev = s.v, s.x, s.u0, s.health, s.ydot0, s.u_prev
    flags, dt = s.flags, s.dt
    lower, upper, rate, held = lim.lower, lim.upper, lim.rate, lim.held
    ub, f0, jac, target, lo, hi = q.u0, q.f0, q.jac, q.target, q.lo, q.hi
    n_v, n_u = v.shape[0], u0.shape[0]
    for i in range(n_v):
        if not np.isfinite(v[i]):
            return 1
    for i in range(x.shape[0]):
        if not np.isfinite(x[i]):
            return 2
    for j in range(n_u):
        if not np.isfinite(u0[j]):
            return 3
        if flags & 1:
            if not np.isfinite(health[j]):
                return 4
            if health[j] < 0.0 or health[j] > 1.0:
                return 5
        if flags & 4 and not np.isfinite(u_prev[j]):
            return 7
        ub[j] = min(max(u0[j], lower[j]), upper[j])
    if flags & 2:
        for i in range(n_v):
            if not np.isfinite(ydot0[i]):
                return 6
    jt = np.empty((n_u, n_v))
    model_eval(lim.model, x, ub, f0, jt)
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
    return 0


@numba.njit(cache=True)
def finish(lim, u, lo, hi, u0, health, x, target):  # pragma: no cover
    """The answer ``u`` clipped and judged: :class:`Answer`'s fields (less ``jt``) and ``met``.

    ``(us, delivered, saturated, achieved, residual, met)``, ``met``: every ``|residual_i| <=
    v_tol_i``. ``lim``: the allocator's :class:`Limits`; ``lo``, ``hi`` this call's bounds,
    ``u0`` the clipped current actuators, ``target`` the demand the solve met.
    """
    n_u, n_v = u.shape[0], target.shape[0]
    a = Answer(us=np.empty(n_u), delivered=np.empty(n_u), sat=np.empty(n_u, dtype=np.bool_),
               achieved=np.empty(n_v), residual=np.empty(n_v), jt=np.empty((n_u, n_v)))
    met = finish_into(lim, u, lo, hi, u0, health, x, target, a)
    return a.us, a.delivered, a.sat, a.achieved, a.residual, met


@numba.njit(cache=True)
def finish_into(lim, u, lo, hi, u0, health, x, target, a):  # pragma: no cover
    """:func:`finish`, writing into the :class:`Answer` arrays ``a``: ``met``."""
    tol, v_tol = lim.tol, lim.v_tol
    us, delivered, sat, achieved, residual = a.us, a.delivered, a.sat, a.achieved, a.residual
    n_u, n_v = u.shape[0], target.shape[0]
    for j in range(n_u):
        c = min(max(u[j], lo[j]), hi[j])
        us[j] = c
        delivered[j] = u0[j] + health[j] * (c - u0[j])
        at = (c <= lo[j] + tol[j] or c >= hi[j] - tol[j]) and hi[j] > lo[j]
        sat[j] = at or u[j] < lo[j] or u[j] > hi[j]
    model_eval(lim.model, x, delivered, achieved, a.jt)
    met = True
    for i in range(n_v):
        residual[i] = achieved[i] - target[i]
        if not abs(residual[i]) <= v_tol[i]:
            met = False
    return met


def _monotonic_clock() -> tuple[int, int] | None:
    """``(address of libc's clock_gettime, CLOCK_MONOTONIC)`` for compiled code, or None.

    The clock of ``time.perf_counter`` on Linux. Not a speed trick: numba code has no clock
    of its own, and ``solve_time`` is the row solve's time alone, read inside :func:`row`.
    Where there is none, the compiled call is not used (every call takes the Python path).
    """
    clock_id = getattr(time, "CLOCK_MONOTONIC", None)
    if clock_id is None or os.name == "nt":
        return None
    try:
        fn = ctypes.CDLL(None).clock_gettime
    except (OSError, AttributeError):
        return None
    return ctypes.cast(fn, ctypes.c_void_p).value or 0, int(clock_id)


@intrinsic
def _read_clock(typingctx: Any, address: Any, clock_id: Any, out: Any) -> Any:
    """``clock_gettime(clock_id, out)`` at ``address`` (integers) from numba code."""
    if not all(isinstance(t, types.Integer) for t in (address, clock_id, out)):
        return None
    sig = types.void(address, clock_id, out)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        fnty = ir.FunctionType(ir.IntType(32), [ir.IntType(32), ir.IntType(8).as_pointer()])
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(fn, [builder.trunc(args[1], ir.IntType(32)),
                          builder.inttoptr(args[2], ir.IntType(8).as_pointer())])
        return context.get_dummy_value()

    return sig, codegen


CLOCK = _monotonic_clock()
"""The monotonic clock the fused call reads around the solve (None: no fused call)."""
_OPTIMAL, _INFEASIBLE, _APPROXIMATE, _FAILED = (STATUSES.index(s) for s in (
    "optimal", "infeasible_demand", "approximate", "failed"))


@numba.njit(cache=True)
def settle_into(lim, u, st, q, health, x, a, nonlinear):  # pragma: no cover
    """What follows a row solve of the :class:`Posed` ``q``: ``(u, st, final)``.

    A non-finite answer becomes ``failed`` at ``q.u0`` (``Allocator._guarded_solve``), then
    :func:`finish_into` into the :class:`Answer` ``a``, then the status the nonlinear
    residual supports (``Allocator._judge``; ``nonlinear``: the solver's weighted optimum
    stands): ``final``. The effectiveness :func:`finish_into` returns is the one the
    judgement needs, so the model is evaluated once here, not twice.
    """
    ub, lo, hi = q.u0, q.lo, q.hi
    for j in range(ub.shape[0]):
        if not np.isfinite(u[j]):
            u = ub.copy()
            st = _FAILED
            break
    met = finish_into(lim, u, lo, hi, ub, health, x, q.target, a)
    final = st
    if st == _OPTIMAL and not met:
        if _reducible(a.jt.T.copy(), a.residual, lim.v_tol, a.us, lo, hi, health,
                      lim.tol) == 0:
            final = _INFEASIBLE
        elif not nonlinear:
            final = _APPROXIMATE
    return u, st, final


@numba.njit(cache=True)
def judged_words(residual, v_tol, lo, hi, health):  # pragma: no cover
    """What a judged message states: ``(largest |residual_i| / tol_i, failed or held count)``.

    :func:`~tiltbench.allocators.result.judged_message`'s numbers, for a row whose judged
    status differs from the solver's.
    """
    worst, n_fixed = 0.0, 0
    for i in range(residual.shape[0]):
        worst = max(worst, abs(residual[i]) / v_tol[i])
    for j in range(lo.shape[0]):
        if not hi[j] > lo[j] or health[j] <= 0.0:
            n_fixed += 1
    return worst, n_fixed


def refused(alloc: Any, code: int, v: Any, u0: Any, x: Any, dt: Any, health: Any,
            ydot0: Any, u_prev: Any) -> None:
    """A compiled path refused an input (error ``code``): raise the Python builder's error.

    :func:`~tiltbench.allocators.problem.build_problem` raises the ``ValueError`` naming the
    argument; should it accept what the kernel refused, that is a bug (RuntimeError).
    """
    build_problem(alloc.vehicle, v, u0, x, dt, health, ydot0, alloc.lower, alloc.upper,
                  alloc.held, alloc._trim, alloc._rate, alloc.model, u_prev)
    raise RuntimeError(f"fast path refused {ERRORS[code]!r}, the builder did not")


class Contract(NamedTuple):
    """What an allocator brings to every compiled ``allocate()`` (:class:`FusedCall`).

    Attributes:
        solve: Its row solve as a :class:`~tiltbench.kernels.Kernel`
            (:meth:`~tiltbench.allocators.base.Allocator.row_solver`).
        params: The row solve's configuration (a ``NamedTuple`` beside the solve).
        clock: The :data:`CLOCK`.
        nonlinear: The solver's weighted optimum stands (``Allocator.NONLINEAR``).
        limits: Its :class:`Limits` (a call's own bounds replace ``lower`` and ``upper``).
    """

    solve: Any
    params: Any
    clock: tuple[int, int]
    nonlinear: bool
    limits: Limits


# inlined into one and rows: compiled as a function of its own, it re-optimised every row solve
# once more on an empty cache (PVTOL first call, fresh processes: wls_local 5.5 -> 3.4 s, mixer
# 5.7 -> 4.6 s; the whole change: docs/measurements/cold_start_ab/README.md)
@numba.njit(cache=True, inline="always")
def row(c, s, ws, fresh, out, sat, ic):  # pragma: no cover
    """One :class:`Sample`'s whole ``allocate()``: prepare, the row solve (timed), settle, judge.

    The one implementation of the allocation contract in compiled code: the single call
    (:func:`one`) and every row of a batch (:func:`rows`) run it. Returns ``(code,
    iterations, solver_status, status, detail, seconds, worst, n_fixed)``.

    ``c``: the :class:`Contract`; the sample's vectors C-contiguous float64 of their lengths
    (the model's C code reads them by address); ``ws`` the warm start ``int64 (n_u,)``
    (updated in place), ``fresh`` whether it starts afresh; ``out`` ``(4 n_u + 3 n_v,)``
    receives ``[u, u_request, achieved, demand, residual, lower, upper]`` (the layout of
    :class:`~tiltbench.allocators.result.PackedResult`) and ``sat`` ``(n_u,)`` the
    saturation flags; ``ic`` ``int64 (4,)`` is the clock's scratch. ``code`` 0, or the
    :data:`ERRORS` index of a refused argument; ``seconds`` the solve's own time (the clock
    read around the solve alone); ``status`` what
    :meth:`~tiltbench.allocators.base.Allocator._judge` makes of ``solver_status``, and
    where the two differ ``worst`` (the largest ``|residual_i| / tol_i``) and ``n_fixed``
    (failed or held actuators) are what its message states.
    """
    lim = c.limits
    n_v, n_u = lim.v_tol.shape[0], lim.lower.shape[0]
    # the result buffer's fields, written in place (PackedResult's layout)
    us, u_req = out[:n_u], out[n_u:2 * n_u]
    achieved = out[2 * n_u:2 * n_u + n_v]
    residual = out[2 * n_u + 2 * n_v:2 * n_u + 3 * n_v]
    q = Posed(u0=np.empty(n_u), f0=np.empty(n_v), jac=np.empty((n_v, n_u)),
              target=out[2 * n_u + n_v:2 * n_u + 2 * n_v],
              lo=out[2 * n_u + 3 * n_v:3 * n_u + 3 * n_v],
              hi=out[3 * n_u + 3 * n_v:4 * n_u + 3 * n_v])
    code = prepare_into(lim, s, q)
    if code != 0:
        return code, 0, 0, 0, 0, 0.0, 0.0, 0
    clock = c.clock
    _read_clock(clock[0], clock[1], ic.ctypes.data)
    u, it, st, detail = call(c.solve, q.jac, q.target, q.f0, q.lo, q.hi, q.u0, s.health, s.x,
                              ws, fresh, c.params)
    _read_clock(clock[0], clock[1], ic[2:].ctypes.data)
    seconds = (ic[2] - ic[0]) + 1e-9 * (ic[3] - ic[1])
    a = Answer(us=us, delivered=np.empty(n_u), sat=sat, achieved=achieved, residual=residual,
               jt=np.empty((n_u, n_v)))
    u, st, final = settle_into(lim, u, st, q, s.health, s.x, a, c.nonlinear)
    worst, n_fixed = (judged_words(residual, lim.v_tol, q.lo, q.hi, s.health) if final != st
                      else (0.0, 0))
    for j in range(n_u):
        u_req[j] = u[j]
    return 0, it, st, final, detail, seconds, worst, n_fixed


@numba.njit(cache=True)
def one(c, v, x, u0, health, ydot0, u_prev, flags, dt, ws, fresh, out, sat,
        ic):  # pragma: no cover
    """:func:`row` for one sample whose vectors Python has not checked for length or order.

    The boundary from Python: ``allocate()``'s vectors come as they are, and this builds the
    :class:`Sample` (built in Python it would cost its construction on every call). Returns
    :func:`row`'s tuple; ``code`` −1: an input is not a contiguous vector of its length (the
    caller converts it and calls again). ``ic`` ``int64 (5,)``: the clock's scratch, and in
    ``ic[4]`` the state's length ``n_x``.
    """
    n_v, n_u = c.limits.v_tol.shape[0], c.limits.lower.shape[0]
    if (v.shape[0] != n_v or ydot0.shape[0] != n_v or x.shape[0] != ic[4]
            or u0.shape[0] != n_u or health.shape[0] != n_u or u_prev.shape[0] != n_u
            or v.strides[0] != 8 or ydot0.strides[0] != 8 or x.strides[0] != 8
            or u0.strides[0] != 8 or health.strides[0] != 8
            or u_prev.strides[0] != 8):
        return -1, 0, 0, 0, 0, 0.0, 0.0, 0
    s = Sample(v=v, x=x, u0=u0, health=health, ydot0=ydot0, u_prev=u_prev, flags=flags, dt=dt)
    return row(c, s, ws, fresh, out, sat, ic)


@numba.njit(cache=True)
def rows(c, idx, data, state, init, out, sat, ints, reals):  # pragma: no cover
    """:func:`row` for every row of a batch: ``(code, k)``.

    ``data``: a :class:`Sample` of C-contiguous ``(k, n)`` arrays, one row per entry of
    ``idx`` (the instance indices of ``state`` ``int64 (n, n_u)``, the warm starts, and
    ``init`` ``(n,)``, True where one starts afresh); row ``k`` writes ``out[k]`` and
    ``sat[k]`` (:func:`row`'s layout), ``ints[k]`` its iterations, judged status, solver
    status, detail and ``n_fixed``, and ``reals[k]`` its solve time [s] and ``worst``.
    ``code`` 0, or the :data:`ERRORS` index of the argument row ``k`` was refused for (the
    rows before it are solved).
    """
    ic = np.empty(4, dtype=np.int64)
    for k in range(idx.shape[0]):
        i = idx[k]
        s = Sample(v=data.v[k], x=data.x[k], u0=data.u0[k], health=data.health[k],
                   ydot0=data.ydot0[k], u_prev=data.u_prev[k], flags=data.flags, dt=data.dt)
        code, it, st, final, detail, seconds, worst, n_fixed = row(
            c, s, state[i], init[i], out[k], sat[k], ic)
        if code != 0:
            return code, k
        init[i] = False
        ints[k, 0] = it
        ints[k, 1] = final
        ints[k, 2] = st
        ints[k, 3] = detail
        ints[k, 4] = n_fixed
        reals[k, 0] = seconds
        reals[k, 1] = worst
    return 0, 0


_F64 = np.dtype(np.float64)
_new = object.__new__


class FusedCall:
    """An allocator's compiled ``allocate()``: one sample (:func:`one`) or rows (:func:`rows`).

    Both run :func:`row`, so a batch row and a single call are the same code. Calling it
    with ``(v, u0, x, dt, health, ydot0, u_prev)`` returns the
    :class:`~tiltbench.allocators.result.AllocationResult` the allocator's Python path
    gives (the same numbers, status and message; tested), or None when an input is not a
    C-contiguous float64 ndarray of its exact shape (:meth:`general` converts it). Invalid
    values (NaN, health outside [0, 1], a bad ``dt``) raise the Python path's
    ``ValueError`` naming the argument. The result's arrays are views of one buffer, sliced
    when first read (:class:`~tiltbench.allocators.result.PackedResult`).

    The single-sample kernel is compiled on the first call for these argument types (the
    vectors as any-layout 1-D float64 arrays) and called through that compiled version's
    entry point, which skips the typing of every argument by numba's dispatcher (measured on
    PVTOL ``wls``, 3.96 → 3.30 µs per kernel call). So that this is safe, Python checks what
    unboxing cannot (an ndarray, float64, one dimension) and the kernel checks the lengths
    and the C order (code −1).
    """

    __slots__ = ("alloc", "contract", "ic", "ws", "ones", "stateful", "n_u", "n_v", "n_x",
                 "x_trim", "u_trim", "size", "dt", "layout", "entry", "rows_entry")

    def __init__(self, alloc: Any, solve: Any, params: tuple[Any, ...]) -> None:
        veh = alloc.vehicle
        self.alloc = alloc
        self.contract = Contract(solve=Kernel(solve), params=params, clock=CLOCK,
                                 nonlinear=bool(alloc.NONLINEAR), limits=alloc._limits())
        self.n_u, self.n_v, self.n_x = veh.n_u, veh.n_v, veh.n_x
        self.ic = np.zeros(5, dtype=np.int64)
        self.ic[4] = veh.n_x
        self.ws = np.zeros(veh.n_u, dtype=np.int64)  # a stateless allocator's scratch
        self.ones = np.ones(veh.n_u)
        self.stateful = bool(alloc.WARM_START)
        self.x_trim, self.u_trim = (np.ascontiguousarray(a, dtype=np.float64)
                                    for a in alloc._trim)
        self.size = 4 * veh.n_u + 3 * veh.n_v
        self.dt = math.nan  # the last control step that passed _control_step (none yet)
        self.layout = _layout(veh.n_u, veh.n_v)
        self.entry: Any = None  # compiled on the first call
        self.rows_entry: Any = None  # compiled on the first batch

    def _compile(self) -> Any:
        vec, out = types.Array(types.float64, 1, "A"), types.Array(types.float64, 1, "C")
        self.entry = one.compile((
            numba.typeof(self.contract), vec, vec, vec, vec, vec, vec, types.int64,
            types.float64, numba.typeof(self.ws), types.boolean, out,
            types.Array(types.boolean, 1, "C"), numba.typeof(self.ic)))
        return self.entry

    def _compile_rows(self) -> Any:
        # the data as any-layout 2-D arrays: their rows then have the single call's types, so
        # the row solve inside is the one compiled for it, not a second specialisation
        data = types.NamedTuple((types.Array(types.float64, 2, "A"),) * 6
                                + (types.int64, types.float64), Sample)
        c2 = types.Array(types.float64, 2, "C")
        self.rows_entry = rows.compile((
            numba.typeof(self.contract), types.Array(types.int64, 1, "C"), data,
            types.Array(types.int64, 2, "C"), types.Array(types.boolean, 1, "C"), c2,
            types.Array(types.boolean, 2, "C"), types.Array(types.int64, 2, "C"), c2))
        return self.rows_entry

    def with_bounds(self, lower: Any, upper: Any) -> Contract:
        """The :class:`Contract` with a call's own position bounds (checked, converted)."""
        lo, hi = call_bounds(lower, upper, self.alloc.lower, self.alloc.upper)
        lim = self.contract.limits._replace(lower=np.ascontiguousarray(lo, dtype=np.float64),
                                            upper=np.ascontiguousarray(hi, dtype=np.float64))
        return self.contract._replace(limits=lim)

    def __call__(self, v: Any, u0: Any, x: Any, dt: Any, health: Any, ydot0: Any,
                 u_prev: Any, contract: Contract | None = None, converted: bool = False) -> Any:
        """One sample; ``contract`` (:meth:`with_bounds`) replaces the allocator's bounds.

        ``converted``: the vectors are float64 ndarrays already (:meth:`general` made them),
        so the identity checks of their dtype are skipped (an unpickled array's float64 is
        equal to numpy's, not the same object).
        """
        xb = self.x_trim if x is None else x
        ub = self.u_trim if u0 is None else u0
        # what unboxing cannot check (the kernel checks lengths and C order)
        if not converted and not (
                type(v) is np.ndarray and v.dtype is _F64 and v.ndim == 1
                and type(xb) is np.ndarray and xb.dtype is _F64 and xb.ndim == 1
                and type(ub) is np.ndarray and ub.dtype is _F64 and ub.ndim == 1
                and (health is None or (type(health) is np.ndarray and health.dtype is _F64
                                        and health.ndim == 1))
                and (ydot0 is None or (type(ydot0) is np.ndarray and ydot0.dtype is _F64
                                       and ydot0.ndim == 1))
                and (u_prev is None or (type(u_prev) is np.ndarray and u_prev.dtype is _F64
                                        and u_prev.ndim == 1))):
            return None
        flags = 0
        hb, yb, pb = self.ones, v, ub
        if health is not None:
            hb, flags = health, 1
        if ydot0 is not None:
            yb, flags = ydot0, flags | 2
        if u_prev is not None:
            pb, flags = u_prev, flags | 4
        if dt is None:
            step = -1.0
        elif type(dt) is float and dt == self.dt:  # the loop's period, checked before
            step = dt
        else:
            step = self.dt = _control_step(dt)
        alloc = self.alloc
        fresh = False
        if self.stateful:
            ws = alloc._warm_state()
            if ws is None:
                ws, fresh = np.zeros(self.n_u, dtype=np.int64), True
        else:
            ws = self.ws
        out = np.empty(self.size)
        sat = np.empty(self.n_u, dtype=np.bool_)
        entry = self.entry or self._compile()
        code, it, st, final, detail, seconds, worst, n_fixed = entry(
            self.contract if contract is None else contract, v, xb, ub, hb, yb, pb, flags,
            step, ws, fresh, out, sat, self.ic)
        if code:
            if code < 0:
                return None
            refused(alloc, code, v, u0, x, dt, health, ydot0, u_prev)
        if fresh:  # a kept warm start is updated in place
            alloc._keep_warm_state(ws)
        # built without the dataclass __init__: the plain build adds 20-91 % to the call
        # (benchmarks/bench_result_build.py, docs/measurements/result_build.json)
        res = _new(PackedResult)  # the message is worded when read (PackedResult)
        d = res.__dict__  # item by item: the frozen dataclass's __setattr__ is not passed
        d["saturated"] = sat
        d["iterations"] = it
        d["status"] = STATUSES[final]
        d["solve_time"] = seconds
        d["_buf"] = out
        d["_layout"] = self.layout
        d["_words"] = (alloc, st, it, detail, final, worst, n_fixed)
        return res

    def rows(self, idx: np.ndarray, data: tuple[np.ndarray, ...], flags: int, step: float,
             state: np.ndarray, init: np.ndarray, contract: Contract | None = None,
             raw: tuple[Any, ...] | None = None) -> BatchResult:
        """The rows ``idx`` of a batch in one compiled call (:func:`rows`).

        Args:
            idx: Instance index of each row (into ``state`` and ``init``), ``int64 (k,)``.
            data: ``(v, x, u0, health, ydot0, u_prev)``, C-contiguous float64 ``(k, n)``
                each (unused ones as :func:`prepare` ignores them under ``flags``).
            flags: :func:`prepare`'s flags.
            step: The validated control step [s], or −1 (no rate box).
            state: Warm starts ``int64 (n, n_u)``, updated in place.
            init: ``(n,)``, True where an instance starts afresh; cleared as it is solved.
            contract: :meth:`with_bounds`' contract, default the allocator's.
            raw: ``(dt, health, ydot0, u_prev)`` as the caller passed them (None where
                not), so that a refused row raises the single call's error.

        Returns:
            A :class:`~tiltbench.allocators.result.BatchResult` over the rows; its arrays are
            column views of one ``(k, 4 n_u + 3 n_v)`` buffer, each row's ``solve_time`` its
            own solve's.
        """
        # called through the compiled entry point: every argument must have its exact type
        idx = np.ascontiguousarray(idx, dtype=np.int64)
        data = tuple(np.ascontiguousarray(a, dtype=np.float64) for a in data)
        sample = Sample(*data, flags=int(flags), dt=float(step))
        k = idx.shape[0]
        out = np.empty((k, self.size))
        sat = np.empty((k, self.n_u), dtype=np.bool_)
        ints, reals = np.empty((k, 5), dtype=np.int64), np.empty((k, 2))
        entry = self.rows_entry or self._compile_rows()
        code, bad = entry(self.contract if contract is None else contract, idx, sample, state,
                          init, out, sat, ints, reals)
        if code:  # the Python builder names the argument
            j = int(bad)
            dt, health, ydot0, u_prev = (None,) * 4 if raw is None else raw
            refused(self.alloc, code, data[0][j], data[2][j], data[1][j], dt,
                    None if health is None else data[3][j],
                    None if ydot0 is None else data[4][j],
                    None if u_prev is None else data[5][j])
        lay = self.layout
        it, final = ints[:, 0], ints[:, 1]
        return BatchResult.make(
            **{name: out[:, a:b] for name, (a, b) in lay.items()}, saturated=sat,
            iterations=it, status=_STATUS[final], solve_time=reals[:, 0],
            _words=(self.alloc, ints[:, 2], it, ints[:, 3], final, reals[:, 1], ints[:, 4]))

    def general(self, v: Any, u0: Any, x: Any, dt: Any, health: Any, ydot0: Any,
                u_prev: Any, lower: Any, upper: Any) -> Any:
        """``allocate()`` for what the single call does not take as it is.

        Inputs of other types or shapes, batched demands and bounds for this call are
        checked and converted with the Python builder's messages
        (:func:`~tiltbench.allocators.problem.sample_rows`), then solved by the same kernel.
        A batch's rows are independent: each starts from a fresh warm start, and afterwards
        the allocator keeps the last row's (as if reset before each sample).
        """
        alloc = self.alloc
        contract = None if lower is None and upper is None else self.with_bounds(lower, upper)
        batched, data = sample_rows(alloc.vehicle, v, u0, x, health, ydot0, u_prev,
                                    (self.x_trim, self.u_trim))
        step = -1.0 if dt is None else _control_step(dt)
        if not batched:
            vs, xs, u0s, hs, ys, ps = (a[0] for a in data)
            res = self(vs, u0s, xs, None if dt is None else step,
                       None if health is None else hs, None if ydot0 is None else ys,
                       None if u_prev is None else ps, contract, converted=True)
            if res is None:
                raise RuntimeError("the single call refused the converted inputs")
            return res
        nb = data[0].shape[0]
        flags = given_flags(health, ydot0, u_prev)
        state = np.zeros((nb, self.n_u), dtype=np.int64)
        res = self.rows(np.arange(nb), data, flags, step, state, np.ones(nb, dtype=np.bool_),
                        contract, (dt, health, ydot0, u_prev))
        alloc.reset()
        if self.stateful:
            alloc._keep_warm_state(state[nb - 1].copy())
        return res


_STATUS = np.array(STATUSES, dtype=object)
