"""Dual-axis tilting-rotor quad-plane (seed 001 §4.1 and appendix).

Twelve actuators ``u = [Ω1..Ω4, b1..b4, g1..g4]`` (rad/s, rad; eq. 12): rotor speeds, elevation
tilts (about body y) and azimuth tilts (about body x). Pseudo-control ``v`` = earth-frame linear
accelerations and body angular accelerations ``[ẍ, ÿ, z̈, ṗ, q̇, ṙ]`` (eq. 11).

State ``x = [x_N, y_E, z_D, vx_N, vy_E, vz_D, φ, θ, ψ, p, q, r]``: NED position and velocity,
ZYX Euler angles and FRD body rates. Euler angles because the seed's model, its allocator
(eqs. 18, 26, 29) and its Monte-Carlo ranges (Table 5) are written in them, and the hover and
transition envelope stays far from θ = ±90°.

Moment convention: thrust moments are ``r × F`` (right-hand rule in FRD). Seed 001 eq. 35
writes ``F × r``, which flips the sign of every thrust moment; we keep the physical sign so
that, e.g., more thrust on the front rotors pitches the nose up (``q̇ > 0``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tiltbench.vehicles import frames as fr
from tiltbench.vehicles import wing
from tiltbench.vehicles.actuators import ChannelSpec
from tiltbench.vehicles.base import Vehicle

SPIN = (1.0, -1.0, 1.0, -1.0)
"""``s_i``: +1 for rotors 1 and 3 (CCW seen from above), −1 for rotors 2 and 4."""


@dataclass(frozen=True, kw_only=True)
class QuadPlaneParams:
    """Quad-plane parameters. Defaults: the Gen-2 airframe the seed flew.

    Sources in ``docs/parameters.md``.

    Attributes:
        mass: Take-off mass [kg]. found (Gen-2 airframe, 2.33).
        I_xx: Roll inertia [kg m²]. found.
        I_yy: Pitch inertia [kg m²]. found.
        I_zz: Yaw inertia [kg m²]. found.
        l_1: Lateral arm of the front rotors [m]. found.
        l_2: Lateral arm of the rear rotors [m]. found.
        l_3: Rear arm [m]. found.
        l_4: Front arm [m]. found.
        l_z: Vertical offset of the rotors above the CG [m]. found (0).
        K_T: Thrust coefficient, ``T = K_T Ω²`` [N/(rad/s)²]. found.
        K_M: Torque coefficient, ``Q = K_M Ω²`` [N m/(rad/s)²]. found.
        J_p: Propeller inertia [kg m²]. found.
        I_tilt: Tilt-mechanism inertia about both axes [kg m²]. found.
        omega_min: Minimum rotor speed [rad/s]. paper 001 Table 2.
        omega_max: Maximum rotor speed [rad/s]. paper 001 Table 2.
        b_min: Minimum elevation [rad]. paper 001 Table 2 (−90°).
        b_max: Maximum elevation [rad]. paper 001 Table 2 (+25°).
        g_min: Minimum azimuth [rad]. paper 001 Table 2 (−45°).
        g_max: Maximum azimuth [rad]. paper 001 Table 2 (+45°).
        rho: Air density [kg/m³]. found.
        S: Wing area [m²]. found.
        c: Mean chord [m]. found.
        C_D0: Zero-lift drag coefficient [-]. found.
        k_CD: Induced drag factor, ``C_D = C_D0 + k_CD C_L²`` [-]. found.
        C_L_alpha: Lift slope [1/rad]. found.
        C_L0: Zero-α lift [-]. found (absent in the allocator model, 0).
        C_D90: Flat-plate normal-force coefficient past the stall [-]. estimate (Hoerner,
            plates of aspect ratio 5, as this wing's ``span / c``).
        alpha_stall: Stall angle of attack [rad]. estimate (15°; with the blending the lift peaks
            at 12.7°, ``C_L`` 1.04).
        stall_sharpness: Blending rate ``M`` of the stall sigmoid [1/rad]. Beard & McLain
            (2012) eq. 4.10 (50).
        prop_diameter: Propeller diameter [m], for the ground effect. derived (0.23: this
            ``K_T`` with a static thrust coefficient ``C_T = K_T (2π)² / (ρ D⁴) ≈ 0.1``).
        ground_height: Height of the rotors above the ground at ``z_D = 0`` [m]. estimate
            (10: the scenarios fly at altitude; a take-off from the ground sets a few cm).
        C_m0: Zero-α pitching moment [-]. found.
        C_m_alpha: Pitch stiffness [1/rad]. found.
        C_Y_beta: Side-force derivative [1/rad], simulator only. estimate (Skywalker X8).
        C_l_beta: Roll-moment derivative [1/rad], simulator only. estimate (Skywalker X8).
        C_l_p: Roll damping [-], simulator only. estimate (Skywalker X8).
        C_l_r: Roll due to yaw rate [-], simulator only. estimate (Skywalker X8).
        C_n_p: Yaw due to roll rate [-], simulator only. estimate (Skywalker X8).
        C_n_r: Yaw damping [-], simulator only. estimate (Skywalker X8).
        gravity: Gravitational acceleration [m/s²].
        control_dt: Control period [s]. paper 001 §4.2.4 (500 Hz).
    """

    mass: float = 2.33
    I_xx: float = 0.14
    I_yy: float = 0.13
    I_zz: float = 0.20
    l_1: float = 0.231
    l_2: float = 0.231
    l_3: float = 0.39
    l_4: float = 0.39
    l_z: float = 0.0
    K_T: float = 0.88e-5
    K_M: float = 1.3e-7
    J_p: float = 1.984e-5
    I_tilt: float = 2.16e-4
    omega_min: float = 100.0
    omega_max: float = 950.0
    b_min: float = field(default=math.radians(-90.0))
    b_max: float = field(default=math.radians(25.0))
    g_min: float = field(default=math.radians(-45.0))
    g_max: float = field(default=math.radians(45.0))
    rho: float = 1.225
    S: float = 0.57
    c: float = 0.3325
    C_D0: float = 0.38
    k_CD: float = 0.2
    C_L_alpha: float = 5.18
    C_L0: float = 0.0
    C_D90: float = 1.2
    alpha_stall: float = field(default=math.radians(15.0))
    stall_sharpness: float = 50.0
    prop_diameter: float = 0.23
    ground_height: float = 10.0
    C_m0: float = 0.01
    C_m_alpha: float = -0.1
    C_Y_beta: float = -0.22
    C_l_beta: float = -0.08
    C_l_p: float = -0.40
    C_l_r: float = 0.06
    C_n_p: float = 0.0
    C_n_r: float = -0.07
    gravity: float = 9.81
    control_dt: float = 0.002

    def __post_init__(self) -> None:
        for nm in ("mass", "I_xx", "I_yy", "I_zz", "K_T", "S", "c", "control_dt", "C_D90",
                   "alpha_stall", "stall_sharpness", "prop_diameter"):
            if not getattr(self, nm) > 0:
                raise ValueError(f"{nm}: must be positive, got {getattr(self, nm)}")
        for lo, hi in (("omega_min", "omega_max"), ("b_min", "b_max"), ("g_min", "g_max")):
            if getattr(self, lo) > getattr(self, hi):
                raise ValueError(f"{lo}, {hi}: lower bound exceeds upper bound")

    @property
    def span(self) -> float:
        """Wing span ``S / c`` [m]. derived."""
        return self.S / self.c

    @property
    def rotor_positions(self) -> tuple[tuple[float, float, float], ...]:
        """Rotor positions in body FRD [m]: 1 front-left, 2 front-right, 3 rear-right, 4 rear-left.

        Derived from the authors' model (``docs/parameters.md``).
        """
        return (
            (self.l_4, -self.l_1, -self.l_z),
            (self.l_4, self.l_1, -self.l_z),
            (-self.l_3, self.l_2, -self.l_z),
            (-self.l_3, -self.l_2, -self.l_z),
        )

    @classmethod
    def gen1(cls, **overrides: Any) -> QuadPlaneParams:
        """The earlier Gen-1 airframe (2.4 kg, the mass quoted in the seed's text). found.

        Tilt limits, aerodynamics and I_tilt are those of Gen-2 where Gen-1 gives none.
        """
        base: dict[str, Any] = dict(mass=2.4, I_xx=0.15, I_yy=0.115, I_zz=0.20, l_1=0.183,
                                    l_2=0.183, l_3=0.36, l_4=0.25, K_T=9.0e-6, omega_min=200.0,
                                    omega_max=900.0, C_m0=0.0)
        base.update(overrides)
        return cls(**base)


class QuadPlane(Vehicle):
    """Dual-axis tilting-rotor quad-plane (seed 001)."""

    name = "quadplane"
    WIND_STATE = ((0, 1, 2), (3, 4, 5))  # NED position and velocity: aerodynamics in the air
    SCENE_PARAMETERS = ("ground_height",)

    def __init__(self, params: QuadPlaneParams | None = None) -> None:
        super().__init__(params or QuadPlaneParams())

    @property
    def actuator_names(self) -> tuple[str, ...]:
        return tuple(f"{k}{i}" for k in ("W", "b", "g") for i in range(1, 5))

    @property
    def actuator_units(self) -> tuple[str, ...]:
        return ("rad/s",) * 4 + ("rad",) * 8

    @property
    def pseudo_control_names(self) -> tuple[str, ...]:
        return ("x_ddot", "y_ddot", "z_ddot", "p_dot", "q_dot", "r_dot")

    @property
    def pseudo_control_units(self) -> tuple[str, ...]:
        return ("m/s^2",) * 3 + ("rad/s^2",) * 3

    @property
    def state_names(self) -> tuple[str, ...]:
        return ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r")

    @property
    def lower(self) -> np.ndarray:
        p = self.params
        return np.array([p.omega_min] * 4 + [p.b_min] * 4 + [p.g_min] * 4)

    @property
    def upper(self) -> np.ndarray:
        p = self.params
        return np.array([p.omega_max] * 4 + [p.b_max] * 4 + [p.g_max] * 4)

    # -- shared pieces -------------------------------------------------------------------
    def _rotor_forces_moments(self, ops: Any, xs: list, us: list) -> tuple[list, list, list]:
        """Body thrust force, thrust moment (eq. 35, r × F) and drag torque (eq. 36).

        The thrust carries the ground-effect gain of seed 002 eq. 19 at the height
        ``ground_height − z_D`` (:func:`tiltbench.vehicles.wing.ground_effect_gain`; 1 above
        1.2 propeller diameters).
        """
        p = self.params
        gain = wing.ground_effect_gain(ops, p.ground_height - xs[2], p.prop_diameter)
        force, m_thrust, m_drag = [0.0] * 3, [0.0] * 3, [0.0] * 3
        rbps = []
        for i in range(4):
            omega, b, g = us[i], us[4 + i], us[8 + i]
            rbp = fr.r_bp(ops, b, g)
            rbps.append(rbp)
            w2 = omega * omega
            axis = [rbp[0][2], rbp[1][2], rbp[2][2]]  # R_bp e_z
            f_i = fr.scale(-p.K_T * w2 * gain, axis)  # eq. 31 in body axes
            force = fr.add(force, f_i)
            m_thrust = fr.add(m_thrust, fr.cross(list(p.rotor_positions[i]), f_i))
            m_drag = fr.add(m_drag, fr.scale(SPIN[i] * p.K_M * w2, axis))
        return force, fr.add(m_thrust, m_drag), rbps

    def _wing(self, ops: Any, alpha: Any) -> tuple[Any, Any]:
        """Lift and drag coefficients at ``alpha`` [rad], attached flow to flat plate."""
        p = self.params
        return wing.lift_drag_coefficients(
            ops, alpha, p.C_L0 + p.C_L_alpha * alpha, C_D0=p.C_D0, k_CD=p.k_CD, C_D90=p.C_D90,
            alpha_stall=p.alpha_stall, sharpness=p.stall_sharpness, C_L_alpha=p.C_L_alpha)

    def _pitching(self, ops: Any, alpha: Any) -> Any:
        """Pitching-moment coefficient at ``alpha`` [rad], attached flow to flat plate."""
        p = self.params
        return wing.pitching_moment_coefficient(
            ops, alpha, p.C_m0 + p.C_m_alpha * alpha, C_D90=p.C_D90,
            alpha_stall=p.alpha_stall, sharpness=p.stall_sharpness)

    def _angular(self, w: list, moment: list) -> list:
        p = self.params
        return fr.rigid_body_rates((p.I_xx, p.I_yy, p.I_zz), w, moment)

    # -- the allocator model (eq. 18) --------------------------------------------------------
    def _pseudo_control(self, ops: Any, xs: list, us: list) -> list:
        """Seed 001 eq. 18: thrust, drag torque and the wing's lift, drag and pitching moment.

        Aerodynamics of the allocator model (see ``docs/parameters.md``): ``α = θ − γ``, γ
        the flight path angle, no sideslip, ``L = Q C_L``, ``D = Q C_D`` with the seed's
        attached-flow polar ``C_L0 + C_Lα α``, ``C_D0 + k_CD C_L²`` blended into a flat plate
        past the stall (:func:`_wing`), ``M = Q c C_m`` with ``C_m0 + C_mα α`` blended into the
        plate's (:func:`_pitching`), ``Q = ½ ρ V² S``.
        """
        p = self.params
        vn, ve, vd, phi, theta, psi, pr, qr, rr = xs[3], xs[4], xs[5], *xs[6:12]
        reb = fr.r_eb(ops, phi, theta, psi)
        force_b, moment_b, _ = self._rotor_forces_moments(ops, xs, us)
        v2 = vn * vn + ve * ve + vd * vd
        gamma = ops.atan2(-vd, ops.sqrt(vn * vn + ve * ve))
        alpha = theta - gamma
        qbar = 0.5 * p.rho * v2 * p.S
        cl, cd = self._wing(ops, alpha)
        lift, drag = qbar * cl, qbar * cd
        f_aero_b = fr.matvec(fr.r_bw(ops, alpha, 0.0), [-drag, 0.0, -lift])
        f_e = fr.matvec(reb, fr.add(force_b, f_aero_b))
        acc = [f_e[0] / p.mass, f_e[1] / p.mass, f_e[2] / p.mass + p.gravity]
        m_aero = [0.0, qbar * p.c * self._pitching(ops, alpha), 0.0]
        wdot = self._angular([pr, qr, rr], fr.add(moment_b, m_aero))
        return acc + wdot

    # -- the full simulator model (eqs. 30–40) ----------------------------------------------
    def _dynamics(self, ops: Any, xs: list, us: list, uds: list, udds: list) -> list:
        """Full 6-DOF model, seed 001 eq. 30 with the moments of eqs. 34–40.

        Adds to the allocator model: body-frame α and sideslip β, side force and the lateral
        moments of eq. 34 (derivatives in ``docs/parameters.md``), propeller inertia ``M^i``
        (eq. 37), precession ``M^p`` (eq. 38), tilt inertia ``M^tilt`` (eq. 39) and the rotor
        inertial term ``M^r`` (eq. 40). ``uds``/``udds`` are the actuator rates and accelerations.

        Departure from eq. 39: the seed multiplies the tilt-inertia reaction by the spin factor
        ``(−1)^i``, but the torque a servo's acceleration of the rotor pod puts back into the
        airframe does not depend on which way the propeller spins. Every rotor here gets the
        reaction ``−R_bp [g̈ I_tilt, b̈ I_tilt, 0]`` (the seed's sign for rotors 1 and 3).
        """
        p = self.params
        vel = xs[3:6]
        phi, theta, psi = xs[6:9]
        w = xs[9:12]
        reb = fr.r_eb(ops, phi, theta, psi)
        vb = fr.matvec(fr.transpose(reb), vel)
        v2 = vb[0] * vb[0] + vb[1] * vb[1] + vb[2] * vb[2]
        vspeed = ops.sqrt(v2)
        alpha = ops.atan2(vb[2], vb[0])
        beta = ops.atan2(vb[1], ops.sqrt(vb[0] * vb[0] + vb[2] * vb[2]))
        qbar = 0.5 * p.rho * v2 * p.S
        cl, cd = self._wing(ops, alpha)
        lift, drag = qbar * cl, qbar * cd
        side = qbar * p.C_Y_beta * wing.sideslip_angle_term(ops, beta)
        f_aero_b = fr.matvec(fr.r_bw(ops, alpha, beta), [-drag, side, -lift])  # eqs. 32–33
        force_b, moment_b, rbps = self._rotor_forces_moments(ops, xs, us)
        f_e = fr.matvec(reb, fr.add(force_b, f_aero_b))
        acc = [f_e[0] / p.mass, f_e[1] / p.mass, f_e[2] / p.mass + p.gravity]
        # eq. 34; Q b (b / 2V)(C p + C r) written as ¼ ρ V S b² (…) to stay finite at V = 0.
        span = p.span
        damp = 0.25 * p.rho * vspeed * p.S * span * span
        m_aero = [
            qbar * span * p.C_l_beta * beta + damp * (p.C_l_p * w[0] + p.C_l_r * w[2]),
            qbar * p.c * self._pitching(ops, alpha),
            damp * (p.C_n_p * w[0] + p.C_n_r * w[2]),
        ]
        extra: list = [0.0, 0.0, 0.0]
        for i in range(4):
            rbp = rbps[i]
            axis = [rbp[0][2], rbp[1][2], rbp[2][2]]
            sgn = -SPIN[i]  # (-1)^i of eqs. 37–40
            h_i = fr.scale(sgn * p.J_p * us[i], axis)  # propeller angular momentum
            m_i = fr.scale(-sgn * p.J_p * uds[i], axis)  # eq. 37
            m_p = fr.cross(h_i, [uds[8 + i], uds[4 + i], 0.0])  # eq. 38
            m_tilt = fr.scale(-1.0, fr.matvec(rbp, [udds[8 + i] * p.I_tilt,
                                                    udds[4 + i] * p.I_tilt, 0.0]))  # eq. 39
            m_r = fr.scale(-1.0, fr.cross(list(w), h_i))  # eq. 40
            extra = fr.add(extra, m_i, m_p, m_tilt, m_r)
        wdot = self._angular(list(w), fr.add(moment_b, m_aero, extra))
        return list(vel) + acc + fr.euler_rates(ops, phi, theta, list(w)) + wdot

    def measured_pseudo_control(self, x: np.ndarray, u: np.ndarray, u_dot: np.ndarray,
                                u_ddot: np.ndarray) -> np.ndarray:
        """The pseudo-control an IMU would measure: INDI's ``ẏ0`` (seed 001 eqs. 4–9).

        Earth-frame linear and body angular accelerations of the *full* model (eq. 30), at the
        actual actuator positions, rates and accelerations.
        """
        return self.dynamics(x, u, u_dot, u_ddot)[..., list(self.MEASURED_STATE)]

    MEASURED_STATE = (3, 4, 5, 9, 10, 11)
    """State-derivative elements an IMU measures: earth-frame linear, body angular
    accelerations (the pseudo-control of eqs. 10/18)."""

    # -- trim and actuators --------------------------------------------------------------
    def trim(self, **kwargs: Any) -> tuple[np.ndarray, np.ndarray]:
        """Hover at rest: level attitude, tilts zero, exact hover rotor speeds.

        The four hover equations (vertical force, roll, pitch, yaw) are linear in Ω², so they
        are solved exactly.

        Raises:
            ValueError: when the hover thrusts fall outside the rotor-speed limits.
        """
        if kwargs:
            raise TypeError(f"trim() got unexpected keyword arguments {sorted(kwargs)}")
        p = self.params
        x0 = np.zeros(self.n_x)
        rows = [2, 3, 4, 5]
        base = np.zeros(self.n_u)
        v_base = self.pseudo_control(x0, base)[rows]
        cols = []
        for i in range(4):
            u = base.copy()
            u[i] = 1.0 / math.sqrt(p.K_T)  # unit thrust: pseudo-control is linear in Ω²
            cols.append(self.pseudo_control(x0, u)[rows] - v_base)
        thrust = np.linalg.solve(np.array(cols).T, -v_base)
        if np.any(thrust <= 0):
            raise ValueError(f"params: no positive hover thrusts for this geometry ({thrust})")
        u0 = base.copy()
        u0[:4] = np.sqrt(thrust / p.K_T)
        if np.any(u0[:4] < p.omega_min) or np.any(u0[:4] > p.omega_max):
            raise ValueError(f"params: hover rotor speeds {u0[:4]} outside the speed limits")
        return x0, u0

    def actuator_channels(self) -> list[ChannelSpec]:
        """Seed 001 eqs. 22–24 at 500 Hz: motor lag, elevation and azimuth servos."""
        motor = ChannelSpec(num=(0.0, 0.05824, 0.0), den=(1.0, -0.9418, 0.0), dt=0.002)
        elev = ChannelSpec(num=(0.0, 0.006779, 0.006384), den=(1.0, -1.822, 0.8353), dt=0.002,
                           delay=0.012, rate_limit=11.34)
        azim = ChannelSpec(num=(0.0, 0.00386, 0.003679), den=(1.0, -1.858, 0.8659), dt=0.002,
                           delay=0.012, rate_limit=9.95)
        return [motor] * 4 + [elev] * 4 + [azim] * 4
