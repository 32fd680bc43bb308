"""Open-loop coupling matrix: what a unit demand on one axis does to every axis.

At each operating point ``(x, u0)`` (the vehicle's trims), the allocator is asked for
``v = f(x, u0) + s_j e_j`` — a step of ``s_j`` on axis ``j`` alone — and the achieved change
``f(x, u) − f(x, u0)`` through the nonlinear model, divided by ``s`` axis by axis, is column
``j`` of the matrix. A perfect allocator gives the identity; off-diagonal entries are the
cross-coupling it injects, diagonal entries below 1 the demand it could not meet.
"""

from __future__ import annotations

import numpy as np

from tiltbench.allocators.base import Allocator
from tiltbench.vehicles.base import Vehicle
from tiltbench.vehicles.profile import get_profile


def demand_scale(vehicle: Vehicle) -> np.ndarray:
    """Unit demand per axis: a quarter of the environment's ``pseudo_scale`` (its profile)."""
    return 0.25 * np.asarray(get_profile(vehicle).env.pseudo_scale, dtype=float)


def operating_points(vehicle: Vehicle) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """``(name, x, u0)`` at which the matrix is measured.

    The profile's points: the trim by default, for the tiltrotor every flight phase's trim.
    """
    return get_profile(vehicle).flight.points(vehicle)


def coupling_matrix(vehicle: Vehicle, allocator: Allocator,
                    scale: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Coupling matrix per operating point and their mean.

    Args:
        vehicle: The vehicle.
        allocator: The allocator (called without rate bounds).
        scale: Demand step per axis, ``(n_v,)`` (default :func:`demand_scale`).

    Returns:
        ``{point name: (n_v, n_v) matrix, …, "mean": mean over the points}``; entry ``(i, j)``
        is the achieved change on axis ``i`` per unit demanded on axis ``j``.
    """
    s = np.asarray(demand_scale(vehicle) if scale is None else scale, dtype=float)
    if s.shape != (vehicle.n_v,) or np.any(s <= 0):
        raise ValueError(f"scale: expected {vehicle.n_v} positive values")
    out: dict[str, np.ndarray] = {}
    for name, x, u0 in operating_points(vehicle):
        f0 = vehicle.pseudo_control(x, u0)
        mat = np.empty((vehicle.n_v, vehicle.n_v))
        for j in range(vehicle.n_v):
            allocator.reset()
            res = allocator.allocate(f0 + s[j] * np.eye(vehicle.n_v)[j], u0=u0, x=x)
            mat[:, j] = (vehicle.pseudo_control(x, res.u) - f0) / s
        out[name] = mat
    out["mean"] = np.mean([m for k, m in out.items()], axis=0)
    return out
