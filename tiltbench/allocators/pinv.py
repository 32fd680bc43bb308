"""Pseudo-inverse allocators: PIU (seed 001 eq. 7), weighted and redistributed pseudo-inverse.

All work on the linearisation at ``(x0, u0)`` in the normalised coordinates of seed 001 eq. 25,
so that each actuator's travel is 2 and a plain pseudo-inverse does not favour the actuators with
large physical units.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from tiltbench.allocators.base import WeightedAllocator, register
from tiltbench.allocators.problem import Problem


def solve_piu(B: np.ndarray, dv: np.ndarray, du_d: np.ndarray) -> np.ndarray:
    """Seed 001 eq. 7 for an increment: ``du = du_d + B⁺ (dv − B du_d)``.

    The minimum-norm change from the desired point that meets ``B du = dv`` exactly (least
    squares when ``B`` is rank-deficient), with no bounds.

    Args:
        B: Effectiveness, shape ``(n_v, n_u)``.
        dv: Demanded pseudo-control increment, shape ``(n_v,)``.
        du_d: Desired actuator increment ``u_d − u0``, shape ``(n_u,)``.
    """
    return du_d + np.linalg.pinv(B, rcond=1e-10) @ (dv - B @ du_d)


class _LinearisedAllocator(WeightedAllocator):
    """Shared set-up: normalised, health-weighted effectiveness and increments."""

    def _linearise(self, p: Problem) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                               np.ndarray]:
        """``(B_n, dv, du_d_n, lo_n, hi_n)`` in normalised increments around ``u0``."""
        _, jac = self.model(p.x, p.u0)
        g = self.scale
        bn = jac * (p.health * g)[None, :]
        bn[:, ~p.free] = 0.0  # failed or pinned actuators cannot help
        u0n = p.u0 / g
        return (bn, p.target - p.f0, self.desired(p) / g - u0n, p.lower / g - u0n,
                p.upper / g - u0n)


@register
class PIUAllocator(_LinearisedAllocator):
    """Pseudo-inverse unconstrained (PIU), seed 001 eq. 7.

    ``u = u_d + B⁺ (v − ẏ0 + B (u0 − u_d))``; bounds are ignored while solving, then the
    solution is clipped: the status is ``saturated`` and ``saturated`` flags the clipped
    actuators when it left them (seed 001 Eq. 16: PIU asks for 1161 rad/s).
    """

    name: ClassVar[str] = "piu"

    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        bn, dv, dud, lo, hi = self._linearise(p)
        du = solve_piu(bn, dv, np.where(p.free, dud, 0.0))
        du[~p.free] = 0.0
        u = (p.u0 / self.scale + du) * self.scale
        out = (du < lo - 1e-12) | (du > hi + 1e-12)
        if np.any(out):
            return u, 1, "saturated", f"unconstrained solution left the bounds on {out.sum()} " \
                                      f"actuator(s); clipped"
        return u, 1, "optimal", "exact solution inside the bounds"


def solve_wpi(B: np.ndarray, dv: np.ndarray, w: np.ndarray, du_d: np.ndarray) -> np.ndarray:
    """Weighted pseudo-inverse: ``min ||W (du − du_d)||`` subject to ``B du = dv``.

    Args:
        B: Effectiveness, shape ``(n_v, n_u)``.
        dv: Demanded increment, shape ``(n_v,)``.
        w: Positive actuator weights, shape ``(n_u,)``.
        du_d: Desired increment, shape ``(n_u,)``.
    """
    winv = 1.0 / w
    bw = B * winv[None, :]
    return du_d + winv * (np.linalg.pinv(bw, rcond=1e-10) @ (dv - B @ du_d))


@register
class WPIAllocator(_LinearisedAllocator):
    """Weighted pseudo-inverse with the actuator weights ``W_u``; bounds applied by clipping."""

    name: ClassVar[str] = "wpi"

    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        bn, dv, dud, lo, hi = self._linearise(p)
        w = np.maximum(self.W_u, 1e-9 * self.W_u.max())
        du = solve_wpi(bn, dv, w, np.where(p.free, dud, 0.0))
        du[~p.free] = 0.0
        u = (p.u0 / self.scale + du) * self.scale
        out = (du < lo - 1e-12) | (du > hi + 1e-12)
        if np.any(out):
            return u, 1, "saturated", f"{out.sum()} actuator(s) clipped to their bounds"
        return u, 1, "optimal", "exact solution inside the bounds"


def solve_rpi(B: np.ndarray, dv: np.ndarray, w: np.ndarray, du_d: np.ndarray, lo: np.ndarray,
              hi: np.ndarray) -> tuple[np.ndarray, int, bool]:
    """Redistributed pseudo-inverse (cascaded generalised inverse).

    Solve the weighted pseudo-inverse on the free actuators; those that violate a bound are
    fixed at it, their effect is removed from the demand, and the rest is redistributed over
    the remaining actuators, until nothing violates or no actuator is left.

    Args:
        B: Effectiveness, shape ``(n_v, n_u)``.
        dv: Demanded increment, shape ``(n_v,)``.
        w: Positive weights, shape ``(n_u,)``.
        du_d: Desired increment, shape ``(n_u,)``.
        lo: Lower increment bounds, shape ``(n_u,)``.
        hi: Upper increment bounds, shape ``(n_u,)``.

    Returns:
        ``(du, iterations, met)`` with ``met`` False when the demand could not be met.
    """
    n_u = B.shape[1]
    free = hi > lo
    du = np.where(free, 0.0, lo)
    du_d = np.clip(du_d, lo, hi)
    it = 0
    for it in range(1, n_u + 2):  # noqa: B007 - reported
        if not np.any(free):
            break
        bf = B[:, free]
        rest = dv - B[:, ~free] @ du[~free]
        trial = solve_wpi(bf, rest, w[free], du_d[free])
        lo_f, hi_f = lo[free], hi[free]
        viol = (trial < lo_f - 1e-12) | (trial > hi_f + 1e-12)
        full = np.zeros(n_u)
        full[free] = np.clip(trial, lo_f, hi_f)
        du[free] = full[free]
        if not np.any(viol):
            break
        idx = np.flatnonzero(free)[viol]
        free[idx] = False
    met = bool(np.linalg.norm(B @ du - dv) <= 1e-8 * (1.0 + np.linalg.norm(dv)))
    return du, it, met


@register
class RPIAllocator(_LinearisedAllocator):
    """Redistributed pseudo-inverse / cascaded generalised inverse (seed 001 ref. [6])."""

    name: ClassVar[str] = "rpi"

    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        bn, dv, dud, lo, hi = self._linearise(p)
        w = np.maximum(self.W_u, 1e-9 * self.W_u.max())
        du, it, met = solve_rpi(bn, dv, w, dud, lo, hi)
        u = (p.u0 / self.scale + du) * self.scale
        if not met:
            return u, it, "infeasible_demand", "demand left after redistributing to all actuators"
        return u, it, "optimal", "demand met inside the bounds"
