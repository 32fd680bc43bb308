"""Seed 002's allocation chain: incremental pseudo-inverse, decoupling, minimum energy.

``u = u0 + u_cor + u_*`` (eq. 6) in three steps, on the effectors that the flight phase puts in
the control channels (Table 3; ``T_m``, the synchronous thrust of the outer loop, is held):

1. **Pseudo-inverse** (eqs. 22–27): ``Δu_0 = B_local⁺ Δv``, the minimum-norm change from the
   previous cycle, with ``B_local`` the effectiveness restricted to each effector's own channels
   (Table 3) — the cross-coupling elements are left out, as the seed's ``B_local`` does.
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

from typing import Any, ClassVar

import numpy as np

from tiltbench.allocators.base import Allocator, register
from tiltbench.allocators.problem import Problem
from tiltbench.allocators.svd import svd_decomposition
from tiltbench.vehicles.profile import get_profile


def min_energy_nullspace(u1: np.ndarray, null: np.ndarray, energy: np.ndarray) -> np.ndarray:
    """Seed 002 eq. 41: ``λ`` minimising ``½ ||E (u_1 + S λ)||²``.

    Args:
        u1: Effector input after decoupling, shape ``(n,)``.
        null: Orthonormal null-space basis ``S``, shape ``(n, m)``.
        energy: Energy coefficients ``1/η_i`` (diagonal of ``E``), shape ``(n,)``.

    Returns:
        ``λ``, shape ``(m,)``.
    """
    e2 = energy**2
    a = null.T @ (e2[:, None] * null)  # eq. 39, positive definite for η_i > 0
    return -np.linalg.solve(a, null.T @ (e2 * u1))


@register
class NullspaceAllocator(Allocator):
    """Seed 002's incremental pseudo-inverse + decoupling + null-space minimum energy.

    Options:
        decouple: Apply the control-decoupling correction (eqs. 28–32).
        minimise_energy: Apply the null-space minimum-energy injection (eqs. 33–42).
        schedule: Restrict to the Table 3 effectors of the current phase (else all but ``T_m``).
    """

    name: ClassVar[str] = "nullspace"
    requires: ClassVar[tuple[str, ...]] = ("schedule",)
    OPTIONS: ClassVar[dict[str, Any]] = {"decouple": True, "minimise_energy": True,
                                         "schedule": True}

    def _setup(self) -> None:
        for k in ("decouple", "minimise_energy", "schedule"):
            if not isinstance(self.options[k], bool):
                raise ValueError(f"{k}: expected a bool, got {self.options[k]!r}")
        if self.options["minimise_energy"] and not hasattr(self.vehicle, "energy_coefficients"):
            raise ValueError(f"minimise_energy: the {self.vehicle.name} has no energy model "
                             f"(energy_coefficients)")
        self.schedule = get_profile(self.vehicle).allocation.schedule
        self.names = self.vehicle.actuator_names
        self.last_phase = ""

    def phase_of(self, x: np.ndarray) -> str:
        """Flight phase of a state (the profile's schedule)."""
        return self.schedule.phase_of(x)

    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        phase = self.phase_of(p.x)
        self.last_phase = phase
        mask = self.schedule.mask(self.names, phase)
        used = mask.any(axis=0) if self.options["schedule"] else np.ones(len(self.names), bool)
        retired = ~used & p.free if self.options["schedule"] else np.zeros_like(used)
        used &= p.free  # held (T_m by default) and failed effectors stay put
        jac = self._jacobian(p)
        b_all = jac * p.health[None, :]
        b_real = b_all[:, used]
        b_local = np.where(mask[:, used], b_real, 0.0) if self.options["decouple"] else b_real
        u = p.u0.copy()
        u[retired] = np.clip(0.0, p.lower[retired], p.upper[retired])
        dv = p.target - p.f0 - b_all @ (u - p.u0)
        du0 = np.linalg.pinv(b_local, rcond=1e-10) @ dv  # eqs. 25-27
        du1 = du0
        if self.options["decouple"]:
            b_err = b_real - b_local  # eq. 28
            du1 = du0 - np.linalg.pinv(b_real, rcond=1e-10) @ (b_err @ du0)  # eq. 32
        u[used] += du1
        lo, hi = p.lower[used], p.upper[used]
        u1 = u[used]
        status, msg = "optimal", f"phase {phase}"
        if np.any(u1 < lo - 1e-12) or np.any(u1 > hi + 1e-12):
            u1 = np.clip(u1, lo, hi)
            status, msg = "saturated", f"phase {phase}: decoupled solution clipped"
        if self.options["minimise_energy"] and u1.size:
            _, null, _ = svd_decomposition(b_real)
            if null.shape[1]:
                coeff = self.vehicle.energy_coefficients(p.x, u)[used]
                move = null @ min_energy_nullspace(u1, null, coeff)  # eqs. 41-42
                alpha = _max_step(u1, move, lo, hi)
                u1 = u1 + alpha * move
                if alpha < 1.0:
                    msg += f"; energy move shortened to {alpha:.3f} by the bounds"
        u[used] = u1
        return u, 1, status, msg


def _max_step(u: np.ndarray, d: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """Largest ``α ∈ [0, 1]`` with ``lo ≤ u + α d ≤ hi`` (``u`` inside the box)."""
    alpha = 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(d > 0, (hi - u) / d, np.inf)
        down = np.where(d < 0, (lo - u) / d, np.inf)
    alpha = min(alpha, float(np.min(up, initial=np.inf)), float(np.min(down, initial=np.inf)))
    return max(alpha, 0.0)
