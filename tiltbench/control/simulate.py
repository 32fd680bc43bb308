"""Integration of a vehicle's full dynamics over one control period."""

from __future__ import annotations

import numpy as np

from tiltbench.vehicles.base import Vehicle


def rk4_step(vehicle: Vehicle, x: np.ndarray, u: np.ndarray, dt: float,
             u_dot: np.ndarray | None = None, u_ddot: np.ndarray | None = None,
             substeps: int = 1, extra: np.ndarray | None = None) -> np.ndarray:
    """Advance ``x`` by ``dt`` with classical Runge–Kutta, actuators held over the period.

    Args:
        vehicle: Model whose ``dynamics`` is integrated.
        x: State, shape ``(..., n_x)``.
        u: Actuator positions, shape ``(..., n_u)``.
        dt: Period [s].
        u_dot: Actuator rates for the inertial terms, shape ``(..., n_u)``.
        u_ddot: Actuator accelerations, shape ``(..., n_u)``.
        substeps: RK4 steps per period.
        extra: Constant term added to the state derivative over the period (external
            disturbances, e.g. a moment divided by the inertia), shape ``(..., n_x)``.

    Returns:
        The state after ``dt``, same shape as ``x``.
    """
    h = dt / substeps
    add = 0.0 if extra is None else extra

    u = np.asarray(u, dtype=float)
    if not (np.all(np.isfinite(u)) and u.shape[-1] == vehicle.n_u):
        raise ValueError("u: expected finite actuator positions of shape (..., n_u)")

    def f(xx: np.ndarray) -> np.ndarray:
        return vehicle.dynamics_unchecked(xx, u, u_dot, u_ddot) + add

    for _ in range(substeps):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x
