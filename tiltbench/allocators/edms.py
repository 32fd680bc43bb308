"""Effector distribution management by the remaining control ability index (seed 002 §III).

For each control channel the attainable moment of an effector set is the interval that its
effectors can reach from the current point within their bounds, through the local effectiveness;
its maximum magnitude is ξ. The remaining control ability index of a manoeuvring demand
``M_des`` (eq. 15) is ``ρ = (ξ − |M_des|) / ξ`` when the demand is attainable and
``−(|M_des| − ξ) / ξ`` when it is not.

The scheme (§III.B, with the 50 % margin and the 15 N m pitch demand of eqs. 16–17):

* a channel starts on its thrust-vectoring effector (pitch ``T_b``, roll ``T_n``, yaw ``A_b``);
* the aerodynamic surface joins (pitch ``A_t``, roll ``A_d``; yaw ``T_n``, which becomes a yaw
  effector as the rotors tilt) once the thrust-vectoring effector's ρ drops below the margin;
* the thrust-vectoring effector leaves once the surface alone has ρ ≥ margin.

Effectors that no channel uses are driven to their neutral value (0) and held there; the demand
is then handed to an inner allocator (``wls`` by default) on the active set.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from tiltbench.allocators.base import Allocator, make_allocator, register
from tiltbench.allocators.problem import Problem, as_floats, as_number
from tiltbench.vehicles.profile import get_profile


def rcai(demand: float, xi: float) -> float:
    """Remaining control ability index ρ(M_des, ξ) of seed 002 eq. 15 (a fraction)."""
    d = abs(float(demand))
    if xi <= 0.0:
        return -np.inf if d > 0 else 0.0
    return (xi - d) / xi


def attainable_max(col: np.ndarray, u0: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                   current: float) -> float:
    """ξ: largest moment magnitude a set of effectors reaches on one channel.

    Args:
        col: The channel's effectiveness for the set, shape ``(k,)``.
        u0: Current effector values, ``(k,)``.
        lo: Lower bounds, ``(k,)``.
        hi: Upper bounds, ``(k,)``.
        current: The moment the set produces now on the channel (its share of ``f(x, u0)``).
    """
    up = current + np.sum(np.where(col > 0, col * (hi - u0), col * (lo - u0)))
    down = current + np.sum(np.where(col > 0, col * (lo - u0), col * (hi - u0)))
    return float(max(abs(up), abs(down)))


@register
class EDMSAllocator(Allocator):
    """Effector distribution management by RCAI, around an inner allocator (seed 002 §III).

    Options:
        inner: Name of the inner allocator (default ``"wls"``).
        inner_options: Options for the inner allocator.
        demand: Manoeuvring moment demand per channel ``(roll, pitch, yaw)`` [N m]. Default:
            seed 002 eq. 16 with this vehicle's inertias, ``1.5 · J · 2α / t²`` for a 10°
            change in 0.7 s with the seed's 1.5 margin (the seed's 15 N m for pitch implies
            ``J_y ≈ 14 kg m²``, the model's value since its calibration to the seed).
        margin: RCAI threshold (default 0.5, seed 002 §III.B).
    """

    name: ClassVar[str] = "edms"
    requires: ClassVar[tuple[str, ...]] = ("schedule",)
    OPTIONS: ClassVar[dict[str, Any]] = {"inner": "wls", "inner_options": None,
                                         "demand": None, "margin": 0.5}

    def _setup(self) -> None:
        opt = self.options
        if not isinstance(opt["inner"], str):
            raise ValueError(f"inner: expected an allocator name, got {opt['inner']!r}")
        if opt["inner"] == self.name:
            raise ValueError("inner: edms cannot wrap itself")
        inner_options = opt["inner_options"] or {}
        if not isinstance(inner_options, dict):
            raise ValueError("inner_options: expected a mapping of the inner allocator's "
                             f"options, got {inner_options!r}")
        try:
            self.inner = make_allocator(opt["inner"], self.vehicle, **inner_options)
        except ValueError as exc:
            raise ValueError(f"inner: {exc}") from exc
        self.schedule = get_profile(self.vehicle).allocation.schedule
        if opt["demand"] is None:
            p = self.vehicle.params
            jerk = 1.5 * 2.0 * np.radians(10.0) / 0.7**2  # eq. 16 with the 1.5 margin
            self.demand = jerk * np.array([getattr(p, nm)
                                           for nm in self.schedule.demand_inertia])
        else:
            self.demand = as_floats("demand", opt["demand"])
        n_ch = len(self.schedule.channels)
        if self.demand.shape != (n_ch,) or np.any(self.demand <= 0):
            raise ValueError(f"demand: expected {n_ch} positive moments [N m]")
        self.margin = as_number("margin", opt["margin"], low=0.0, high=1.0, strict=True)
        self.names = self.vehicle.actuator_names
        self.last_rcai: dict[str, dict[str, float]] = {}
        self.last_active: tuple[str, ...] = ()

    def reset(self) -> None:
        self.inner.reset()

    def select(self, p: Problem, jac: np.ndarray) -> tuple[np.ndarray, dict[str, dict[str, float]]]:
        """Active-effector mask and the RCAI of each channel's effectors."""
        idx = {n: i for i, n in enumerate(self.names)}
        active = np.zeros(len(self.names), dtype=bool)
        report: dict[str, dict[str, float]] = {}
        sched = self.schedule
        for c, ch in enumerate(sched.channels):
            tv, sf = idx[sched.thrust_vectoring[ch]], idx[sched.surface[ch]]
            rho, xis = {}, {}
            for j in (tv, sf):
                col = jac[c, j:j + 1]
                cur = 0.0 if self.names[j] in sched.zero_share else float(col[0] * p.u0[j])
                # the remaining ability is over the position range, not this step's rate box
                xi = attainable_max(col, p.u0[j:j + 1], self.lower[j:j + 1],
                                    self.upper[j:j + 1], cur)
                rho[self.names[j]] = rcai(self.demand[c], xi)
                xis[j] = xi
            report[ch] = rho
            use_tv = rho[self.names[sf]] < self.margin  # surface alone not enough yet
            # thrust vectoring running out, and the surface has authority to add
            use_sf = rho[self.names[tv]] < self.margin and xis[sf] > 0.0
            if not use_tv and not use_sf:
                use_sf = xis[sf] > 0.0
                use_tv = not use_sf
            active[tv] |= use_tv
            active[sf] |= use_sf
        return active, report

    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        jac = self._jacobian(p)
        active, report = self.select(p, jac * p.health[None, :])
        self.last_rcai = report
        self.last_active = tuple(n for n, a in zip(self.names, active, strict=True) if a)
        neutral = np.clip(np.zeros(len(self.names)), p.lower, p.upper)
        pinned = ~p.free  # held (T_m) or failed: stay where the problem put them
        lo = np.where(active | pinned, p.lower, neutral)
        hi = np.where(active | pinned, p.upper, neutral)
        res = self.inner.allocate(p.v, u0=p.u0, x=p.x, health=np.where(pinned, 1.0, p.health),
                                  ydot0=p.v - p.target + p.f0, lower=lo, upper=hi)
        msg = f"active {list(self.last_active)}; inner {self.inner.name}: {res.message}"
        return res.u, int(res.iterations), str(res.status), msg
