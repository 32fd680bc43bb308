"""Plain X quadrotor: four fixed rotors, the classical airframe of drone RL benchmarks.

Four actuators ``u = [T1, T2, T3, T4]`` (rotor thrusts, N); pseudo-control the collective
thrust and the three body moments ``v = [T, M_x, M_y, M_z]`` (N, N m), linear in ``u``.
Rotors in FRD body axes at ``±l/√2`` (X layout): 1 front-right, 2 rear-right, 3 rear-left,
4 front-left; 1 and 3 turn counter-clockwise seen from above, 2 and 4 clockwise.

State ``x = [x_N, y_E, z_D, vx_N, vy_E, vz_D, φ, θ, ψ, p, q, r]`` as the quad-plane's (NED
position and velocity, ZYX Euler angles, FRD body rates). Thrust moments are ``r × F``
(right-hand rule), so more thrust on the front rotors pitches the nose up; a rotor turning
counter-clockwise seen from above reacts on the body with ``+k T`` about the down axis.

Defaults: the Crazyflie 2.x nano-quadrotor (values as used by the gym-pybullet-drones suite's
``cf2x`` model; ``docs/parameters.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from tiltbench.vehicles import frames as fr
from tiltbench.vehicles.actuators import ChannelSpec, first_order
from tiltbench.vehicles.base import Vehicle

SPIN = (1.0, -1.0, 1.0, -1.0)
"""+1 for the counter-clockwise rotors (1, 3), −1 for the clockwise ones (2, 4)."""

LAYOUT = ((1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0))
"""Signs of each rotor's (forward, right) position in the X layout."""


@dataclass(frozen=True, kw_only=True)
class QuadrotorParams:
    """Parameters of the X quadrotor (defaults: Crazyflie 2.x).

    Attributes:
        mass: Mass [kg]. Crazyflie 2.x (0.027).
        arm: Distance of each rotor from the centre [m]. Crazyflie 2.x (0.0397).
        I_xx: Roll inertia [kg m²]. Crazyflie 2.x (1.4e-5).
        I_yy: Pitch inertia [kg m²]. Crazyflie 2.x (1.4e-5).
        I_zz: Yaw inertia [kg m²]. Crazyflie 2.x (2.17e-5).
        torque_ratio: Reaction torque per thrust ``k = k_m / k_f`` [m]. derived from the
            Crazyflie 2.x coefficients (7.94e-12 / 3.16e-10).
        thrust_min: Minimum thrust per rotor [N].
        thrust_max: Maximum thrust per rotor [N]. derived: thrust-to-weight 2.25 of the
            Crazyflie 2.x model, shared by four rotors.
        motor_tau: Motor time constant [s]. estimate (brushed 7 mm motors, 15–30 ms).
        drag: Linear translational drag [N s/m] (simulator only). estimate (0: none).
        gravity: Gravity [m/s²].
        control_dt: Control period [s]. Crazyflie firmware attitude loop (500 Hz).
    """

    mass: float = 0.027
    arm: float = 0.0397
    I_xx: float = 1.4e-5
    I_yy: float = 1.4e-5
    I_zz: float = 2.17e-5
    torque_ratio: float = 7.94e-12 / 3.16e-10
    thrust_min: float = 0.0
    thrust_max: float = 2.25 * 0.027 * 9.81 / 4.0
    motor_tau: float = 0.02
    drag: float = 0.0
    gravity: float = 9.81
    control_dt: float = 0.002

    def __post_init__(self) -> None:
        for nm in ("mass", "arm", "I_xx", "I_yy", "I_zz", "thrust_max", "motor_tau",
                   "control_dt"):
            if not getattr(self, nm) > 0:
                raise ValueError(f"{nm}: must be positive, got {getattr(self, nm)}")
        if not 0 <= self.thrust_min < self.thrust_max:
            raise ValueError("thrust_min: must lie in [0, thrust_max)")
        if not 4 * self.thrust_max > self.mass * self.gravity:
            raise ValueError("thrust_max: four rotors cannot lift the mass")
        if self.drag < 0:
            raise ValueError("drag: must be non-negative")

    @property
    def rotor_positions(self) -> tuple[tuple[float, float, float], ...]:
        """Rotor positions in body FRD [m]. derived from ``arm`` and the X layout."""
        d = self.arm / math.sqrt(2.0)
        return tuple((sx * d, sy * d, 0.0) for sx, sy in LAYOUT)


class Quadrotor(Vehicle):
    """Plain X quadrotor with four fixed rotors."""

    name = "quadrotor"
    WIND_STATE = ((0, 1, 2), (3, 4, 5))  # NED position and velocity: aerodynamics in the air

    def __init__(self, params: QuadrotorParams | None = None) -> None:
        super().__init__(params or QuadrotorParams())

    @property
    def actuator_names(self) -> tuple[str, ...]:
        return ("T1", "T2", "T3", "T4")

    @property
    def actuator_units(self) -> tuple[str, ...]:
        return ("N",) * 4

    @property
    def pseudo_control_names(self) -> tuple[str, ...]:
        return ("T", "M_x", "M_y", "M_z")

    @property
    def pseudo_control_units(self) -> tuple[str, ...]:
        return ("N", "N m", "N m", "N m")

    @property
    def state_names(self) -> tuple[str, ...]:
        return ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r")

    @property
    def lower(self) -> np.ndarray:
        return np.full(4, self.params.thrust_min)

    @property
    def upper(self) -> np.ndarray:
        return np.full(4, self.params.thrust_max)

    def _pseudo_control(self, ops: Any, xs: list, us: list) -> list:
        """Collective thrust and the body moments ``r × F`` plus the rotors' reaction."""
        p = self.params
        total: Any = 0.0
        mx: Any = 0.0
        my: Any = 0.0
        mz: Any = 0.0
        for i, (rx, ry, _) in enumerate(p.rotor_positions):
            t = us[i]
            total = total + t
            mx = mx - ry * t  # (r × (0, 0, −T))_x
            my = my + rx * t  # (r × (0, 0, −T))_y
            mz = mz + SPIN[i] * p.torque_ratio * t
        return [total, mx, my, mz]

    def _dynamics(self, ops: Any, xs: list, us: list, uds: list, udds: list) -> list:
        """Rigid body in NED: thrust along −z body, gravity, linear drag, Euler equations."""
        p = self.params
        vel = xs[3:6]
        phi, theta, psi = xs[6:9]
        w = xs[9:12]
        total, mx, my, mz = self._pseudo_control(ops, xs, us)
        f_e = fr.matvec(fr.r_eb(ops, phi, theta, psi), [0.0, 0.0, -total])
        acc = [(f_e[k] - p.drag * vel[k]) / p.mass for k in range(3)]
        acc[2] = acc[2] + p.gravity
        wdot = fr.rigid_body_rates((p.I_xx, p.I_yy, p.I_zz), list(w), [mx, my, mz])
        return list(vel) + acc + fr.euler_rates(ops, phi, theta, list(w)) + wdot

    def trim(self, **kwargs: Any) -> tuple[np.ndarray, np.ndarray]:
        """Hover at rest: level attitude, thrusts that carry the weight with zero moments."""
        if kwargs:
            raise TypeError(f"trim() got unexpected keyword arguments {sorted(kwargs)}")
        p = self.params
        x0 = np.zeros(self.n_x)
        b = self.effectiveness(x0, np.zeros(4))
        u0 = np.linalg.solve(b, np.array([p.mass * p.gravity, 0.0, 0.0, 0.0]))
        return x0, u0

    def actuator_channels(self) -> list[ChannelSpec]:
        """Four first-order motors (thrust lag ``motor_tau``)."""
        return [first_order(self.params.motor_tau, self.params.control_dt)] * 4
