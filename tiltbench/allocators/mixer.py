"""Decentralised mixers: a profile's static mixer (seed 000) or its channel pairing (seed 002)."""

from __future__ import annotations

from typing import Any, ClassVar, NamedTuple

import numba
import numpy as np

from tiltbench.allocators.base import Allocator, register, unconstrained_message
from tiltbench.allocators.problem import Problem
from tiltbench.allocators.rows import OPTIMAL, SATURATED, AffineParams, _outside, affine_row
from tiltbench.kernels import Kernel, call
from tiltbench.vehicles.base import Vehicle
from tiltbench.vehicles.profile import get_profile

_INSIDE = "mixed"
"""The message of an answer inside the bounds (``_solve`` and the row solve alike)."""


@numba.njit(cache=True)
def paired_core(jac: np.ndarray, target: np.ndarray, f0: np.ndarray, u0: np.ndarray,
                health: np.ndarray, mask: np.ndarray) -> np.ndarray:  # pragma: no cover
    """The phase's channel pairing (:class:`MixerAllocator`), one problem.

    Args:
        jac: Effectiveness at ``(x, u0)``, ``(n_v, n_u)``.
        target: Demand, ``(n_v,)``.
        f0: ``f(x, u0)``, ``(n_v,)``.
        u0: Current actuators, ``(n_u,)``; the fixed ones (``free`` False) stay.
        health: Effectiveness factors, ``(n_u,)`` (0: failed, not used).
        mask: ``(n_v, n_u)`` boolean of the phase (effector ``j`` serves channel ``c``)
            and'ed with the free actuators.

    Returns:
        ``u``, ``(n_u,)``: each channel's change shared equally by its usable effectors,
        each through its own on-channel effectiveness.
    """
    n_v, n_u = jac.shape
    du = np.zeros(n_u)
    for c in range(n_v):
        amax = 0.0
        for j in range(n_u):
            amax = max(amax, abs(jac[c, j] * health[j]))
        tol = 1e-9 * (1 + amax)
        count = 0
        for j in range(n_u):
            if mask[c, j] and abs(jac[c, j] * health[j]) > tol:
                count += 1
        for j in range(n_u):
            b = jac[c, j] * health[j]
            if mask[c, j] and abs(b) > tol:
                du[j] += (target[c] - f0[c]) / (count * b)
    return u0 + du


class PairedParams(NamedTuple):
    """The configuration of :func:`paired_row`.

    Attributes:
        masks: The schedule's ``(n_phases, n_v, n_u)`` boolean masks.
        phase_index: Its phase function (a :class:`~tiltbench.kernels.Kernel`).
    """

    masks: np.ndarray
    phase_index: Any


@numba.njit(cache=True)
def paired_row(jac, target, f0, lo, hi, u0, health, x, state, init,
               params):  # pragma: no cover - compiled
    """:func:`paired_core` as a row solve with a vehicle's compiled phase.

    ``params``: :class:`PairedParams`.
    """
    mask = params.masks[call(params.phase_index, x)] & (hi > lo)
    u = paired_core(jac, target, f0, u0, health, mask)
    out = _outside(u, lo, hi)
    return u, 1, SATURATED if out else OPTIMAL, out


@register
class MixerAllocator(Allocator):
    """Decentralised mixer.

    A profile with a ``linear_mixer`` (the PVTOL's seed 000 eqs. 24 and 27, ``T_1 = T_0 +
    M/(2 l_1)``, ``δ_1 = N/(2 T_0 l_1)``, …; the quadrotor's classical X mixer): a static map
    ``u = offset + K v`` of the absolute demand.

    A profile with an effector ``schedule`` (the tiltrotor's seed 002 Table 3): for the current
    flight phase each channel's moment change is shared equally by its effectors, each using
    only its own on-channel effectiveness; cross-coupling is ignored.
    """

    name: ClassVar[str] = "mixer"

    @classmethod
    def supports(cls, vehicle: Vehicle | str, **options: Any) -> bool:
        alloc = get_profile(vehicle).allocation
        return alloc.linear_mixer is not None or alloc.schedule is not None

    def _setup(self) -> None:
        alloc = get_profile(self.vehicle).allocation
        self.schedule = alloc.schedule
        self.K: np.ndarray | None = None
        if alloc.linear_mixer is not None:
            self.K, self.offset = alloc.linear_mixer(self.vehicle)

    def row_solver(self) -> tuple[Any, tuple[Any, ...]] | None:
        if type(self) is not MixerAllocator:
            return None
        if self.K is None:
            if self.schedule.phase_index is None:
                return None
            return paired_row, PairedParams(
                masks=self.schedule.masks(self.vehicle.actuator_names),
                phase_index=Kernel(self.schedule.phase_index))
        return affine_row, AffineParams(offset=np.ascontiguousarray(self.offset, dtype=float),
                                        k=np.ascontiguousarray(self.K, dtype=float))

    def row_message(self, status: str, iterations: int, detail: int) -> str:
        return unconstrained_message(status, detail, _INSIDE)

    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        if self.K is not None:
            u = self.offset + self.K @ p.target
            u = np.where(p.free, u, p.u0)
        else:
            u = self._paired(p)
        return self._unconstrained_result(p, u, inside=_INSIDE)

    def _paired(self, p: Problem) -> np.ndarray:
        sched = self.schedule
        mask = sched.mask(self.vehicle.actuator_names, sched.phase_of(p.x)) & p.free[None, :]
        f = np.ascontiguousarray
        return paired_core(f(self._jacobian(p), dtype=float), f(p.target, dtype=float),
                           f(p.f0, dtype=float), f(p.u0, dtype=float), f(p.health, dtype=float),
                           mask)
