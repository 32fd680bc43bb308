"""Compiled row solves shared by several allocators (``Allocator.row_solver``).

A row solve does what an allocator's ``_solve`` does for one problem, as a numba function
``solve(jac0, target, f0, lower, upper, u0, health, x, state, init, params) -> (u,
iterations, status_code, detail)`` (see
:meth:`tiltbench.allocators.base.Allocator.row_solver`): the fused single call and
:class:`~tiltbench.allocators.batch.BatchAllocator` run it inside their compiled loops.
Status codes index :data:`~tiltbench.allocators.result.STATUSES`. The others live beside
their allocators: ``wls`` and ``wls_local`` (:func:`tiltbench.allocators.wls._wls_row`,
:func:`~tiltbench.allocators.wls._wls_local_row`), the minimum-norm ``piu``/``wpi`` and the
redistributing ``rpi`` (:func:`tiltbench.allocators.pinv.min_norm_row`,
:func:`~tiltbench.allocators.pinv.rpi_row`), the SQP
(:func:`tiltbench.allocators.sqp.sqp_row`), the adaptive ``svd``
(:func:`tiltbench.allocators.svd.adaptive_row`) and the network
(:func:`tiltbench.allocators.neural.neural_row`).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from tiltbench.allocators.result import STATUSES

OPTIMAL, SATURATED = STATUSES.index("optimal"), STATUSES.index("saturated")


@numba.njit(cache=True)
def _outside(u, lo, hi):  # pragma: no cover
    """Actuators of ``u`` outside ``[lo, hi]`` by more than 1e-12 (``_unconstrained_result``)."""
    count = 0
    for j in range(u.shape[0]):
        if u[j] < lo[j] - 1e-12 or u[j] > hi[j] + 1e-12:
            count += 1
    return count


class AffineParams(NamedTuple):
    """The map of :func:`affine_row`: ``u = offset + K target``.

    Attributes:
        offset: ``(n_u,)``.
        k: ``K``, ``(n_u, n_v)``.
    """

    offset: np.ndarray
    k: np.ndarray


@numba.njit(cache=True)
def affine_row(jac, target, f0, lo, hi, u0, health, x, state, init,
               params):  # pragma: no cover
    """A fixed affine map ``u = offset + K target``, fixed actuators at ``u0``.

    ``params``: :class:`AffineParams`. The static ``svd`` (seed 000 eq. 39, ``K = P⁺``) and the
    linear ``mixer``. Returns ``(u, 1, code, actuators out of bounds)``: ``saturated`` when
    ``u`` leaves the bounds.
    """
    offset, k_mat = params.offset, params.k
    n_u, n_v = k_mat.shape
    u = np.empty(n_u)
    for j in range(n_u):
        s = 0.0
        for i in range(n_v):
            s += k_mat[j, i] * target[i]
        u[j] = offset[j] + s if hi[j] > lo[j] else u0[j]
    out = _outside(u, lo, hi)
    return u, 1, SATURATED if out else OPTIMAL, out
