"""Many instances of one allocator solved in one compiled call: batched flight.

A vector environment (or any batch of aircraft) keeps one allocator per instance, because
some allocators warm-start from their previous call (``wls`` keeps the active set).
Calling each in turn costs the Python around every solver once per instance and step
(4–7 µs per call through the compiled single call, about 13 µs on the Python path;
``benchmarks/bench_overhead.py``); :class:`BatchAllocator` instead solves the rows of a
batch in one compiled loop, :func:`~tiltbench.allocators.fastcall.rows`, which runs for
each row the kernel a single call runs (:func:`~tiltbench.allocators.fastcall.row`:
checks, problem, row solve, result and status).

Each row keeps its own warm-start state here (an integer per actuator: the ``wls`` working
set), so row ``i`` of consecutive batched calls equals consecutive single calls of instance
``i``'s allocator (tested). Allocators without a compiled row solve, or instances configured
differently, are called one by one, with the same result.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from tiltbench.allocators.base import Allocator
from tiltbench.allocators.fastcall import given_flags
from tiltbench.allocators.problem import _control_step
from tiltbench.allocators.result import AllocationResult


def _same_configuration(a: Allocator, b: Allocator) -> bool:
    """Same class, vehicle and options (arrays compared by value)."""
    if type(a) is not type(b) or a.vehicle is not b.vehicle or a.options.keys() != b.options.keys():
        return False
    for k, va in a.options.items():
        vb = b.options[k]
        if isinstance(va, np.ndarray) or isinstance(vb, np.ndarray):
            if not np.array_equal(np.asarray(va), np.asarray(vb)):
                return False
        elif va is not vb and va != vb:
            return False
    return True


class BatchAllocator:
    """One allocator per instance of a batch, solved together where they can be.

    Args:
        allocators: One allocator per instance (instance ``i`` is ``allocators[i]``).
        compiled: False calls every row's allocator in turn even where a compiled row solve
            exists (the baseline of ``benchmarks/bench_envs.py``); default: compiled where
            possible.

    Attributes:
        compiled: Whether the rows are solved in one compiled call (every instance has the
            same configuration and its class has a :meth:`Allocator.row_solver`); else each
            row calls its own allocator.
    """

    def __init__(self, allocators: Sequence[Allocator], compiled: bool = True) -> None:
        if not allocators or not all(isinstance(a, Allocator) for a in allocators):
            raise ValueError("allocators: expected a non-empty sequence of Allocators")
        self.allocators = list(allocators)
        first = self.allocators[0]
        self.vehicle = first.vehicle
        self.compiled = bool(compiled) and first.compiled_call() is not None and all(
            _same_configuration(first, a) for a in self.allocators[1:])
        n = len(self.allocators)
        if self.compiled:
            self._state = np.zeros((n, self.vehicle.n_u), dtype=np.int64)
            self._init = np.ones(n, dtype=np.bool_)

    def __len__(self) -> int:
        return len(self.allocators)

    def reset(self, i: int) -> None:
        """Forget instance ``i``'s warm start (a new episode)."""
        self.allocators[i].reset()
        if self.compiled:
            self._state[i] = 0
            self._init[i] = True

    def allocate(self, rows: Any, v: np.ndarray, u0: np.ndarray, x: np.ndarray,
                 dt: float | None = None, health: np.ndarray | None = None,
                 ydot0: np.ndarray | None = None,
                 u_prev: np.ndarray | None = None) -> AllocationResult:
        """Allocate for the instances ``rows``, each with its allocator's bounds and state.

        Args:
            rows: Instance indices, ``(k,)``.
            v: Demands, ``(k, n_v)``.
            u0: Current actuators, ``(k, n_u)``.
            x: States, ``(k, n_x)``.
            dt: Control step [s] (rate bounds around ``u_prev``), or None.
            health: Actuator health per row, ``(k, n_u)``, or None (all healthy).
            ydot0: Measured pseudo-control per row for the INDI form, ``(k, n_v)``, or None.
            u_prev: Previous commands per row, ``(k, n_u)`` (default ``u0``).

        Returns:
            A batched :class:`AllocationResult` over ``rows``: row ``j`` is what
            ``allocators[rows[j]].allocate(v[j], u0[j], x[j], dt, health[j], ydot0=ydot0[j],
            u_prev=u_prev[j])`` returns (status, residual and message the same; the
            compiled path's ``solve_time`` is each row's own solve, as in a single call).

        Raises:
            ValueError: naming the argument, as the single call does.
        """
        rows = np.asarray(rows, dtype=np.int64).reshape(-1)
        if not self.compiled:
            return self._loop(rows, v, u0, x, dt, health, ydot0, u_prev)
        veh = self.vehicle
        k, n_u, n_v = rows.shape[0], veh.n_u, veh.n_v
        flags = given_flags(health, ydot0, u_prev)
        data = tuple(_rows(name, a, k, n) for name, a, n in (
            ("v", v, n_v), ("x", x, veh.n_x), ("u0", u0, n_u),
            ("health", np.ones((k, n_u)) if health is None else health, n_u),
            ("ydot0", v if ydot0 is None else ydot0, n_v),
            ("u_prev", u0 if u_prev is None else u_prev, n_u)))
        step = -1.0 if dt is None else _control_step(dt)
        return self.allocators[0].compiled_call().rows(
            rows, data, flags, step, self._state, self._init, raw=(dt, health, ydot0, u_prev))

    def _loop(self, rows: np.ndarray, v: np.ndarray, u0: np.ndarray, x: np.ndarray,
              dt: float | None, health: np.ndarray | None, ydot0: np.ndarray | None,
              u_prev: np.ndarray | None) -> AllocationResult:
        """One single call per row (allocators without a compiled row solve)."""
        res = [self.allocators[i].allocate(
            v[j], u0=u0[j], x=x[j], dt=dt, health=None if health is None else health[j],
            ydot0=None if ydot0 is None else ydot0[j],
            u_prev=None if u_prev is None else u_prev[j]) for j, i in enumerate(rows)]
        n_u, n_v = self.vehicle.n_u, self.vehicle.n_v

        def stack(name: str, n: int, dtype: Any = float) -> np.ndarray:
            return np.array([getattr(r, name) for r in res], dtype=dtype).reshape(len(res), n)

        return AllocationResult(
            u=stack("u", n_u), achieved=stack("achieved", n_v), demand=stack("demand", n_v),
            residual=stack("residual", n_v), saturated=stack("saturated", n_u, bool),
            iterations=np.array([r.iterations for r in res], dtype=np.int64),
            status=np.array([r.status for r in res], dtype=object),
            message=np.array([r.message for r in res], dtype=object),
            solve_time=np.array([r.solve_time for r in res]), lower=stack("lower", n_u),
            upper=stack("upper", n_u), u_request=stack("u_request", n_u))


def _rows(name: str, a: Any, k: int, n: int) -> np.ndarray:
    """``a`` as a C-contiguous float64 ``(k, n)`` array (ValueError naming it otherwise)."""
    arr = np.ascontiguousarray(a, dtype=np.float64)
    if arr.shape != (k, n):
        raise ValueError(f"{name}: expected shape ({k}, {n}), got {arr.shape}")
    return arr
