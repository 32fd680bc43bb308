"""Seed 001's eq. 9 problem as one named value for compiled code, and its cost terms.

``min_u ||W_v (f(x, u0 + h (u − u0)) − v_n)||² + ||γ_u^½ W_u (u − u_d)||²`` over the actuator
box, in normalised actuator units (actuator ``j`` divided by ``g_j``). The ``sqp`` kernel
(:mod:`tiltbench.allocators.sqp`) and the demand projection
(:mod:`tiltbench.allocators.projection`) both read it, so its pieces travel as one
:class:`Eq9` — a named tuple that numba passes by value and reads by field name — instead of
a dozen positional arrays whose order only the callers know.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from tiltbench.vehicles.compiled import model_eval


class Eq9(NamedTuple):
    """One eq. 9 problem (build it by keyword; every array C-contiguous float64).

    Attributes:
        model: The vehicle's :attr:`~tiltbench.vehicles.compiled.FastModel.handle`.
        x: State, ``(n_x,)``.
        u0: Current actuators, ``(n_u,)`` (physical units; the health blends from them).
        g: Normalising scale per actuator, ``(n_u,)``.
        h: Health per actuator in [0, 1], ``(n_u,)``.
        target: The demand ``v_n``, ``(n_v,)``.
        wv: Pseudo-control weights ``W_v``, ``(n_v,)``.
        wd: Actuator weights ``γ_u^½ W_u``, ``(n_u,)``.
        ud: Preferred actuators ``u_d``, ``(n_u,)`` (physical units).
        lower: Lower bounds of this problem, ``(n_u,)`` (physical units).
        upper: Upper bounds, ``(n_u,)``.

    The kernels that iterate divide ``ud``, ``lower`` and ``upper`` by ``g`` into their own
    work arrays, so building the problem allocates nothing.
    """

    model: tuple[int, int]
    x: np.ndarray
    u0: np.ndarray
    g: np.ndarray
    h: np.ndarray
    target: np.ndarray
    wv: np.ndarray
    wd: np.ndarray
    ud: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


@numba.njit(cache=True)
def actuator_term(un, udn, wd):  # pragma: no cover
    """``||wd (un − udn)||²``: eq. 9's actuator term in normalised units."""
    c = 0.0
    for j in range(un.shape[0]):
        r = wd[j] * (un[j] - udn[j])
        c += r * r
    return c


@numba.njit(cache=True)
def merit_at(p, un, v, jt, ubuf):  # pragma: no cover
    """``||W_v (f(x, u) − v_n)||²`` of :class:`Eq9` ``p`` at ``u = u0 + h (un g − u0)``.

    ``v`` ``(n_v,)`` and ``jt`` ``(n_u, n_v)`` (the transposed effectiveness) receive the
    model's value and Jacobian there; ``ubuf`` ``(n_u,)`` the delivered actuators.
    """
    u0, h, g, wv, target = p.u0, p.h, p.g, p.wv, p.target
    for j in range(un.shape[0]):
        ubuf[j] = u0[j] + h[j] * (un[j] * g[j] - u0[j])
    model_eval(p.model, p.x, ubuf, v, jt)
    c = 0.0
    for i in range(v.shape[0]):
        r = wv[i] * (v[i] - target[i])
        c += r * r
    return c

