"""Decentralised mixers: seed 000's physical-intuition mixer and seed 002's channel pairing."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from tiltbench.allocators.base import Allocator, register
from tiltbench.allocators.problem import Problem
from tiltbench.vehicles.tiltrotor import CHANNELS, EFFECTOR_SETS, flight_phase


def pvtol_mixer_matrix(arm: tuple[float, ...], forward: tuple[bool, ...],
                       thrust_eq: float) -> tuple[np.ndarray, np.ndarray]:
    """Linear map ``u = offset + K [M_des, N_des]`` of the decentralised mixer.

    Seed 000 eqs. 24 and 27 for the 2-rotor bench (pitch by differential thrust, yaw by
    differential tilt, each computed as if the other demand were zero), generalised to ``n``
    rotors by sharing each demand equally: ``T_i = T_0 + s_i M / (n l_i)``,
    ``δ_i = s_i N / (n T_0 l_i)`` with ``s_i = +1`` FWD, −1 aft.

    Returns:
        ``(K, offset)`` with shapes ``(2n, 2)`` and ``(2n,)``.
    """
    n = len(arm)
    k = np.zeros((2 * n, 2))
    offset = np.zeros(2 * n)
    for i in range(n):
        s = 1.0 if forward[i] else -1.0
        k[2 * i, 0] = s / (n * arm[i])
        k[2 * i + 1, 1] = s / (n * thrust_eq * arm[i])
        offset[2 * i] = thrust_eq
    return k, offset


@register
class MixerAllocator(Allocator):
    """Decentralised mixer.

    PVTOL: seed 000 eqs. 24 and 27 (``T_1 = T_0 + M/(2 l_1)``, ``δ_1 = N/(2 T_0 l_1)``, …), a
    static map of the absolute demand around the equilibrium thrust.

    Tiltrotor: the per-channel effector pairing of seed 002 Table 3 for the current flight phase
    (from the state's tilt and airspeed): each channel's moment change is shared equally by its
    effectors, each using only its own on-channel effectiveness; cross-coupling is ignored.
    """

    name: ClassVar[str] = "mixer"
    vehicles: ClassVar[tuple[str, ...]] = ("pvtol", "tiltrotor")

    def _setup(self) -> None:
        veh = self.vehicle
        if veh.name == "pvtol":
            p = veh.params
            self.K, self.offset = pvtol_mixer_matrix(p.arm, p.forward, p.thrust_eq)

    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        if self.vehicle.name == "pvtol":
            u = self.offset + self.K @ p.target
            u = np.where(p.free, u, p.u0)
        else:
            u = self._tiltrotor(p)
        return self._unconstrained_result(p, u, inside="mixed")

    def _tiltrotor(self, p: Problem) -> np.ndarray:
        veh = self.vehicle
        jac = self._jacobian(p)
        jac = jac * p.health[None, :]
        phase = flight_phase(np.degrees(p.x[12]), float(np.linalg.norm(p.x[3:6])))
        dv = p.target - p.f0
        du = np.zeros(veh.n_u)
        names = veh.actuator_names
        for c, channel in enumerate(CHANNELS):
            effectors = [names.index(e) for e in EFFECTOR_SETS[phase][channel]]
            usable = [j for j in effectors
                      if p.free[j] and abs(jac[c, j]) > 1e-9 * (1 + np.abs(jac[c]).max())]
            for j in usable:
                du[j] += dv[c] / (len(usable) * jac[c, j])
        return p.u0 + du
