"""Tiltrotor with tilting main rotors, a swinging ducted tail fan and elevons (seed 002).

Allocated actuators ``u = [T_m, T_n, T_b, A_b, A_t, A_d]`` (N, N, N, rad, rad, rad): the
synchronous and differential main-rotor thrust (eq. 8, ``T_r = T_m + T_n``,
``T_l = T_m − T_n``), the fan thrust and swing angle, and the elevator and aileron parts of the
elevons (eq. 10, ``A_ar = A_t + A_d``, ``A_al = A_t − A_d``). The main-rotor tilt ``A_rl`` is not
allocated: the flight phase schedules it, so it is the last state element.

State ``x = [x_N, y_E, z_D, vx_N, vy_E, vz_D, φ, θ, ψ, p, q, r, A_rl]``; pseudo-control the
three body moments ``[M_x, M_y, M_z]`` (N m, eq. 12) from the full thrust-vectoring moment of
eq. 7 (including the fan's vertical offset ``h``, which eq. 9 drops) plus the elevon
aerodynamic moments of eq. 11 as functions of airspeed, α, β and body rates.

Moment convention: ``r × F`` in FRD. Seed 002 eq. 7 expands ``F × r``, which flips every
thrust-moment sign (e.g. its ``M_tx = 2 L T_n cos A_rl``); here ``∂M_x/∂T_n = −2 L cos A_rl``
(more thrust on the right rotor rolls left), the physical sign. The structure of eq. 9 is
unchanged: in hover ``T_n`` acts on roll, ``T_b`` on pitch and ``A_b`` on yaw.

Geometry, inertia and aerodynamic derivatives are not in the seed: they are documented
estimates (``docs/parameters.md``) and stay overridable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numba
import numpy as np
from scipy import optimize

from tiltbench.vehicles import energy, wing
from tiltbench.vehicles import frames as fr
from tiltbench.vehicles.actuators import ChannelSpec, first_order, second_order
from tiltbench.vehicles.base import Vehicle

PHASES: dict[str, tuple[float, float]] = {
    "vtol": (0.0, 0.0),
    "transition_1": (5.0, 5.0),
    "transition_2": (27.5, 16.5),
    "transition_3": (67.5, 28.0),
    "level": (90.0, 33.0),
}
"""Representative (tilt [deg], airspeed [m/s]) of each flight phase of seed 002 Table 3."""


EFFECTOR_SETS: dict[str, dict[str, tuple[str, ...]]] = {
    "vtol": {"roll": ("T_n",), "pitch": ("T_b",), "yaw": ("A_b",)},
    "transition_1": {"roll": ("T_n",), "pitch": ("T_b",), "yaw": ("A_b",)},
    "transition_2": {"roll": ("T_n", "A_d"), "pitch": ("T_b", "A_t"), "yaw": ("A_b", "T_n")},
    "transition_3": {"roll": ("A_d",), "pitch": ("A_t",), "yaw": ("T_n",)},
    "level": {"roll": ("A_d",), "pitch": ("A_t",), "yaw": ("T_n",)},
}
"""Effectors of each control channel per flight phase, seed 002 Table 3. ``T_m`` (the
synchronous thrust) is in no channel: the outer loop commands it for lift and speed."""

CHANNELS = ("roll", "pitch", "yaw")
"""Control channels in pseudo-control order ``[M_x, M_y, M_z]``."""


PHASE_NAMES: tuple[str, ...] = tuple(PHASES)
"""The phases in flight order: :func:`phase_index` indexes this tuple."""


@numba.njit(cache=True)
def phase_index(tilt_deg: float, airspeed: float) -> int:  # pragma: no cover - compiled
    """Index in :data:`PHASE_NAMES` of :func:`flight_phase` (compiled, callable from numba)."""
    if tilt_deg < 5.0 and airspeed < 5.0:
        return 0
    if tilt_deg < 10.0 and airspeed < 10.0:
        return 1
    if tilt_deg < 45.0 and airspeed < 23.0:
        return 2
    if tilt_deg < 90.0 - 1e-9 or airspeed < 33.0:
        return 3
    return 4


@numba.njit(cache=True)
def state_phase_index(x: np.ndarray) -> int:  # pragma: no cover - compiled
    """:func:`phase_index` of a state ``(13,)``: tilt ``x[12]`` [rad], airspeed ``|x[3:6]|``."""
    speed = np.sqrt(x[3] * x[3] + x[4] * x[4] + x[5] * x[5])
    return phase_index(x[12] * (180.0 / np.pi), speed)


def flight_phase(tilt_deg: float, airspeed: float) -> str:
    """Flight phase of seed 002 Table 3 for a main-rotor tilt [deg] and airspeed [m/s].

    The table's ranges overlap at their edges and do not cover every (tilt, speed) pair; the
    phase is the first whose tilt *or* speed bound is not yet passed, in flight order
    (:func:`phase_index`).
    """
    return PHASE_NAMES[phase_index(float(tilt_deg), float(airspeed))]


def state_phase(x: Any) -> str:
    """:func:`flight_phase` of a state: tilt from ``x[12]`` [rad], airspeed ``|x[3:6]|``."""
    return PHASE_NAMES[state_phase_index(np.ascontiguousarray(x, dtype=float))]


@numba.njit(cache=True)
def energy_coefficients_row(x: np.ndarray, u: np.ndarray, consts: np.ndarray,
                            grid: np.ndarray, tables: np.ndarray) -> np.ndarray:  # pragma: no cover
    """:meth:`Tiltrotor.energy_coefficients`, compiled (its one implementation).

    Args:
        x: State, ``(13,)``.
        u: Actuators, ``(6,)``.
        consts: ``[k_main, k_fan, rho, hinge_coeff, elevon_area, elevon_chord,
            servo_power_per_torque, servo_idle_power]``.
        grid: Table 4's throttle points, ``(10,)``.
        tables: Table 4's efficiencies [g/W], rows right rotor, left rotor, fan, ``(3, 10)``.

    Returns:
        ``1/η_i`` per actuator, ``(6,)``.
    """
    k_main, k_fan, rho = consts[0], consts[1], consts[2]
    sig_r = np.sqrt(max(u[0] + u[1], 0.0) / k_main)
    sig_l = np.sqrt(max(u[0] - u[1], 0.0) / k_main)
    sig_b = np.sqrt(max(u[2], 0.0) / k_fan)
    per_n = 1000.0 / energy.G0
    lo, hi = grid[0], grid[-1]
    c_r = per_n / np.interp(min(max(sig_r, lo), hi), grid, tables[0])
    c_l = per_n / np.interp(min(max(sig_l, lo), hi), grid, tables[1])
    c_b = per_n / np.interp(min(max(sig_b, lo), hi), grid, tables[2])
    qbar = 0.5 * rho * (x[3] * x[3] + x[4] * x[4] + x[5] * x[5])
    hinge = consts[3] * qbar * consts[4] * consts[5]  # N m per rad
    c_servo = max(consts[6] * hinge, consts[7])
    out = np.empty(6)
    out[0] = out[1] = 0.5 * (c_r + c_l)
    out[2] = c_b
    out[3] = consts[7]
    out[4] = out[5] = 2.0 * c_servo  # A_t, A_d move both elevons
    return out


@dataclass(frozen=True, kw_only=True)
class TiltrotorParams:
    """Tiltrotor parameters (``docs/parameters.md``). Tags: paper / derived / estimate.

    Attributes:
        mass: Mass [kg]. estimate: hover at σ ≈ 1.0 on the main rotors. The seed's "about
            31 kg" of hover lift needs σ > 1.2 through eq. 43, so it is not used.
        J_x: Roll inertia [kg m²]. estimate (±50 %).
        J_y: Pitch inertia [kg m²]. derived from paper 002 eq. 16: its 10 N m for a 10° change
            of α in 0.7 s is ``J_y · 2α / t²``, so ``J_y = 14.0`` (3.5 before calibration).
        J_z: Yaw inertia [kg m²]. derived: a thin airframe's ``J_x + J_y`` (the inertia
            triangle ``J_z ≥ J_y − J_x`` needs at least 10 once ``J_y`` is 14; 7.0 before).
        L: Lateral offset of each main rotor [m]. estimate.
        n: Main rotors ahead of the CG [m]. estimate.
        l: Fan arm behind the CG [m]. derived from paper 002 §III.B: the ducted fan's largest
            pitch moment is 29.5 N m, ``l · k_fan σ_max² = l · 11.52 N``, so 2.56 (1.2 before,
            13.8 N m).
        h: Fan below the rotor plane [m]. estimate.
        k_main: Main-rotor thrust fit, ``T = k σ²`` [N]. paper 002 eq. 43 (104).
        k_fan: Fan thrust fit [N]. paper 002 eq. 44 (8).
        sigma_max: Maximum throttle [-]. derived from PWM ``1100 + 750σ`` (eq. 45) and a
            2000 µs ESC maximum.
        T_n_max: Differential thrust range ±T_n_max [N]. estimate (a fifth of the rotor range).
        tilt_min: Minimum main-rotor tilt [rad]. paper 002 §II.A (−10°).
        tilt_max: Maximum main-rotor tilt [rad]. paper 002 §II.A (90°).
        A_b_max: Fan swing range ±[rad]. paper 002 §II.A (45°).
        A_t_max: Elevator range ±[rad]. paper 002 §III.A (10°).
        A_d_max: Aileron range ±[rad]. derived: |A_t| + |A_d| ≤ 20° elevon travel.
        prop_diameter: Main propeller diameter [m]. paper 002 §IV.A (0.91).
        rho: Air density [kg/m³].
        S: Wing area [m²]. estimate.
        span: Wing span [m]. estimate.
        chord: Mean chord [m]. estimate.
        C_L0: Zero-α lift [-]. estimate (level flight at α ≈ 2°, as seed 002 Fig. 15).
        C_L_alpha: Lift slope [1/rad]. estimate.
        C_L_de: Lift per elevator [1/rad]. estimate (flying-wing comparables).
        C_D0: Zero-lift drag [-]. estimate (≈3 kg of thrust in level flight, seed 002 §V.B).
        k_CD: Induced drag factor [-]. estimate.
        C_D90: Flat-plate normal-force coefficient past the stall [-]. estimate (Hoerner,
            plates of aspect ratio 5–7, as this wing's ``span² / S``).
        alpha_stall: Stall angle of attack [rad]. estimate (15°; the lift peaks at 12.5°,
            ``C_L`` 1.05 without elevator).
        stall_sharpness: Blending rate ``M`` of the stall sigmoid [1/rad]. Beard & McLain
            (2012) eq. 4.10 (50).
        ground_height: Height of the main rotors above the ground at ``z_D = 0`` [m]. estimate
            (20: the transition is flown at altitude; on its gear the rotors stand 0.8 m up,
            seed 002 §IV.A).
        C_Y_beta: Side force [1/rad]. estimate.
        C_m0: Zero-α pitching moment [-]. estimate.
        C_m_alpha: Pitch stiffness [1/rad]. estimate.
        C_m_q: Pitch damping [-]. estimate.
        C_m_de: Pitch per elevator [1/rad]. derived from paper 002 §III.B: the elevator's
            largest pitch moment is 33 N m at 23 m/s, ``Q S c |C_m_de| A_t_max``, so −1.459
            (−0.25 before, 5.7 N m).
        C_l_beta: Roll per sideslip [1/rad]. estimate.
        C_l_p: Roll damping [-]. estimate.
        C_l_r: Roll per yaw rate [-]. estimate.
        C_l_da: Roll per aileron [1/rad]. estimate (flying-wing comparables).
        C_n_beta: Yaw per sideslip [1/rad]. estimate.
        C_n_p: Yaw per roll rate [-]. estimate.
        C_n_r: Yaw damping [-]. estimate.
        C_n_da: Yaw per aileron [1/rad]. estimate (flying-wing comparables).
        hinge_coeff: Elevon hinge-moment coefficient C_w [1/rad] (eq. 21). estimate.
        elevon_area: Area of one elevon S_w [m²]. estimate.
        elevon_chord: Elevon chord c_w [m]. estimate.
        servo_idle_power: Servo power at zero load [W]. estimate (Fig. 12b not printed).
        servo_power_per_torque: Servo torque-power slope [W/(N m)]. estimate.
        main_tau: Main rotor thrust time constant [s]. estimate.
        fan_tau: Fan thrust time constant [s]. estimate.
        servo_wn: Fan-swing and elevon servo natural frequency [rad/s]. estimate.
        servo_zeta: Servo damping ratio [-]. estimate.
        servo_delay: Servo pure delay [s]. estimate.
        fan_servo_rate: Fan swing rate limit [rad/s]. estimate.
        elevon_rate: Elevon rate limit [rad/s]. estimate.
        gravity: Gravitational acceleration [m/s²].
        control_dt: Control period [s]. paper 002 §I: flight control at 200–400 Hz.
    """

    mass: float = 22.0
    J_x: float = 4.0
    J_y: float = 14.0
    J_z: float = 18.0
    L: float = 0.65
    n: float = 0.05
    l: float = 2.56  # noqa: E741 - the seed's symbol
    h: float = 0.15
    k_main: float = 104.0
    k_fan: float = 8.0
    sigma_max: float = 1.2
    T_n_max: float = 30.0
    tilt_min: float = field(default=math.radians(-10.0))
    tilt_max: float = field(default=math.radians(90.0))
    A_b_max: float = field(default=math.radians(45.0))
    A_t_max: float = field(default=math.radians(10.0))
    A_d_max: float = field(default=math.radians(10.0))
    prop_diameter: float = 0.91
    rho: float = 1.225
    S: float = 1.0
    span: float = 2.6
    chord: float = 0.40
    C_L0: float = 0.16
    C_L_alpha: float = 4.5
    C_L_de: float = 0.27
    C_D0: float = 0.03
    k_CD: float = 0.06
    C_D90: float = 1.2
    alpha_stall: float = field(default=math.radians(15.0))
    stall_sharpness: float = 50.0
    ground_height: float = 20.0
    C_Y_beta: float = -0.3
    C_m0: float = 0.0
    C_m_alpha: float = -0.3
    C_m_q: float = -4.0
    C_m_de: float = -1.459
    C_l_beta: float = -0.08
    C_l_p: float = -0.45
    C_l_r: float = 0.10
    C_l_da: float = 0.14
    C_n_beta: float = 0.05
    C_n_p: float = -0.02
    C_n_r: float = -0.05
    C_n_da: float = -0.0035
    hinge_coeff: float = 0.6
    elevon_area: float = 0.08
    elevon_chord: float = 0.10
    servo_idle_power: float = 0.5
    servo_power_per_torque: float = 6.0
    main_tau: float = 0.08
    fan_tau: float = 0.04
    servo_wn: float = 25.0
    servo_zeta: float = 0.7
    servo_delay: float = 0.01
    fan_servo_rate: float = 5.0
    elevon_rate: float = 6.0
    gravity: float = 9.81
    control_dt: float = 0.005

    def __post_init__(self) -> None:
        for nm in ("mass", "J_x", "J_y", "J_z", "L", "l", "k_main", "k_fan", "sigma_max",
                   "S", "span", "chord", "control_dt", "prop_diameter", "C_D90", "alpha_stall",
                   "stall_sharpness"):
            if not getattr(self, nm) > 0:
                raise ValueError(f"{nm}: must be positive, got {getattr(self, nm)}")
        if self.tilt_min > self.tilt_max:
            raise ValueError("tilt_min, tilt_max: lower bound exceeds upper bound")

    @property
    def main_thrust_max(self) -> float:
        """Maximum thrust of one main rotor ``k σ_max²`` [N]. derived."""
        return self.k_main * self.sigma_max**2

    @property
    def fan_thrust_max(self) -> float:
        """Maximum fan thrust [N]. derived."""
        return self.k_fan * self.sigma_max**2


class Tiltrotor(Vehicle):
    """Tiltrotor with tilting main rotors, swinging ducted tail fan and elevons (seed 002)."""

    name = "tiltrotor"
    WIND_STATE = ((0, 1, 2), (3, 4, 5))  # NED position and velocity: aerodynamics in the air
    SCENE_PARAMETERS = ("ground_height",)

    def __init__(self, params: TiltrotorParams | None = None) -> None:
        super().__init__(params or TiltrotorParams())

    @property
    def actuator_names(self) -> tuple[str, ...]:
        return ("T_m", "T_n", "T_b", "A_b", "A_t", "A_d")

    @property
    def actuator_units(self) -> tuple[str, ...]:
        return ("N", "N", "N", "rad", "rad", "rad")

    @property
    def pseudo_control_names(self) -> tuple[str, ...]:
        return ("M_x", "M_y", "M_z")

    @property
    def pseudo_control_units(self) -> tuple[str, ...]:
        return ("N m",) * 3

    @property
    def state_names(self) -> tuple[str, ...]:
        return ("x", "y", "z", "vx", "vy", "vz", "phi", "theta", "psi", "p", "q", "r", "A_rl")

    @property
    def lower(self) -> np.ndarray:
        p = self.params
        return np.array([0.0, -p.T_n_max, 0.0, -p.A_b_max, -p.A_t_max, -p.A_d_max])

    @property
    def upper(self) -> np.ndarray:
        p = self.params
        return np.array([p.main_thrust_max, p.T_n_max, p.fan_thrust_max, p.A_b_max, p.A_t_max,
                         p.A_d_max])

    # -- physics ---------------------------------------------------------------------------
    def _air(self, ops: Any, xs: list) -> tuple[Any, Any, Any, Any, list]:
        """Airspeed² [m²/s²], airspeed, α, β [rad] and R_eb from the state (no wind)."""
        reb = fr.r_eb(ops, xs[6], xs[7], xs[8])
        vb = fr.matvec(fr.transpose(reb), xs[3:6])
        v2 = vb[0] * vb[0] + vb[1] * vb[1] + vb[2] * vb[2]
        alpha = ops.atan2(vb[2], vb[0])
        beta = ops.atan2(vb[1], ops.sqrt(vb[0] * vb[0] + vb[2] * vb[2]))
        return v2, ops.sqrt(v2), alpha, beta, reb

    def _forces_moments(self, ops: Any, xs: list, us: list) -> tuple[list, list, list]:
        """Body force [N], body moment [N m] and R_eb.

        The main rotors' thrust carries the ground-effect gain of seed 002 eq. 19 at the height
        ``ground_height − z_D`` (1 above 1.2 diameters; the ducted fan has none). The wing's
        polar is blended into a flat plate past the stall (:mod:`tiltbench.vehicles.wing`).
        """
        p = self.params
        t_m, t_n, t_b, a_b, a_t, a_d = us
        tilt = xs[12]
        pr, qr, rr = xs[9], xs[10], xs[11]
        gain = wing.ground_effect_gain(ops, p.ground_height - xs[2], p.prop_diameter)
        t_r, t_l = (t_m + t_n) * gain, (t_m - t_n) * gain  # eq. 8
        ca_, sa = ops.cos(tilt), ops.sin(tilt)
        f_r = [t_r * sa, 0.0, -t_r * ca_]
        f_l = [t_l * sa, 0.0, -t_l * ca_]
        f_b = [0.0, t_b * ops.sin(a_b), -t_b * ops.cos(a_b)]
        m_thrust = fr.add(  # eq. 7, as r × F
            fr.cross([p.n, p.L, 0.0], f_r),
            fr.cross([p.n, -p.L, 0.0], f_l),
            fr.cross([-p.l, 0.0, p.h], f_b),
        )
        v2, vs, alpha, beta, reb = self._air(ops, xs)
        qbar = 0.5 * p.rho * v2
        qs = qbar * p.S
        # Rate terms Q S b (b / 2V) C p as ¼ ρ V S b² C p, finite at V = 0.
        db = 0.25 * p.rho * vs * p.S * p.span * p.span
        dc = 0.25 * p.rho * vs * p.S * p.chord * p.chord
        m_aero = [  # eq. 11
            qs * p.span * (p.C_l_beta * beta + p.C_l_da * a_d) + db * (p.C_l_p * pr + p.C_l_r * rr),
            qs * p.chord * wing.pitching_moment_coefficient(
                ops, alpha, p.C_m0 + p.C_m_alpha * alpha + p.C_m_de * a_t, C_D90=p.C_D90,
                alpha_stall=p.alpha_stall, sharpness=p.stall_sharpness) + dc * p.C_m_q * qr,
            qs * p.span * (p.C_n_beta * beta + p.C_n_da * a_d) + db * (p.C_n_p * pr + p.C_n_r * rr),
        ]
        cl, cd = wing.lift_drag_coefficients(
            ops, alpha, p.C_L0 + p.C_L_alpha * alpha + p.C_L_de * a_t, C_D0=p.C_D0, k_CD=p.k_CD,
            C_D90=p.C_D90, alpha_stall=p.alpha_stall, sharpness=p.stall_sharpness,
            C_L_alpha=p.C_L_alpha)
        lift, drag = qs * cl, qs * cd
        side = qs * p.C_Y_beta * wing.sideslip_angle_term(ops, beta)
        f_aero = fr.matvec(fr.r_bw(ops, alpha, beta), [-drag, side, -lift])
        return fr.add(f_r, f_l, f_b, f_aero), fr.add(m_thrust, m_aero), reb

    def _pseudo_control(self, ops: Any, xs: list, us: list) -> list:
        """Three-axis moments, seed 002 eq. 12 (eq. 7 thrust vectoring + eq. 11 elevons)."""
        return self._forces_moments(ops, xs, us)[1]

    def _dynamics(self, ops: Any, xs: list, us: list, uds: list, udds: list) -> list:
        """6-DOF rigid body with lift, drag and side force; the tilt is held (scheduled)."""
        p = self.params
        force_b, moment_b, reb = self._forces_moments(ops, xs, us)
        f_e = fr.matvec(reb, force_b)
        acc = [f_e[0] / p.mass, f_e[1] / p.mass, f_e[2] / p.mass + p.gravity]
        w = list(xs[9:12])
        wdot = fr.rigid_body_rates((p.J_x, p.J_y, p.J_z), w, moment_b)
        return list(xs[3:6]) + acc + fr.euler_rates(ops, xs[6], xs[7], w) + wdot + [0.0 * xs[12]]

    # -- energy (seed 002 eqs. 18–21, 34–35, Table 4) ----------------------------------------
    def _power(self, ops: Any, xs: list, us: list) -> list:
        p = self.params
        t_m, t_n, t_b, a_b, a_t, a_d = us
        v2 = self._air(ops, xs)[0]
        qbar = 0.5 * p.rho * v2
        servo = [energy.servo_power(ops, d, qbar, p.hinge_coeff, p.elevon_area, p.elevon_chord,
                                    p.servo_idle_power, p.servo_power_per_torque)
                 for d in (a_t + a_d, a_t - a_d)]
        return [
            energy.rotor_power(ops, t_m + t_n, p.k_main, energy.EFFICIENCY_RIGHT),
            energy.rotor_power(ops, t_m - t_n, p.k_main, energy.EFFICIENCY_LEFT),
            energy.rotor_power(ops, t_b, p.k_fan, energy.EFFICIENCY_FAN),
            servo[0] + servo[1] + p.servo_idle_power,  # two elevons + the fan-swing servo
        ]

    def power(self, x: Any, u: Any) -> Any:
        """Electrical power [W] of ``[right rotor, left rotor, fan, servos]``, shape ``(..., 4)``.

        Same backends as :meth:`pseudo_control`.
        """
        return self._evaluate(self._power, x, u)

    def allocation_power(self, x: Any, u: Any) -> np.ndarray:
        """Electrical power [W] the moment effectors draw above flight on ``T_m`` alone.

        ``Σ power(x, u) − Σ power(x, [T_m, 0, 0, 0, 0, 0])``: the fan, the servos' loaded power
        and the extra main-rotor power of the differential thrust ``T_n``. This is the part an
        allocator decides (``T_m`` is the outer loop's); seed 002's 63.5 % compares the
        allocation's energy, which the total (dominated by lift) would hide. numpy only.

        Args:
            x: States, ``(..., 13)``.
            u: Actuators, ``(..., 6)``.

        Returns:
            Power [W], ``(...,)``.
        """
        u = np.asarray(u, dtype=float)
        base = np.zeros_like(u)
        base[..., 0] = u[..., 0]
        return (np.asarray(self.power(x, u)).sum(axis=-1)
                - np.asarray(self.power(x, base)).sum(axis=-1))

    def allocation_energy_index(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Seed 002 eq. 35's energy index of the moment effectors, ``J = ½ Σ (u_i / η_i)²``.

        ``P_i = u_i / η_i`` (eq. 34, :meth:`energy_coefficients` at each sample) over every
        actuator but ``T_m`` (the outer loop's, in no channel): the quantity ``nullspace``
        minimises at each step. Units W² (the coefficients' W per unit of actuator).

        Args:
            x: States, ``(N, 13)`` or ``(13,)``.
            u: Actuators, ``(N, 6)`` or ``(6,)``.

        Returns:
            ``J`` per sample, ``(N,)`` (or a scalar array for one sample).
        """
        x2 = np.atleast_2d(np.asarray(x, dtype=float))
        u2 = np.atleast_2d(np.asarray(u, dtype=float))
        p = np.array([self.energy_coefficients(xk, uk) for xk, uk in zip(x2, u2, strict=True)])
        out = 0.5 * np.sum((p * u2)[:, 1:] ** 2, axis=1)
        return out if np.ndim(u) > 1 else out[0]

    def energy_coefficients(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Linear energy coefficients ``1/η_i`` of seed 002 eq. 34, per actuator, at ``(x, u)``.

        Thrusts: ``1000 / (g0 η_m(σ))`` [W/N] from Table 4 at the current throttle (``T_n``
        uses the mean of the two main rotors). Surfaces and fan swing: the servo power per
        radian of deflection through the hinge moment of eq. 21 [W/rad], floored at
        ``servo_idle_power`` per rad so that an unloaded servo still costs something.
        Evaluated by :func:`energy_coefficients_row` (:meth:`energy_kernel`).

        Args:
            x: State, shape ``(n_x,)``.
            u: Actuators, shape ``(n_u,)``.

        Returns:
            Coefficients, shape ``(n_u,)``, all positive.
        """
        fn, args = self.energy_kernel()
        return fn(np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(u, dtype=float),
                  *args)

    def energy_kernel(self) -> tuple[Any, tuple[np.ndarray, ...]]:
        """``(fn, args)``: ``fn(x, u, *args)`` gives :meth:`energy_coefficients`, from numba too.

        The row solve of ``nullspace`` calls it inside its compiled loop.
        """
        cached = self.__dict__.get("_energy_kernel")
        if cached is None:
            p = self.params
            consts = np.array([p.k_main, p.k_fan, p.rho, p.hinge_coeff, p.elevon_area,
                               p.elevon_chord, p.servo_power_per_torque, p.servo_idle_power])
            tables = np.array([energy.EFFICIENCY_RIGHT, energy.EFFICIENCY_LEFT,
                               energy.EFFICIENCY_FAN])
            cached = (energy_coefficients_row,
                      (consts, np.array(energy.THROTTLE_GRID), tables))
            self.__dict__["_energy_kernel"] = cached
        return cached

    # -- trim -----------------------------------------------------------------------------
    def trim(self, phase: str | None = None, *, tilt_deg: float | None = None,
             airspeed: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Level, unaccelerated flight at a phase's operating point (default ``vtol`` hover).

        Solves earth-frame ``ẍ = z̈ = 0`` and ``M_y = 0`` for ``T_m``, the pitch effector(s) of
        the phase (Table 3: ``T_b`` in VTOL/transition I, ``T_b`` and ``A_t`` in II, ``A_t``
        after) and the pitch attitude θ; lateral actuators zero. Where two pitch effectors
        are free, a small penalty on their use picks the split, then the equations are
        polished to machine precision.

        Args:
            phase: One of :data:`PHASES`.
            tilt_deg: Main-rotor tilt [deg], instead of a phase.
            airspeed: Airspeed [m/s], instead of a phase.

        Raises:
            ValueError: for an unknown phase or an operating point with no trim.
        """
        if phase is not None and (tilt_deg is not None or airspeed is not None):
            raise ValueError("phase: give a phase or tilt_deg/airspeed, not both")
        if tilt_deg is None and airspeed is None:
            phase = phase or "vtol"
            if phase not in PHASES:
                raise ValueError(f"phase: unknown phase {phase!r}; choose from {sorted(PHASES)}")
            tilt_deg, airspeed = PHASES[phase]
        tilt_deg = 0.0 if tilt_deg is None else float(tilt_deg)
        airspeed = 0.0 if airspeed is None else float(airspeed)
        p = self.params
        tilt = math.radians(tilt_deg)
        if not p.tilt_min <= tilt <= p.tilt_max + 1e-12:
            raise ValueError(f"tilt_deg: {tilt_deg} outside the tilt range")
        name = flight_phase(tilt_deg, airspeed)
        use_fan = name in ("vtol", "transition_1", "transition_2")
        use_elev = name not in ("vtol", "transition_1")

        def build(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            t_m, t_b, a_t, theta = z
            x = np.zeros(self.n_x)
            x[3], x[7], x[12] = airspeed, theta, tilt
            return x, np.array([t_m, 0.0, t_b, 0.0, a_t, 0.0])

        def residual(z: np.ndarray, reg: float) -> np.ndarray:
            x, u = build(z)
            d = self.dynamics(x, u)
            res = [d[3] / p.gravity, d[5] / p.gravity, d[10]]
            res += [reg * z[1] / p.fan_thrust_max, reg * z[2] / p.A_t_max]
            return np.array(res)

        lo = [0.0, 0.0 if use_fan else -1e-12, -p.A_t_max if use_elev else -1e-12, -0.5]
        hi = [p.main_thrust_max, p.fan_thrust_max if use_fan else 1e-12,
              p.A_t_max if use_elev else 1e-12, 0.5]
        z0 = np.clip([p.mass * p.gravity / 2, 0.0, 0.0, 0.0], lo, hi)
        sol = optimize.least_squares(residual, z0, bounds=(lo, hi), args=(1e-3,), xtol=1e-14,
                                     ftol=1e-14, gtol=1e-14)
        # Polish without the regularisation, from the regularised point: the three equations
        # are then met exactly by a nearby split between fan and elevator.
        z = sol.x.copy()
        free = [0] + ([1] if use_fan else []) + ([2] if use_elev else []) + [3]

        def square(zf: np.ndarray) -> np.ndarray:
            zz = z.copy()
            zz[free] = zf
            return residual(zz, 0.0)[:3]

        lo_f, hi_f = np.array(lo)[free], np.array(hi)[free]
        sol2 = optimize.least_squares(square, np.clip(z[free], lo_f, hi_f), bounds=(lo_f, hi_f),
                                      xtol=1e-15, ftol=1e-15, gtol=1e-15)
        z[free] = sol2.x
        if np.max(np.abs(square(sol2.x))) > 1e-8:
            raise ValueError(
                f"tilt_deg, airspeed: no trim at {tilt_deg}°, {airspeed} m/s "
                f"(residual {np.max(np.abs(square(sol2.x))):.2e})"
            )
        x, u = build(z)
        return x, np.where(np.abs(u) < 1e-11, 0.0, u)

    def actuator_channels(self) -> list[ChannelSpec]:
        """Rotor lags and second-order servos with delay and rate limit (estimates)."""
        p = self.params
        dt = p.control_dt
        main = first_order(p.main_tau, dt)
        fan = first_order(p.fan_tau, dt)
        swing = second_order(p.servo_wn, p.servo_zeta, dt, delay=p.servo_delay,
                             rate_limit=p.fan_servo_rate)
        elevon = second_order(p.servo_wn, p.servo_zeta, dt, delay=p.servo_delay,
                              rate_limit=p.elevon_rate)
        return [main, main, fan, swing, elevon, elevon]

