"""Seed 002's allocation chain: incremental pseudo-inverse, decoupling, minimum energy.

``u = u0 + u_cor + u_*`` (eq. 6) in three steps, on the effectors that the flight phase puts in
the control channels (Table 3; ``T_m``, the synchronous thrust of the outer loop, is held):

1. **Pseudo-inverse** (eqs. 22–27): ``Δu_0 = B_local⁺ Δv``, the minimum-norm change from the
   previous cycle, with ``B_local`` the effectiveness restricted to each effector's own channels
   (Table 3) — the cross-coupling elements are left out, as the seed's ``B_local`` does. Each
   effector is first mapped to its operational range (eq. 14, option ``normalise``), so the
   minimum norm is taken in units of travel, not in newtons against radians.
2. **Control decoupling** (eqs. 28–32): with ``B_real = B_local + B_err`` the full local
   effectiveness, ``Δu_1 = (I − B_real⁺ B_err) Δu_0`` cancels the coupling error ``B_err Δu_0``.
3. **Null-space minimum energy** (eqs. 33–42): ``u = u_1 + S λ``, ``S`` an orthonormal basis of
   the null space of ``B_real``, ``λ = −(Sᵀ E² S)⁻¹ Sᵀ E² u_1`` minimising
   ``J = ½ ||E u||²`` with ``E = diag(1/η_i)`` the energy coefficients of eq. 34 (Table 4 thrust
   efficiency at the current throttle; servo power through the hinge moment of eq. 21).

Effectors the phase takes out of every channel (the fan in transition III and level flight, the
elevons in hover) are *retired*: driven to zero within their rate bounds (the seed's fan thrust
"decreases to 0 kg from the beginning of transition III", its Fig. 17), and the moment their
move changes is handed to the effectors in use (``Δv − B_retired Δu_retired``).

Bounds: the null-space move is shortened until the result is inside the bounds (it never changes
the achieved moment to first order); if ``u_1`` itself leaves them, it is clipped (status
``saturated``). With ``decouple=False`` and ``minimise_energy=False`` this is the plain
generalised inverse of eq. 26 — the seed's "traditional GI" baseline.
"""

from __future__ import annotations

from typing import Any, ClassVar, NamedTuple

import numba
import numpy as np

from tiltbench.allocators.base import Allocator, register
from tiltbench.allocators.problem import Problem
from tiltbench.allocators.result import STATUSES
from tiltbench.allocators.rows import OPTIMAL, SATURATED
from tiltbench.kernels import Kernel, call
from tiltbench.vehicles.profile import get_profile

_CLIPPED, _SHORTENED, _ALPHA_SHIFT = 8, 16, 5
"""``detail`` of the row solve: the phase index in the low 3 bits, then these flags, then the
shortened energy move's step in thousandths."""


@numba.njit(cache=True)
def min_energy_nullspace(u1: np.ndarray, null: np.ndarray,
                         energy: np.ndarray) -> np.ndarray:  # pragma: no cover - compiled
    """Seed 002 eq. 41: ``λ`` minimising ``½ ||E (u_1 + S λ)||²``.

    Args:
        u1: Effector input after decoupling, shape ``(n,)``.
        null: Orthonormal null-space basis ``S``, shape ``(n, m)``.
        energy: Energy coefficients ``1/η_i`` (diagonal of ``E``), shape ``(n,)``.

    Returns:
        ``λ``, shape ``(m,)``.
    """
    e2 = energy**2
    weighted = np.empty_like(null)
    for j in range(null.shape[0]):
        weighted[j, :] = e2[j] * null[j, :]
    nt = np.ascontiguousarray(null.T)
    a = nt @ weighted  # eq. 39, positive definite for η_i > 0
    return -np.linalg.solve(a, nt @ (e2 * u1))


@numba.njit(cache=True)
def max_step(u: np.ndarray, d: np.ndarray, lo: np.ndarray,
             hi: np.ndarray) -> float:  # pragma: no cover - compiled
    """Largest ``α ∈ [0, 1]`` with ``lo ≤ u + α d ≤ hi`` (``u`` inside the box)."""
    alpha = 1.0
    for j in range(u.shape[0]):
        if d[j] > 0:
            alpha = min(alpha, (hi[j] - u[j]) / d[j])
        elif d[j] < 0:
            alpha = min(alpha, (lo[j] - u[j]) / d[j])
    return max(alpha, 0.0)


class NullspaceParams(NamedTuple):
    """The configuration of a ``nullspace`` solve (:func:`nullspace_core`), built by keyword.

    Attributes:
        masks: ``(n_phases, n_v, n_u)`` boolean, effector ``j`` serves channel ``c``.
        schedule: The ``schedule`` option.
        decouple: The ``decouple`` option.
        minimise: The ``minimise_energy`` option.
        energy_args: The vehicle's arguments of ``energy_fn``.
        scale: ``W⁻¹`` of seed 002 eq. 14, each effector's operational range
            ``u_max − u_min`` (ones: no normalisation), ``(n_u,)``. The pseudo-inverses act
            on ``B W⁻¹``, so ``Δu = W⁻¹ (B W⁻¹)⁺ Δv``: a minimum-norm step in range units.
        phase_index: The vehicle's compiled flight phase of a state (a
            :class:`~tiltbench.kernels.Kernel`).
        energy_fn: ``energy_fn(x, u, *energy_args) -> (n_u,)``, the energy coefficients (a
            :class:`~tiltbench.kernels.Kernel`).
    """

    masks: np.ndarray
    schedule: bool
    decouple: bool
    minimise: bool
    energy_args: tuple
    scale: np.ndarray
    phase_index: Any
    energy_fn: Any


@numba.njit(cache=True)
def nullspace_core(jac: np.ndarray, target: np.ndarray, f0: np.ndarray, lo: np.ndarray,
                   hi: np.ndarray, u0: np.ndarray, health: np.ndarray, x: np.ndarray,
                   phase: int, params: NullspaceParams
                   ) -> tuple[np.ndarray, int, int]:  # pragma: no cover - compiled
    """:class:`NullspaceAllocator`'s solve of one problem (module docstring, eqs. 22–42).

    Args:
        jac: Effectiveness at ``(x, u0)``, ``(n_v, n_u)``.
        target: Demand, ``(n_v,)``.
        f0: ``f(x, u0)``, ``(n_v,)``.
        lo: This call's lower bounds, ``(n_u,)`` (``lo == hi``: held or failed).
        hi: This call's upper bounds, ``(n_u,)``.
        u0: Current actuators, ``(n_u,)``.
        health: Effectiveness factors, ``(n_u,)``.
        x: State, ``(n_x,)``.
        phase: Index of the flight phase in ``params.masks``.
        params: The allocator's configuration (:class:`NullspaceParams`).

    Returns:
        ``(u, status code, detail)`` (``detail``: see :data:`_CLIPPED`).
    """
    schedule, decouple, scale = params.schedule, params.decouple, params.scale
    n_v, n_u = jac.shape
    mask = params.masks[phase]
    used = np.zeros(n_u, np.bool_)
    u = u0.copy()
    b_all = np.empty((n_v, n_u))
    for j in range(n_u):
        served = False
        for c in range(n_v):
            served = served or mask[c, j]
            b_all[c, j] = jac[c, j] * health[j]
        free = hi[j] > lo[j]
        used[j] = free and (served or not schedule)
        if schedule and free and not served:  # retired: driven to zero within the bounds
            u[j] = min(max(0.0, lo[j]), hi[j])
    idx = np.nonzero(used)[0]
    k = idx.shape[0]
    dv = target - f0 - b_all @ (u - u0)
    code, detail = OPTIMAL, phase
    if k == 0:
        return u, code, detail
    b_real = np.empty((n_v, k))
    b_local = np.empty((n_v, k))
    for c in range(n_v):
        for m in range(k):
            b_real[c, m] = b_all[c, idx[m]]
            b_local[c, m] = b_real[c, m] if (mask[c, idx[m]] or not decouple) else 0.0
    sc = scale[idx]
    du = sc * (np.linalg.pinv(b_local * sc, 1e-10) @ dv)  # eqs. 14, 25-27
    if decouple:  # eqs. 28, 32 on the normalised effectiveness
        du = du - sc * (np.linalg.pinv(b_real * sc, 1e-10) @ ((b_real - b_local) @ du))
    u1 = np.empty(k)
    lo_k = np.empty(k)
    hi_k = np.empty(k)
    clipped = False
    for m in range(k):
        u[idx[m]] += du[m]
        lo_k[m], hi_k[m] = lo[idx[m]], hi[idx[m]]
        u1[m] = u[idx[m]]
        clipped = clipped or u1[m] < lo_k[m] - 1e-12 or u1[m] > hi_k[m] + 1e-12
    if clipped:
        for m in range(k):
            u1[m] = min(max(u1[m], lo_k[m]), hi_k[m])
        code, detail = SATURATED, detail | _CLIPPED
    if params.minimise:
        _, sv, vt = np.linalg.svd(b_real)  # svd_decomposition's null space (eq. 34)
        smax = sv.max() if sv.shape[0] else 0.0
        rank = 0
        for i in range(sv.shape[0]):
            if sv[i] > 1e-10 * smax:
                rank += 1
        if rank < k:
            null = np.ascontiguousarray(vt[rank:, :].T)
            coeff = call(params.energy_fn, x, u, *params.energy_args)  # at the unclipped point
            move = null @ min_energy_nullspace(u1, null, coeff[idx])  # eqs. 41-42
            alpha = max_step(u1, move, lo_k, hi_k)
            u1 = u1 + alpha * move
            if alpha < 1.0:
                detail |= _SHORTENED | (int(round(alpha * 1000.0)) << _ALPHA_SHIFT)
    for m in range(k):
        u[idx[m]] = u1[m]
    return u, code, detail


@numba.njit(cache=True)
def _no_energy(x, u, unused):  # pragma: no cover - compiled
    """Placeholder energy model of a vehicle without one (``minimise_energy=False``)."""
    return np.ones(u.shape[0])


@numba.njit(cache=True)
def nullspace_row(jac, target, f0, lo, hi, u0, health, x, state, init,
                  params):  # pragma: no cover - compiled
    """:func:`nullspace_core` as a row solve.

    ``params``: :class:`NullspaceParams`.
    """
    u, code, detail = nullspace_core(jac, target, f0, lo, hi, u0, health, x,
                                     call(params.phase_index, x), params)
    return u, 1, code, detail


@register
class NullspaceAllocator(Allocator):
    """Seed 002's incremental pseudo-inverse + decoupling + null-space minimum energy.

    Options:
        decouple: Apply the control-decoupling correction (eqs. 28–32).
        minimise_energy: Apply the null-space minimum-energy injection (eqs. 33–42).
        schedule: Restrict to the Table 3 effectors of the current phase (else all but ``T_m``).
        normalise: Map each effector to its operational range before the pseudo-inverses
            (seed 002 eq. 14, ``B̃ = B W⁻¹``, ``W = diag(1/(u_max − u_min))``), so that a
            thrust in newtons and a deflection in radians are compared per unit of their
            travel. ``False``: the pseudo-inverses of the raw ``B``.

    The solve is compiled (:func:`nullspace_core`) and runs as a row solve, in the fused
    single call and in :class:`~tiltbench.allocators.batch.BatchAllocator`.
    """

    name: ClassVar[str] = "nullspace"
    requires: ClassVar[tuple[str, ...]] = ("schedule",)
    OPTIONS: ClassVar[dict[str, Any]] = {"decouple": True, "minimise_energy": True,
                                         "schedule": True, "normalise": True}
    TRANSIENT: ClassVar[tuple[str, ...]] = ("model", "_params")

    def _setup(self) -> None:
        for k in ("decouple", "minimise_energy", "schedule", "normalise"):
            if not isinstance(self.options[k], bool):
                raise ValueError(f"{k}: expected a bool, got {self.options[k]!r}")
        if self.options["minimise_energy"] and not hasattr(self.vehicle, "energy_kernel"):
            raise ValueError(f"minimise_energy: the {self.vehicle.name} has no energy model "
                             f"(energy_kernel)")
        self.schedule = get_profile(self.vehicle).allocation.schedule
        if self.schedule.phase_index is None:
            raise ValueError(f"schedule: the {self.vehicle.name}'s effector schedule has no "
                             "compiled phase_index")
        self.names = self.vehicle.actuator_names
        self._rebuild()

    def _rebuild(self) -> None:
        opt = self.options
        if opt["minimise_energy"]:
            energy_fn, energy_args = self.vehicle.energy_kernel()
        else:
            energy_fn, energy_args = _no_energy, (np.zeros(1),)
        span = np.asarray(self.vehicle.upper, dtype=float) - np.asarray(self.vehicle.lower,
                                                                          dtype=float)
        scale = np.where(span > 0, span, 1.0) if opt["normalise"] else np.ones(span.shape)
        self._params = NullspaceParams(
            masks=self.schedule.masks(self.names), schedule=opt["schedule"],
            decouple=opt["decouple"], minimise=opt["minimise_energy"], energy_args=energy_args,
            scale=np.ascontiguousarray(scale), phase_index=Kernel(self.schedule.phase_index),
            energy_fn=Kernel(energy_fn))
        self._state = np.zeros(self.vehicle.n_u, dtype=np.int64)

    def row_solver(self) -> tuple[Any, tuple[Any, ...]] | None:
        return nullspace_row, self._params

    def row_message(self, status: str, iterations: int, detail: int) -> str:
        msg = f"phase {self.schedule.phases[detail & 7]}"
        if detail & _CLIPPED:
            msg += ": decoupled solution clipped"
        if detail & _SHORTENED:
            msg += (f"; energy move shortened to {(detail >> _ALPHA_SHIFT) / 1000.0:.3f} "
                    "by the bounds")
        return msg

    def phase_of(self, x: np.ndarray) -> str:
        """Flight phase of a state (the profile's schedule)."""
        return self.schedule.phase_of(x)

    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        f = np.ascontiguousarray
        u, it, code, detail = nullspace_row(
            f(self._jacobian(p), dtype=float), f(p.target, dtype=float), f(p.f0, dtype=float),
            f(p.lower, dtype=float), f(p.upper, dtype=float), f(p.u0, dtype=float),
            f(p.health, dtype=float), f(p.x, dtype=float), self._state, True, self._params)
        status = STATUSES[code]
        return u, it, status, self.row_message(status, it, detail)
