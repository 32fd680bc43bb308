"""Decentralised mixers: a profile's static mixer (seed 000) or its channel pairing (seed 002)."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from tiltbench.allocators.base import Allocator, register, unconstrained_message
from tiltbench.allocators.problem import Problem
from tiltbench.allocators.rows import affine_row
from tiltbench.vehicles.base import Vehicle
from tiltbench.vehicles.profile import get_profile

_INSIDE = "mixed"
"""The message of an answer inside the bounds (``_solve`` and the row solve alike)."""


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
        if self.K is None or type(self) is not MixerAllocator:  # scheduled pairs: Python
            return None
        return affine_row, (np.ascontiguousarray(self.offset, dtype=float),
                            np.ascontiguousarray(self.K, dtype=float))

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
        veh, sched = self.vehicle, self.schedule
        jac = self._jacobian(p)
        jac = jac * p.health[None, :]
        phase = sched.phase_of(p.x)
        dv = p.target - p.f0
        du = np.zeros(veh.n_u)
        names = veh.actuator_names
        for c, channel in enumerate(sched.channels):
            effectors = [names.index(e) for e in sched.sets[phase][channel]]
            usable = [j for j in effectors
                      if p.free[j] and abs(jac[c, j]) > 1e-9 * (1 + np.abs(jac[c]).max())]
            for j in usable:
                du[j] += dv[c] / (len(usable) * jac[c, j])
        return p.u0 + du
