"""PVTOL test bench with n co-linear tilting rotors (seed 000 §2.1).

Rotor ``i`` sits at arm ``l_i`` forward (FWD, α_i = 0) or aft (α_i = 1) of the pivot, spins
counter-clockwise (β_i = 0) or clockwise (β_i = 1), produces thrust ``T_i`` and the reaction
moment ``R_i = k_i T_i`` (eq. 1) and tilts by ``δ_i`` about the beam. The bench rotates in pitch
θ and yaw ψ only. Actuators ``u = [T_1, δ_1, …, T_n, δ_n]`` (N, rad; eq. 12), pseudo-control the
pitching and yawing moments ``v = [M, N]`` (N m; eq. 2), state ``x = [θ, ψ, q, r]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tiltbench.vehicles.actuators import ChannelSpec, first_order, second_order
from tiltbench.vehicles.base import Vehicle, check_array


@dataclass(frozen=True, kw_only=True)
class PVTOLParams:
    """Parameters of the PVTOL bench (defaults: the 2-rotor bench of seed 000 Table 1).

    Attributes:
        arm: Arm ``l_i`` of each rotor from the pivot [m]. paper 000 Table 1 (0.205).
        torque_ratio: Reaction-moment/thrust ratio ``k_i`` [m]. paper 000 Table 1 (0.0103).
        forward: True where the rotor is FWD of the pivot (α_i = 0), False aft (α_i = 1).
            paper 000 §2.1, eq. 5 (rotor 1 FWD, rotor 2 aft).
        ccw: True where the rotor turns CCW (β_i = 0), False CW (β_i = 1). paper 000 eq. 5.
        I_yy: Pitch inertia [kg m²]. estimate (0.008–0.020): two ≈0.125 kg modules at 0.205 m.
        I_zz: Yaw inertia [kg m²]. estimate (0.009–0.022), same build-up.
        thrust_eq: Equilibrium thrust per rotor ``T_0`` [N]. paper 000 Table 1.
        thrust_min: Minimum thrust per rotor [N].
        thrust_max: Maximum thrust per rotor [N]. estimate (2304 motor, 5" tri-blade, 12 V).
        tilt_max: Tilt range ±``tilt_max`` [rad]. estimate (bench geometry, ±30°).
        servo_rate_limit: Tilt servo rate limit [rad/s]. derived: MG995 0.20 s/60° at 4.8 V.
        servo_wn: Servo small-signal natural frequency [rad/s]. estimate (analog hobby servo).
        servo_zeta: Servo damping ratio [-]. estimate.
        servo_delay: Servo pure delay [s]. estimate (50 Hz PWM).
        motor_tau: Motor + ESC time constant [s]. estimate (0.02–0.045).
        control_dt: Control period [s]. paper 000 §2.2 (5 ms sampling).
        friction_pitch: Viscous friction on pitch (simulator only) [N m s/rad]. 0 by default;
            paper 000 §3.2 notes the real bench has friction.
        friction_yaw: Viscous friction on yaw (simulator only) [N m s/rad].
    """

    arm: tuple[float, ...] = (0.205, 0.205)
    torque_ratio: tuple[float, ...] = (0.0103, 0.0103)
    forward: tuple[bool, ...] = (True, False)
    ccw: tuple[bool, ...] = (True, False)
    I_yy: float = 0.012
    I_zz: float = 0.013
    thrust_eq: float = 4.12
    thrust_min: float = 0.0
    thrust_max: float = 7.0
    tilt_max: float = field(default=math.radians(30.0))
    servo_rate_limit: float = 5.2
    servo_wn: float = 25.0
    servo_zeta: float = 0.7
    servo_delay: float = 0.015
    motor_tau: float = 0.035
    control_dt: float = 0.005
    friction_pitch: float = 0.0
    friction_yaw: float = 0.0

    def __post_init__(self) -> None:
        n = len(self.arm)
        for nm in ("torque_ratio", "forward", "ccw"):
            if len(getattr(self, nm)) != n:
                got = len(getattr(self, nm))
                raise ValueError(f"{nm}: needs one entry per rotor ({n}), got {got}")
        if n < 1:
            raise ValueError("arm: at least one rotor is needed")
        if any(a <= 0 for a in self.arm):
            raise ValueError(f"arm: arms must be positive, got {self.arm}")
        if not self.thrust_min <= self.thrust_eq <= self.thrust_max:
            raise ValueError("thrust_eq: must lie within [thrust_min, thrust_max]")
        for nm in ("I_yy", "I_zz", "tilt_max", "control_dt", "motor_tau"):
            if getattr(self, nm) <= 0:
                raise ValueError(f"{nm}: must be positive")

    @property
    def n_rotors(self) -> int:
        """Number of rotors ``n``."""
        return len(self.arm)

    @classmethod
    def with_rotors(cls, n: int, **overrides: Any) -> PVTOLParams:
        """``n`` rotors alternating FWD-CCW / aft-CW with the Table 1 arm and torque ratio."""
        if not isinstance(n, int) or n < 1:
            raise ValueError(f"n_rotors: must be a positive integer, got {n!r}")
        base = {
            "arm": (0.205,) * n,
            "torque_ratio": (0.0103,) * n,
            "forward": tuple(i % 2 == 0 for i in range(n)),
            "ccw": tuple(i % 2 == 0 for i in range(n)),
        }
        base.update(overrides)
        return cls(**base)


class PVTOL(Vehicle):
    """PVTOL bench with n co-linear tilting rotors (seed 000)."""

    name = "pvtol"

    def __init__(self, params: PVTOLParams | None = None) -> None:
        super().__init__(params or PVTOLParams())
        p = self.params
        self._sa = tuple(1.0 if f else -1.0 for f in p.forward)  # (-1)^α_i
        self._sb = tuple(1.0 if c else -1.0 for c in p.ccw)  # (-1)^β_i

    @property
    def actuator_names(self) -> tuple[str, ...]:
        return tuple(nm for i in range(self.params.n_rotors) for nm in (f"T{i + 1}", f"d{i + 1}"))

    @property
    def actuator_units(self) -> tuple[str, ...]:
        return ("N", "rad") * self.params.n_rotors

    @property
    def pseudo_control_names(self) -> tuple[str, ...]:
        return ("M", "N")

    @property
    def pseudo_control_units(self) -> tuple[str, ...]:
        return ("N m", "N m")

    @property
    def state_names(self) -> tuple[str, ...]:
        return ("theta", "psi", "q", "r")

    @property
    def lower(self) -> np.ndarray:
        p = self.params
        return np.array([p.thrust_min, -p.tilt_max] * p.n_rotors)

    @property
    def upper(self) -> np.ndarray:
        p = self.params
        return np.array([p.thrust_max, p.tilt_max] * p.n_rotors)

    def _pseudo_control(self, ops: Any, xs: list, us: list) -> list:
        """Pitching and yawing moments, seed 000 eq. 2 (eq. 5 for the 2-rotor bench)."""
        p = self.params
        m_tot: Any = 0.0
        n_tot: Any = 0.0
        for i in range(p.n_rotors):
            t, d = us[2 * i], us[2 * i + 1]
            c, s = ops.cos(d), ops.sin(d)
            la, kb = p.arm[i] * self._sa[i], p.torque_ratio[i] * self._sb[i]
            m_tot = m_tot + t * (la * c - kb * s)
            n_tot = n_tot + t * (kb * c + la * s)
        return [m_tot, n_tot]

    def _dynamics(self, ops: Any, xs: list, us: list, uds: list, udds: list) -> list:
        """Pitch/yaw rigid-body dynamics, seed 000 eq. 19, plus optional viscous friction."""
        p = self.params
        _, _, q, r = xs
        m_tot, n_tot = self._pseudo_control(ops, xs, us)
        return [q, r, (m_tot - p.friction_pitch * q) / p.I_yy,
                (n_tot - p.friction_yaw * r) / p.I_zz]

    def propulsion_matrix(self, u: Any) -> np.ndarray:
        """Closed-form effectiveness ``P = A B C``, seed 000 eqs. 12–18, for any n.

        Args:
            u: Actuators ``[T_1, δ_1, …]``, shape ``(..., 2n)`` [N, rad].

        Returns:
            ``P``, shape ``(..., 2, 2n)``.
        """
        p = self.params
        ua = check_array("u", u, self.n_u)
        blocks = []
        for i in range(p.n_rotors):
            la, kb = p.arm[i] * self._sa[i], p.torque_ratio[i] * self._sb[i]
            a_i = np.array([[la, -kb], [kb, la]])  # eq. 14
            d, t = ua[..., 2 * i + 1], ua[..., 2 * i]
            c, s = np.cos(d), np.sin(d)
            b_i = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # eq. 16
            c_i = np.zeros((*t.shape, 2, 2))
            c_i[..., 0, 0], c_i[..., 1, 1] = 1.0, t  # eq. 18
            blocks.append(a_i @ b_i @ c_i)
        return np.concatenate(blocks, axis=-1)

    def trim(self, **kwargs: Any) -> tuple[np.ndarray, np.ndarray]:
        """Level rotors, thrusts closest to ``T_0`` with zero pitching and yawing moment.

        For the default layouts (balanced FWD/aft and CW/CCW) this is ``T_i = T_0``, δ_i = 0.
        """
        if kwargs:
            raise TypeError(f"trim() got unexpected keyword arguments {sorted(kwargs)}")
        p = self.params
        a = np.array([[p.arm[i] * self._sa[i] for i in range(p.n_rotors)],
                      [p.torque_ratio[i] * self._sb[i] for i in range(p.n_rotors)]])
        t0 = np.full(p.n_rotors, p.thrust_eq)
        thrust = t0 - np.linalg.pinv(a) @ (a @ t0)
        u0 = np.zeros(self.n_u)
        u0[0::2] = np.clip(thrust, p.thrust_min, p.thrust_max)
        return np.zeros(self.n_x), u0

    def actuator_channels(self) -> list[ChannelSpec]:
        """Motor: first-order lag; tilt servo: second order with delay and rate limit."""
        p = self.params
        motor = first_order(p.motor_tau, p.control_dt)
        servo = second_order(p.servo_wn, p.servo_zeta, p.control_dt, delay=p.servo_delay,
                             rate_limit=p.servo_rate_limit)
        return [motor, servo] * p.n_rotors
