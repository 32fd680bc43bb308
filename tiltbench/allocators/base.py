"""Allocator base class, option handling, the profile's defaults and the registry.

An allocator is created by name (``make_allocator("wls", vehicle, W_u=...)``), validates its
options once, and then ``allocate`` turns a (batched) demand into an :class:`AllocationResult`:
the subclass's ``_solve`` sees one validated :class:`~tiltbench.allocators.problem.Problem` at a
time, and this base class enforces the contract — finite ``u`` inside the bounds, the achieved
pseudo-control through the nonlinear model, residual, saturation flags, status and timing.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np

from tiltbench.allocators.fastcall import (
    CLOCK,
    FusedCall,
    Limits,
    Sample,
    _met,
    _reducible,
    finish,
    given_flags,
    limits_of,
    prepare,
    refused,
)
from tiltbench.allocators.problem import (
    _ONES,
    Problem,
    _all_finite,
    _control_step,
    as_floats,
    as_vector,
    as_weight,
    build_problem,
    build_problems,
    call_bounds,
)
from tiltbench.allocators.result import (
    RESULT_FIELDS,
    STATUSES,
    AllocationResult,
    judged_message,
)
from tiltbench.vehicles.base import Vehicle
from tiltbench.vehicles.compiled import FastModel, fast_model
from tiltbench.vehicles.profile import get_profile

REQUIRED = object()
"""Marker for an option without a default."""


_F64 = np.dtype(np.float64)


def _plain(a: Any, n: int) -> bool:
    """A C-contiguous float64 ndarray of shape ``(n,)``: what the compiled kernels take."""
    return type(a) is np.ndarray and a.dtype is _F64 and a.shape == (n,) and a.flags.c_contiguous


RESIDUAL_TOL = 1e-3
"""A demand counts as met when every ``|residual_i|`` is at most this fraction of channel
``i``'s authority (``Σ_j |∂f_i/∂u_j|`` · half-travel_j at the trim)."""


def unconstrained_message(status: str, n_out: int, inside: str) -> str:
    """The message of a method that ignores the bounds while solving.

    ``saturated``: ``n_out`` actuators left the bounds and were clipped; else ``inside``,
    the method's own words for an answer inside them.
    """
    return f"{n_out} actuator(s) left the bounds; clipped" if status == "saturated" else inside


_WARM: set[tuple[Any, ...]] = set()
"""Allocator configurations already warmed up in this process (:meth:`Allocator.warm_up`)."""


def vehicle_defaults(vehicle: Vehicle) -> dict[str, Any]:
    """Weights and priorities of the vehicle's profile.

    ``W_v``, ``W_u``, ``u_d``, ``gamma_v``, ``gamma_u``, ``max_iter`` from its
    :class:`~tiltbench.vehicles.profile.AllocationProfile`.
    """
    return get_profile(vehicle).allocation.defaults(vehicle)


def held_actuators(vehicle: Vehicle) -> tuple[str, ...]:
    """Actuators the allocators leave to the outer loop by default (the profile's ``hold``)."""
    return tuple(get_profile(vehicle).allocation.hold)


def actuator_scales(vehicle: Vehicle, normalise: Any, lower: np.ndarray,
                    upper: np.ndarray) -> np.ndarray:
    """Normalisation scale ``G`` of seed 001 eq. 25 (``u_n = u / G``).

    Args:
        vehicle: The vehicle.
        normalise: ``"half_travel"`` (default: every actuator's travel becomes 2, the rule of
            eq. 25), ``"none"``/``False`` (physical units), a name from the profile's
            ``normalisations`` (the quad-plane's ``"seed_table3"``: the scales printed in
            seed 001 Table 3) or an explicit array.
        lower: Position lower bounds.
        upper: Position upper bounds.
    """
    if normalise is None or normalise is True or normalise == "half_travel":
        half = 0.5 * (upper - lower)
        return np.where(half > 0, half, 1.0)
    if normalise is False or normalise == "none":
        return np.ones(vehicle.n_u)
    if isinstance(normalise, str):
        named = get_profile(vehicle).allocation.normalisations
        if normalise in named:
            return as_vector("normalise", named[normalise](vehicle), vehicle.n_u)
        raise ValueError(f"normalise: unknown mode {normalise!r}; use 'half_travel', 'none' "
                         f"or one of {sorted(named)} for the {vehicle.name}")
    g = as_vector("normalise", normalise, vehicle.n_u)
    if np.any(g <= 0):
        raise ValueError("normalise: scales must be positive")
    return g


class Allocator(ABC):
    """Base class of every allocator.

    Args:
        vehicle: The vehicle model (only its interface is used).
        **options: Allocator options; see ``OPTIONS`` of each class. Every allocator accepts
            ``lower`` and ``upper`` (position bounds, default the vehicle's) and ``hold``
            (actuator names held at ``u0``; default :func:`held_actuators`).

    Attributes:
        authority: Each pseudo-control channel's authority at the trim, ``(n_v,)`` (the
            reference of :meth:`residual_tolerance`).

    Raises:
        TypeError: for an unknown option (the message names it).
        ValueError: for an invalid option value, or a vehicle the allocator does not support.
    """

    name: ClassVar[str] = ""
    requires: ClassVar[tuple[str, ...]] = ()
    """Fields of the vehicle's :class:`~tiltbench.vehicles.profile.AllocationProfile` this
    allocator needs (``"linear_mixer"``, ``"schedule"``); a vehicle without them is refused."""
    HINT: ClassVar[str] = ""
    """Appended to the error for a vehicle the allocator does not run on."""
    NONLINEAR: ClassVar[bool] = False
    """The solver works on the nonlinear model and classifies its own residual (``sqp``,
    the learned allocators' projection): its ``optimal`` is the optimum of its weighted
    problem, where the weights may leave a residual on purpose. :meth:`_judge` then only
    checks that some actuator could still move."""
    WARM_START: ClassVar[bool] = False
    """The row solve continues from a warm start (:meth:`_warm_state`)."""
    OPTIONS: ClassVar[dict[str, Any]] = {}
    COMMON: ClassVar[dict[str, Any]] = {"lower": None, "upper": None, "hold": None}

    def __init__(self, vehicle: Vehicle, **options: Any) -> None:
        if not isinstance(vehicle, Vehicle):
            raise TypeError(f"vehicle: expected a Vehicle, got {type(vehicle).__name__}")
        if not self.supports(vehicle, **options):
            need = f" (it needs {list(self.requires)} in the profile)" if self.requires else ""
            raise ValueError(f"vehicle: allocator {self.name!r} does not run on the "
                             f"{vehicle.name}{need}{self.HINT}")
        spec = {**self.COMMON, **self.OPTIONS}
        unknown = sorted(set(options) - set(spec))
        if unknown:
            raise TypeError(f"{self.name}: unknown option(s) {unknown}; valid: {sorted(spec)}")
        missing = [k for k, d in spec.items() if d is REQUIRED and k not in options]
        if missing:
            raise TypeError(f"{self.name}: missing required option(s) {missing}")
        self.vehicle = vehicle
        self.options = {**spec, **options}
        lo, hi = call_bounds(options.get("lower"), options.get("upper"), vehicle.lower,
                             vehicle.upper)
        self.lower, self.upper = np.asarray(lo, float), np.asarray(hi, float)
        hold = held_actuators(vehicle) if options.get("hold") is None else options["hold"]
        if isinstance(hold, str):
            hold = (hold,)
        if not isinstance(hold, (tuple, list)) or not all(isinstance(h, str) for h in hold):
            raise ValueError(f"hold: expected actuator names, got {hold!r}")
        hold = tuple(hold)
        unknown_act = [h for h in hold if h not in vehicle.actuator_names]
        if unknown_act:
            raise ValueError(f"hold: unknown actuator(s) {unknown_act}; "
                             f"actuators are {list(vehicle.actuator_names)}")
        self.held = np.array([n in hold for n in vehicle.actuator_names])
        self.model: FastModel = fast_model(vehicle)
        self._trim = vehicle.trim()
        self._rate = vehicle.rate_limit
        self.authority = self._authority()
        self._v_tol = RESIDUAL_TOL * self.authority
        self._setup()
        self._warmed = False  # the Python path compiles at its first solve (warm_up)

    def _authority(self) -> np.ndarray:
        """Each channel's authority at the trim, ``(n_v,)``.

        ``Σ_j |∂f_i/∂u_j|`` · half-travel_j, floored at 1e-6 of the largest.
        """
        veh = self.vehicle
        jac = self.model(*self._trim)[1]
        lo = np.where(np.isfinite(self.lower), self.lower, veh.lower)
        hi = np.where(np.isfinite(self.upper), self.upper, veh.upper)
        authority = np.abs(jac) @ (0.5 * (hi - lo))
        return np.maximum(authority, 1e-6 * max(float(authority.max()), 1e-12))

    def residual_tolerance(self) -> np.ndarray:
        """Largest ``|residual_i|`` of a met demand, ``(n_v,)``.

        :data:`RESIDUAL_TOL` times :attr:`authority`.
        """
        return self._v_tol.copy()

    def warm_up(self) -> None:
        """Compile what a solve of the Python path runs, on a twin, once per configuration.

        Called by the first :meth:`_guarded_solve` of each instance, before its clock starts:
        a twin built with the same options solves one demand at the trim, so no
        ``solve_time`` includes compilation and this allocator's warm start is untouched.
        Nothing is compiled at construction: an allocator that is only consulted for its
        settings (``neural``'s teacher weights) compiles nothing, and the compiled single
        call (:class:`~tiltbench.allocators.fastcall.FusedCall`) compiles when it is built
        and times itself inside the kernel. What is compiled is shared by the process, so a
        vector env of thousands of allocators pays it once.
        """
        self._warmed = True
        key = (type(self), self.vehicle.name, self.vehicle.params_hash(), repr(self.options))
        if key in _WARM:
            return
        _WARM.add(key)
        twin = type(self)(self.vehicle, **self.options)
        twin._warmed = True
        x0, u0 = self._trim
        twin._allocate_one(np.array(self.model.value(x0, u0)), u0, x0, None, None, None)

    @classmethod
    def supports(cls, vehicle: Vehicle | str, **options: Any) -> bool:
        """Whether the allocator runs on the vehicle (its profile has what it requires)."""
        alloc = get_profile(vehicle).allocation
        return all(getattr(alloc, r) is not None for r in cls.requires)

    TRANSIENT: ClassVar[tuple[str, ...]] = ("model",)
    """Attributes rebuilt after unpickling (compiled code, solver workspaces)."""

    def _setup(self) -> None:  # noqa: B027 - optional hook
        """Validate options and precompute; override in subclasses."""

    def _rebuild(self) -> None:  # noqa: B027 - optional hook
        """Recreate the ``TRANSIENT`` attributes of a subclass after unpickling."""

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        for key in (*self.TRANSIENT, "_fused", "_lim"):  # compiled: rebuilt on use
            state.pop(key, None)
        state["_warmed"] = False  # another process compiles again
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.model = fast_model(self.vehicle)
        self._rebuild()

    def row_solver(self) -> tuple[Any, tuple[Any, ...]] | None:
        """The compiled solve of one sample, which :func:`~tiltbench.allocators.fastcall.row` calls.

        ``(solve, params)``: ``solve(jac0, target, f0, lower, upper, u0, health, x, state,
        init, params) -> (u, iterations, status_code, detail)`` is a numba function that does
        what :meth:`_solve` does for one :class:`Problem` (its fields given as arrays;
        ``state`` an ``int64 (n_u,)`` warm start kept per instance, ``init`` True after a
        reset; status codes index :data:`~tiltbench.allocators.result.STATUSES`; ``detail``
        an integer :meth:`row_message` turns into the message :meth:`_solve` would give), and
        ``params`` the allocator's configuration as a ``typing.NamedTuple`` declared beside
        its solve (read by field name, built by keyword). Every :meth:`allocate` then runs
        it (:meth:`compiled_call`; a single call's warm start in :meth:`_warm_state`), and a
        :class:`~tiltbench.allocators.batch.BatchAllocator` runs it over its rows. None (the
        default): :meth:`allocate` takes :meth:`_python_allocate`, and the batch calls
        :meth:`allocate` per row.
        """
        return None

    def row_message(self, status: str, iterations: int, detail: int) -> str:
        """The message :meth:`_solve` gives with this outcome of :meth:`row_solver`'s solve."""
        return status

    def _warm_state(self) -> np.ndarray | None:
        """The ``int64 (n_u,)`` warm start the next single row solve continues from.

        None: a fresh start. Stateless allocators have none.
        """
        return None

    def _keep_warm_state(self, state: np.ndarray) -> None:  # noqa: B027 - optional hook
        """Keep the warm start a single row solve left (updated in place)."""

    def reset(self) -> None:  # noqa: B027 - optional hook
        """Forget warm-start state (active sets, previous solutions)."""

    @abstractmethod
    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        """Solve one sample: ``(u, iterations, status, message)``.

        ``u`` may leave the bounds (unconstrained methods); it is then clipped and the
        clipped actuators are flagged in ``saturated``.
        """

    @staticmethod
    def _unconstrained_result(p: Problem, u: np.ndarray, iterations: int = 1,
                              inside: str = "inside the bounds"
                              ) -> tuple[np.ndarray, int, str, str]:
        """``_solve``'s answer for a method that ignores the bounds while solving.

        ``saturated`` when ``u`` leaves the bounds (:meth:`allocate` then clips it and flags
        the clipped actuators), else ``optimal``.
        """
        out = int(np.sum((u < p.lower - 1e-12) | (u > p.upper + 1e-12)))
        status = "saturated" if out else "optimal"
        return u, iterations, status, unconstrained_message(status, out, inside)

    def allocate(self, v: Any, u0: Any = None, x: Any = None, dt: float | None = None,
                 health: Any = None, *, ydot0: Any = None, lower: Any = None,
                 upper: Any = None, u_prev: Any = None) -> AllocationResult:
        """Allocate a pseudo-control demand.

        Args:
            v: Demanded pseudo-control, shape ``(n_v,)`` or ``(batch, n_v)``.
            u0: Current actuators, ``(n_u,)`` or ``(batch, n_u)``; default the trim.
            x: State, ``(n_x,)`` or ``(batch, n_x)``; default the trim.
            dt: Control step [s]; when given, rate limits become bounds (seed 002 eq. 5)
                around ``u_prev``.
            health: Actuator health in [0, 1] per actuator (0 = failed, held at ``u0``;
                0 < h < 1 = only ``h`` of a commanded change is delivered).
            ydot0: Measured pseudo-control for the INDI form (seed 001 eqs. 6–9): the target
                becomes ``v − ẏ0 + f(x0, u0)``. Default: ``ẏ0 = f(x0, u0)`` (absolute demand).
            lower: Position lower bounds for this call (default the allocator's).
            upper: Position upper bounds for this call.
            u_prev: The previous command, ``(n_u,)`` or ``(batch, n_u)``: the centre of the
                rate box (default ``u0``). A control loop passes it so that consecutive
                commands respect ``rate_limit · dt`` even while the actuators lag.

        Returns:
            An :class:`AllocationResult`, unbatched when ``v`` was ``(n_v,)``. The samples
            of a batch are solved independently (the allocator is reset before each), so a
            batch equals single calls on freshly reset allocators; consecutive single calls
            may warm-start from each other (as in a control loop).

        Raises:
            ValueError: naming the argument for NaN, wrong shapes, ``lower > upper``, bad
                ``dt`` or ``health``.
        """
        fused = self.__dict__.get("_fused")
        if fused is None:
            fused = self._load_fused()
        if fused:  # the compiled call (fastcall.row), for one sample or many
            if lower is None and upper is None:
                res = fused(v, u0, x, dt, health, ydot0, u_prev)  # plain float64 vectors
                if res is not None:
                    return res
            return fused.general(v, u0, x, dt, health, ydot0, u_prev, lower, upper)
        return self._python_allocate(v, u0, x, dt, health, ydot0, lower, upper, u_prev)

    def _python_allocate(self, v: Any, u0: Any, x: Any, dt: float | None, health: Any,
                         ydot0: Any, lower: Any, upper: Any,
                         u_prev: Any) -> AllocationResult:
        """:meth:`allocate` in Python around :meth:`_solve`, one sample at a time.

        The path of allocators without a compiled row solve (:meth:`row_solver` None:
        ``qp``, ``edms``), and the oracle the tests hold the compiled call to.
        """
        veh = self.vehicle
        if lower is None and upper is None and isinstance(v, np.ndarray) and v.ndim == 1 \
                and v.shape[0] == veh.n_v:
            return self._allocate_one(np.array(as_floats("v", v)), u0, x, dt, health, ydot0,
                                      u_prev)
        lo, hi = call_bounds(lower, upper, self.lower, self.upper)
        problems, batched = build_problems(veh, v, u0, x, dt, health, ydot0, lo, hi,
                                           held=self.held, trim=self._trim, rate=self._rate,
                                           evaluate=self._pseudo_control, u_prev=u_prev)
        results = []
        for p in problems:
            if batched:  # the samples of a batch are independent: none warm-starts another
                self.reset()
            results.append(self._settled(p))
        if not batched:
            return results[0]

        def stack(name: str) -> np.ndarray:
            return np.array([getattr(r, name) for r in results])

        return AllocationResult(**{name: stack(name) for name in RESULT_FIELDS})

    def _allocate_one(self, v: np.ndarray, u0: Any, x: Any, dt: Any, health: Any,
                      ydot0: Any, u_prev: Any = None) -> AllocationResult:
        """:meth:`_python_allocate` for one demand with the allocator's bounds.

        Same result, less overhead (the control loops of ``qp`` and ``edms`` call this at
        every step): plain float64 vectors of the right lengths build their problem by the
        compiled ``prepare`` kernel of :mod:`tiltbench.allocators.fastcall`, anything else
        by the Python builder (which raises the ``ValueError`` naming the argument).
        """
        return self._settled(self._fast_problem(v, u0, x, dt, health, ydot0, u_prev))

    def _settled(self, p: Problem) -> AllocationResult:
        """The Python path's result of one problem: solve, finish and judge.

        :meth:`_guarded_solve`, then the compiled ``finish`` kernel (clip, delivered,
        achieved through the nonlinear model, residual) and :meth:`_judge`.
        """
        u, it, st, msg, elapsed = self._guarded_solve(p)
        us, delivered, saturated, achieved, residual, met = finish(
            self._limits(), u, p.lower, p.upper, p.u0, p.health, p.x, p.target)
        st, msg = self._judge(p, us, delivered, residual, st, msg, met)
        return AllocationResult(u=us, achieved=achieved, demand=p.target,
                                residual=residual, saturated=saturated,
                                iterations=int(it), status=str(st), message=str(msg),
                                solve_time=elapsed, lower=p.lower, upper=p.upper,
                                u_request=u)

    def _limits(self) -> Limits:
        """The compiled kernels' :class:`~tiltbench.allocators.fastcall.Limits` (kept)."""
        lim = self.__dict__.get("_lim")
        if lim is None:
            lim = self.__dict__["_lim"] = limits_of(self)
        return lim

    def compiled_call(self) -> FusedCall | None:
        """This allocator's compiled ``allocate()`` (:class:`FusedCall`), or None.

        None where it has no :meth:`row_solver` (or the platform has no monotonic clock for
        compiled code); :meth:`allocate` then takes :meth:`_python_allocate`.
        """
        fused = self.__dict__.get("_fused")
        if fused is None:
            fused = self._load_fused()
        return fused or None

    def _load_fused(self) -> FusedCall | bool:
        """The fused single call of this allocator (:class:`FusedCall`), or False."""
        row = self.row_solver()
        fused: FusedCall | bool = False if row is None or CLOCK is None else FusedCall(
            self, row[0], row[1])
        self.__dict__["_fused"] = fused
        return fused

    def _fast_problem(self, v: np.ndarray, u0: Any, x: Any, dt: Any, health: Any, ydot0: Any,
                      u_prev: Any) -> Problem:
        """One sample's :class:`Problem`, by the compiled ``prepare`` kernel where it can."""
        veh = self.vehicle
        xb = self._trim[0] if x is None else x
        ub = self._trim[1] if u0 is None else u0
        n_u = veh.n_u
        if not (_plain(xb, veh.n_x) and _plain(ub, n_u) and _plain(v, veh.n_v)
                and (health is None or _plain(health, n_u))
                and (ydot0 is None or _plain(ydot0, veh.n_v))
                and (u_prev is None or _plain(u_prev, n_u))):
            return build_problem(veh, v, u0, x, dt, health, ydot0, self.lower, self.upper,
                                 self.held, self._trim, self._rate, self.model, u_prev)
        step = -1.0 if dt is None else _control_step(dt)
        flags = given_flags(health, ydot0, u_prev)
        ones = _ONES.get(n_u)
        if ones is None:
            ones = _ONES.setdefault(n_u, np.ones(n_u))
        hb = ones if health is None else health
        code, ub_c, f0, jac0, target, lo, hi = prepare(self._limits(), Sample(
            v=v, x=xb, u0=ub, health=hb, ydot0=v if ydot0 is None else ydot0,
            u_prev=ub if u_prev is None else u_prev, flags=flags, dt=step))
        if code:
            refused(self, code, v, u0, x, dt, health, ydot0, u_prev)
        return Problem(v=v, target=target, x=xb, u0=ub_c, f0=f0, lower=lo, upper=hi,
                       health=hb, dt=None if dt is None else step, jac0=jac0)

    def _judge(self, p: Problem, u: np.ndarray, delivered: np.ndarray, residual: np.ndarray,
               status: str, message: str, met: bool | None = None) -> tuple[str, str]:
        """The status the nonlinear residual supports.

        A solver's ``optimal`` refers to its own model (a linearisation for most). When the
        nonlinear residual is larger than :meth:`residual_tolerance`, the status becomes
        ``infeasible_demand`` if no free actuator can reduce it (all failed, held or at the
        bound in the helpful direction: the demand lies outside what this call can reach),
        else ``approximate`` (the solver's model is met, the aircraft's is not) — except for
        a :attr:`NONLINEAR` solver, whose weighted optimum stands.
        """
        if status != "optimal" or (_met(residual, self._v_tol) if met is None else met):
            return status, message
        jac = self.model(p.x, delivered)[1]
        stuck = _reducible(jac, residual, self._v_tol, u, p.lower, p.upper, p.health,
                           self._tol) == 0
        if self.NONLINEAR and not stuck:
            return status, message
        judged = "infeasible_demand" if stuck else "approximate"
        return judged, self._judged_message(judged, message, residual, p.lower, p.upper,
                                            p.health)

    def _judged_message(self, status: str, message: str, residual: np.ndarray,
                        lower: np.ndarray, upper: np.ndarray, health: np.ndarray) -> str:
        """The message of a status :meth:`_judge` changed, after the solver's ``message``.

        ``status`` is ``infeasible_demand`` or ``approximate``.
        """
        worst = float(np.max(np.abs(residual) / self._v_tol))
        n_fixed = int(np.sum(~(upper > lower) | (health <= 0)))
        return judged_message(status, message, worst, n_fixed, len(lower))

    def _guarded_solve(self, p: Problem) -> tuple[np.ndarray, int, str, str, float]:
        """``_solve``, timed; a non-finite or failing answer becomes ``failed`` at ``u0``.

        Returns ``(u, iterations, status, message, seconds)``.
        """
        if not self._warmed:
            self.warm_up()
        t0 = time.perf_counter()
        try:
            u, it, st, msg = self._solve(p)
            u = np.asarray(u, dtype=float)
            if u.shape != (self.vehicle.n_u,) or not _all_finite(u):
                u, st, msg = p.u0.copy(), "failed", "solver returned a non-finite solution"
        except (np.linalg.LinAlgError, FloatingPointError) as exc:
            u, it, st, msg = p.u0.copy(), 0, "failed", f"numerical failure: {exc}"
        elapsed = time.perf_counter() - t0
        if st not in STATUSES:
            raise RuntimeError(f"{self.name}: solver returned the unknown status {st!r}")
        return u, it, st, msg, elapsed

    def _jacobian(self, p: Problem) -> np.ndarray:
        """Effectiveness at ``(p.x, p.u0)``: the problem's when it carries one."""
        return p.jac0 if p.jac0 is not None else self.model(p.x, p.u0)[1]

    @property
    def _tol(self) -> np.ndarray:
        """Saturation tolerance per actuator (1e-9 of its travel), computed once."""
        tol = self.__dict__.get("_tol_cache")
        if tol is None:
            span = np.maximum(self.upper - self.lower, 1e-12)
            tol = self.__dict__["_tol_cache"] = 1e-9 * np.where(np.isfinite(span), span, 1.0)
        return tol

    def _pseudo_control(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Nonlinear pseudo-control of each sample, ``(batch, n_v)``, by the compiled model.

        The same numbers as a single call, so batched and single answers agree.
        """
        value = self.model.value
        return np.array([value(x[i], u[i]) for i in range(x.shape[0])]).reshape(
            x.shape[0], self.vehicle.n_v)

    def __repr__(self) -> str:
        shown = {k: v for k, v in self.options.items() if k not in ("lower", "upper")}
        return f"{type(self).__name__}({self.vehicle.name!r}, {shown})"


class WeightedAllocator(Allocator):
    """An allocator with the seeds' weights, priorities and normalisation.

    Options (defaults from :func:`vehicle_defaults`): ``W_v`` pseudo-control weights, ``W_u``
    actuator weights, ``u_d`` desired actuators (None = ``u0``), ``normalise`` (see
    :func:`actuator_scales`).
    """

    COMMON: ClassVar[dict[str, Any]] = {**Allocator.COMMON, "W_v": None, "W_u": None,
                                        "u_d": None, "normalise": "half_travel"}

    def _setup(self) -> None:
        veh, opt = self.vehicle, self.options
        d = vehicle_defaults(veh)
        self.W_v = as_weight("W_v", d["W_v"] if opt["W_v"] is None else opt["W_v"], veh.n_v)
        self.W_u = as_weight("W_u", d["W_u"] if opt["W_u"] is None else opt["W_u"], veh.n_u)
        # zero weights raised to 1e-9 of the largest, so every sub-problem has a unique answer
        self.W_u_floored = np.maximum(self.W_u, 1e-9 * max(self.W_u.max(), 1e-300))
        u_d = d["u_d"] if opt["u_d"] is None else opt["u_d"]
        self.u_d = None if u_d is None else as_vector("u_d", u_d, veh.n_u)
        span_lo = np.where(np.isfinite(self.lower), self.lower, veh.lower)
        span_hi = np.where(np.isfinite(self.upper), self.upper, veh.upper)
        self.scale = actuator_scales(veh, opt["normalise"], span_lo, span_hi)
        self.defaults = d

    def desired(self, p: Problem) -> np.ndarray:
        """Desired actuators for a sample: ``u_d``, or ``u0`` when none is set."""
        return p.u0 if self.u_d is None else self.u_d


REGISTRY: dict[str, type[Allocator]] = {}


def register(cls: type[Allocator]) -> type[Allocator]:
    """Class decorator adding an allocator to the registry under ``cls.name``."""
    if not cls.name:
        raise ValueError("name: an allocator class needs a name to be registered")
    REGISTRY[cls.name] = cls
    return cls


def available_allocators(vehicle: Vehicle | str | None = None) -> list[str]:
    """Registered allocator names (those that support ``vehicle`` when one is given)."""
    return sorted(k for k, c in REGISTRY.items() if vehicle is None or c.supports(vehicle))


def make_allocator(name: str, vehicle: Vehicle, **options: Any) -> Allocator:
    """Create a registered allocator by name.

    Raises:
        ValueError: for an unknown name.
        TypeError: for an unknown option.
    """
    if name not in REGISTRY:
        raise ValueError(f"name: unknown allocator {name!r}; choose from {available_allocators()}")
    return REGISTRY[name](vehicle, **options)
