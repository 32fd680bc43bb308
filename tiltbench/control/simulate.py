"""Integration of a vehicle's full dynamics over one control period."""

from __future__ import annotations

import numpy as np

from tiltbench.vehicles.base import Vehicle


def rk4_step(vehicle: Vehicle, x: np.ndarray, u: np.ndarray, dt: float,
             u_dot: np.ndarray | None = None, u_ddot: np.ndarray | None = None,
             substeps: int = 1) -> np.ndarray:
    """Advance ``x`` by ``dt`` with classical Runge–Kutta, actuators held over the period.

    Args:
        vehicle: Model whose ``dynamics`` is integrated.
        x: State, shape ``(..., n_x)``.
        u: Actuator positions, shape ``(..., n_u)``.
        dt: Period [s].
        u_dot: Actuator rates for the inertial terms, shape ``(..., n_u)``.
        u_ddot: Actuator accelerations, shape ``(..., n_u)``.
        substeps: RK4 steps per period.

    Returns:
        The state after ``dt``, same shape as ``x``.
    """
    h = dt / substeps
    for _ in range(substeps):
        k1 = vehicle.dynamics(x, u, u_dot, u_ddot)
        k2 = vehicle.dynamics(x + 0.5 * h * k1, u, u_dot, u_ddot)
        k3 = vehicle.dynamics(x + 0.5 * h * k2, u, u_dot, u_ddot)
        k4 = vehicle.dynamics(x + h * k3, u, u_dot, u_ddot)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x
