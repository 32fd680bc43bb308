"""Thrust-efficiency energy model of seed 002 (eqs. 18–21, Table 4), with the ground effect.

Rotor power is thrust over thrust efficiency, ``P = T / η_m(σ)`` (eq. 18), with η_m in g/W
looked up against the throttle σ in Table 4 and interpolated linearly (held constant outside
the table's 0.1–1.0). Control-surface servo power follows the hinge moment
``M_w = C_w Q S_w c_w δ`` (eq. 21) through a linear torque-power curve (the seed's Fig. 12b is
not printed; its coefficients are estimates, see
:class:`~tiltbench.vehicles.tiltrotor.TiltrotorParams`).

Everything is written with the backend ops, so the same model is evaluated in numpy, CasADi and
torch.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tiltbench.vehicles.backend import NUMPY, Ops
from tiltbench.vehicles.wing import ground_effect_gain

G0 = 9.80665
"""Standard gravity [m/s²], converting N to grams-force."""

THROTTLE_GRID = tuple(round(0.1 * i, 1) for i in range(1, 11))
"""Throttle points of seed 002 Table 4."""

EFFICIENCY_RIGHT = (4.98, 4.54, 4.21, 3.84, 3.63, 3.28, 2.98, 2.81, 2.61, 2.25)
"""Right main rotor thrust efficiency [g/W], seed 002 Table 4."""

EFFICIENCY_LEFT = (5.03, 4.62, 4.28, 3.87, 3.69, 3.38, 3.08, 2.79, 2.58, 2.29)
"""Left main rotor thrust efficiency [g/W], seed 002 Table 4."""

EFFICIENCY_FAN = (1.79, 1.69, 1.61, 1.49, 1.40, 1.33, 1.26, 1.21, 1.15, 1.08)
"""Rear ducted fan thrust efficiency [g/W], seed 002 Table 4."""


def interp_uniform(ops: Ops, s: Any, grid: tuple[float, ...], values: tuple[float, ...]) -> Any:
    """Piecewise-linear interpolation on a uniform grid, clamped at the ends.

    Written as a sum of hat functions so that it runs on every backend.

    Args:
        ops: Backend.
        s: Query points, any batch shape.
        grid: Uniformly spaced, increasing abscissae.
        values: Ordinates at ``grid``.
    """
    h = grid[1] - grid[0]
    sc = ops.fmin(ops.fmax(s, grid[0]), grid[-1])
    out: Any = 0.0
    for gx, gy in zip(grid, values, strict=True):
        out = out + gy * ops.fmax(0.0, 1.0 - ops.fabs(sc - gx) / h)
    return out


def throttle(ops: Ops, thrust: Any, k_thrust: float) -> Any:
    """Throttle σ from thrust ``T = k σ²`` (seed 002 eqs. 43–44); zero for T ≤ 0."""
    return ops.sqrt(ops.fmax(thrust, 1e-12) / k_thrust)


def rotor_power(ops: Ops, thrust: Any, k_thrust: float, table: tuple[float, ...]) -> Any:
    """Electrical power of one rotor [W], seed 002 eq. 18 with Table 4.

    Args:
        ops: Backend.
        thrust: Rotor thrust [N] (negative values count as zero).
        k_thrust: Thrust fit coefficient ``k`` of ``T = k σ²`` [N].
        table: Thrust efficiency at :data:`THROTTLE_GRID` [g/W].
    """
    t_pos = ops.fmax(thrust, 0.0)
    eta = interp_uniform(ops, throttle(ops, thrust, k_thrust), THROTTLE_GRID, table)
    return t_pos * (1000.0 / G0) / eta


def servo_power(ops: Ops, deflection: Any, qbar: Any, hinge_coeff: float, area: float,
                chord: float, idle: float, per_torque: float) -> Any:
    """Servo power [W] from the hinge moment of eq. 21 and a linear torque-power curve.

    Args:
        ops: Backend.
        deflection: Surface deflection δ_w [rad].
        qbar: Dynamic pressure Q [Pa].
        hinge_coeff: Hinge moment coefficient C_w [1/rad].
        area: Surface area S_w [m²].
        chord: Surface mean chord c_w [m].
        idle: Power at zero hinge moment [W].
        per_torque: Slope of the torque-power curve [W/(N m)].
    """
    hinge = hinge_coeff * qbar * area * chord * deflection
    return idle + per_torque * ops.fabs(hinge)


def ground_effect_ratio(height: float | np.ndarray, diameter: float) -> float | np.ndarray:
    """Thrust gain in ground effect ``T_g / T``, seed 002 eq. 19.

    ``T_g/T = 1 + 0.01 x^(1 + 0.5 x)`` with ``x = 4 − (10/3)(H/D)``, for ``H/D < 1.2``
    (``x > 0``); 1 above that height.

    Args:
        height: Propeller height above the ground ``H`` [m].
        diameter: Propeller diameter ``D`` [m].
    """
    if diameter <= 0:
        raise ValueError(f"diameter: must be positive, got {diameter!r}")
    h = np.asarray(height, dtype=float)
    if np.any(h < 0):
        raise ValueError("height: must be non-negative")
    out = np.asarray(ground_effect_gain(NUMPY, h, diameter))
    return float(out) if out.ndim == 0 else out


def table_efficiency(sigma: np.ndarray, table: tuple[float, ...]) -> np.ndarray:
    """Numpy convenience: Table 4 efficiency at throttle ``sigma`` [g/W]."""
    return np.interp(np.clip(sigma, THROTTLE_GRID[0], THROTTLE_GRID[-1]), THROTTLE_GRID, table)
