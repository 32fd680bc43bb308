"""The one result type every allocator returns."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

STATUSES = (
    "optimal",  # solved to tolerance; the demand is met (to the solver's model)
    "saturated",  # an unconstrained solution left the bounds and was clipped (piu, wpi, mixer)
    "infeasible_demand",  # solved, but the demand lies outside the attainable set
    "max_iterations",  # iteration cap reached before convergence
    "time_budget",  # time budget reached before convergence
    "fallback",  # the primary method could not be used; another one answered
    "approximate",  # not certified: a learned allocator's answer, or a solver whose own
    # (linearised) model is met while the nonlinear residual is above tolerance
    "out_of_range",  # a learned allocator's input lies outside its training ranges
    "failed",  # no valid solution; u holds the (bounded) starting point
)
"""Every status an allocator may report."""


def frozen_from(cls: type, fields: dict[str, Any]) -> Any:
    """An instance of the frozen dataclass ``cls`` with these fields, without its ``__init__``.

    Only for :class:`BatchResult`, whose ``message`` is worded when first read and so has no
    constructor form (every other result and problem is built by its dataclass constructor:
    ``python benchmarks/bench_result_build.py`` measured the constructors at 0.4–2.1 % of the
    Python-path call they sit in).
    """
    obj = object.__new__(cls)
    obj.__dict__.update(fields)
    return obj


@dataclass(frozen=True)
class AllocationResult:
    """Outcome of one ``allocate`` call (batched when the demand was batched).

    Attributes:
        u: Actuator command, finite and inside the bounds used, shape ``(..., n_u)``.
        achieved: Pseudo-control produced by ``u`` through the vehicle's nonlinear model
            (with actuator health applied), shape ``(..., n_v)``.
        demand: Pseudo-control the allocator was asked to produce through the nonlinear model
            (the INDI ``v_n = v − ẏ0 + f(x0, u0)``; equal to ``v`` without ``ydot0``).
        residual: ``achieved − demand``, shape ``(..., n_v)``.
        saturated: Actuators at a bound (or, for unconstrained methods, clipped to one),
            shape ``(..., n_u)``.
        iterations: Solver iterations, shape ``(...)``.
        status: One of :data:`STATUSES` per sample.
        message: Human-readable detail per sample.
        solve_time: Wall time of the solve per sample [s] (model evaluations included).
        lower: Bounds the solution was held to, shape ``(..., n_u)``.
        upper: Bounds the solution was held to, shape ``(..., n_u)``.
        u_request: The solver's answer before clipping, shape ``(..., n_u)``: equal to ``u``
            for bounded methods; for unconstrained ones (``piu``, ``wpi``, ``mixer``) what
            they asked for.
    """

    u: np.ndarray
    achieved: np.ndarray
    demand: np.ndarray
    residual: np.ndarray
    saturated: np.ndarray
    iterations: np.ndarray | int
    status: np.ndarray | str
    message: np.ndarray | str
    solve_time: np.ndarray | float
    lower: np.ndarray
    upper: np.ndarray
    u_request: np.ndarray

    @property
    def residual_norm(self) -> np.ndarray | float:
        """Euclidean norm of the residual per sample (mixed units, as seed 001 §5)."""
        return np.linalg.norm(self.residual, axis=-1)

    def __repr__(self) -> str:
        return (f"AllocationResult(status={self.status!r}, iterations={self.iterations!r}, "
                f"residual_norm={np.round(self.residual_norm, 6)!r})")


def judged_message(status: str, message: str, worst: float, n_fixed: int, n_u: int) -> str:
    """The message of a status the nonlinear residual changed, after the solver's ``message``.

    ``status``: ``infeasible_demand`` (no free actuator can reduce the residual: ``n_fixed``
    of ``n_u`` failed or held, the rest at a bound) or ``approximate``; ``worst``: the
    largest ``|residual_i| / tol_i``.
    """
    if status == "infeasible_demand":
        return (f"{message}; the residual is {worst:.3g}x the tolerance and no free actuator "
                f"can reduce it ({n_fixed} of {n_u} failed or held, the rest at a bound)")
    return (f"{message} on the solver's model; the nonlinear residual is {worst:.3g}x the "
            f"tolerance")


RESULT_FIELDS = ("u", "achieved", "demand", "residual", "saturated", "iterations", "status",
                 "message", "solve_time", "lower", "upper", "u_request")
"""The fields of an :class:`AllocationResult`, in order."""
_LAYOUT: dict[tuple[int, int], dict[str, tuple[int, int]]] = {}


def _layout(n_u: int, n_v: int) -> dict[str, tuple[int, int]]:
    """Where each array field sits in a :class:`PackedResult`'s buffer."""
    key = (n_u, n_v)
    if key not in _LAYOUT:
        a, b = 2 * n_u, 2 * n_u + 3 * n_v
        _LAYOUT[key] = {"u": (0, n_u), "u_request": (n_u, a), "achieved": (a, a + n_v),
                        "demand": (a + n_v, a + 2 * n_v), "residual": (a + 2 * n_v, b),
                        "lower": (b, b + n_u), "upper": (b + n_u, b + 2 * n_u)}
    return _LAYOUT[key]


def worded(alloc: Any, st: int, it: int, detail: int, final: int, worst: float,
           n_fixed: int, n_u: int) -> str:
    """The message of a compiled row's outcome, as the Python path words it.

    ``st``: the solver's status code, ``final``: the judged one (:data:`STATUSES` indices);
    ``detail``: the row solve's detail for ``alloc.row_message``; ``worst`` and ``n_fixed``:
    what :func:`judged_message` states where the two differ.
    """
    status = STATUSES[st]
    msg = ("solver returned a non-finite solution" if status == "failed"
           else alloc.row_message(status, int(it), int(detail)))
    if final != st:
        msg = judged_message(STATUSES[final], msg, float(worst), int(n_fixed), n_u)
    return msg


class PackedResult(AllocationResult):
    """An unbatched :class:`AllocationResult` whose arrays are views of one buffer.

    The compiled single call writes ``[u, u_request, achieved, demand, residual, lower,
    upper]`` into one float64 buffer; each field is sliced from it the first time it is
    read (and kept), so a loop that reads ``u`` and ``status`` pays for two views, not
    seven; the message is worded when read. Everything else is the dataclass's, except that
    the instance ``__dict__`` holds only the fields read so far: copy one with
    :func:`dataclasses.replace` or :func:`dataclasses.asdict`, not ``vars()``. Built by
    :class:`~tiltbench.allocators.fastcall.FusedCall`.
    """

    def __getattr__(self, name: str) -> Any:
        d = self.__dict__
        if name == "message" and "_words" in d:
            msg = d["message"] = worded(*d["_words"], len(d["saturated"]))
            return msg
        span = d.get("_layout", {}).get(name) if name != "_layout" else None
        if span is None:
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        view = d[name] = d["_buf"][span[0]:span[1]]
        return view

    def __getstate__(self) -> dict[str, Any]:
        """Every field, read (a pickle holds neither the buffer nor the allocator)."""
        return {f: getattr(self, f) for f in RESULT_FIELDS}


class BatchResult(AllocationResult):
    """A batched :class:`AllocationResult` of the compiled batch, messages worded when read.

    The rows' messages are the single call's (:func:`worded`, with the batch's allocator), so
    the batch and the single call speak with one set of messages; wording them costs Python
    per row, so it happens the first time ``message`` is read, not in a vector env's step.
    Built by :class:`~tiltbench.allocators.batch.BatchAllocator`.
    """

    @classmethod
    def make(cls, **fields: Any) -> BatchResult:
        """A batch result from every field but ``message`` and the ``_words`` to word it."""
        return frozen_from(cls, fields)

    def __getattr__(self, name: str) -> Any:
        d = self.__dict__
        if name == "message" and "_words" in d:
            alloc, st, it, detail, final, worst, n_fixed = d["_words"]
            n_u = d["saturated"].shape[-1]
            msg = d["message"] = np.array(
                [worded(alloc, st[j], it[j], detail[j], final[j], worst[j], n_fixed[j], n_u)
                 for j in range(len(st))], dtype=object)
            return msg
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __getstate__(self) -> dict[str, Any]:
        """Every field, read (a pickle does not hold the allocator)."""
        return {f: getattr(self, f) for f in RESULT_FIELDS}
