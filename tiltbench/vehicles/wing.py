"""Wing lift and drag coefficients over the whole angle-of-attack circle, and rotor ground effect.

Written once against the op namespace of :mod:`tiltbench.vehicles.backend`, so the numpy,
dual-number, CasADi and torch evaluations (and the C the CasADi graph is compiled to) share
these lines. ``docs/physics.md`` derives them and states the sources of the parameters.

**Stall.** The linear polar ``C_L = C_L0 + C_Lα α``, ``C_D = C_D0 + k C_L²`` describes attached
flow only; at large angles of attack a wing behaves as a flat plate whose normal-force
coefficient is ``C_D90 sin α`` (Hoerner, *Fluid-Dynamic Drag*, ch. 3: 1.17–1.28 for plates of
aspect ratio 5, 1.98 for an infinite one), i.e. ``C_L = C_D90 sin α cos α`` and a drag
``C_D90 sin² α``. Past the stall the wing keeps the induced drag it had at the stall angle and
hands it over to the plate's by 90°, ``C_D = C_D0 + k C_L,s² max(cos α, 0)² + C_D90 sin² α``
with ``C_L,s`` the attached lift at ``α0 tanh(α/α0)`` (α held to the stall, smoothly):
non-decreasing in |α| up to 90° wherever ``C_D90 ≥ k C_L,s²``. (The
plate's drag alone is below the attached polar's near the stall, so a blend of the two would
fall through the stall.) The
plate's normal force ``C_D90 sin α`` acts at mid-chord, a quarter chord behind the moment's
reference, ``C_m = −¼ C_D90 sin α``: continuous and periodic over the whole circle where the
linear ``C_m0 + C_mα α`` jumps at ±180°. Attached and stalled values are blended with the
sigmoid of Beard & McLain (*Small Unmanned Aircraft*, 2012, eq. 4.10),

    σ(α) = (1 + e^{−M(α−α0)} + e^{M(α+α0)}) / ((1 + e^{−M(α−α0)})(1 + e^{M(α+α0)})),

whose attached-flow weight factors exactly as ``1 − σ = s(M(α0 − α)) s(M(α0 + α))`` with the
logistic ``s(z) = ½(1 + tanh(z/2))``; that form cannot overflow in single precision (the
exponentials of eq. 4.10 reach e^{181} at α = π with M = 50). α comes from ``atan2`` of the body
velocity, so it is defined on the whole circle (a vertical climb is α = −90°) and the forces
scale with the dynamic pressure: as the airspeed goes to zero so do they, whatever α is.

**Sideslip.** The side force ``Q S C_Yβ β`` acts along the wind axes' y; at β = ±90° that is
the body's x, so the linear form is replaced by ``C_Yβ sin β cos β`` (:func:`sideslip_angle_term`).

**Ground effect.** Seed 002 eq. 19, ``T_g/T = 1 + 0.01 x^{1 + x/2}`` with
``x = max(4 − (10/3) H/D, 0)``: a gain of 1.64 with the disc on the ground, 1.011 at
H/D = 0.88, none above H/D = 1.2.
"""

from __future__ import annotations

from typing import Any


def logistic(ops: Any, z: Any) -> Any:
    """``1 / (1 + e^{−z})`` as ``½(1 + tanh(z/2))`` (finite in every precision)."""
    return 0.5 + 0.5 * ops.tanh(0.5 * z)


def attached_weight(ops: Any, alpha: Any, alpha_stall: float, sharpness: float) -> Any:
    """Weight of the attached-flow polar, ``1 − σ(α)`` of Beard & McLain eq. 4.10.

    Args:
        ops: Backend.
        alpha: Angle of attack [rad], any shape.
        alpha_stall: Stall angle α0 [rad] (the weight is ½ there).
        sharpness: Blending rate M [1/rad].

    Returns:
        Weight in ``[0, 1]``: 1 in attached flow, 0 beyond the stall on either side.
    """
    return (logistic(ops, sharpness * (alpha_stall - alpha))
            * logistic(ops, sharpness * (alpha_stall + alpha)))


def lift_drag_coefficients(ops: Any, alpha: Any, cl_attached: Any, *, C_D0: float,
                           k_CD: float, C_D90: float, alpha_stall: float,
                           sharpness: float, C_L_alpha: float) -> tuple[Any, Any]:
    """Lift and drag coefficients with stall.

    ``C_L = w C_L,att + (1 − w) C_D90 sin α cos α`` and
    ``C_D = C_D0 + w k C_L,att² + (1 − w) (k C_L,s² max(cos α, 0)² + C_D90 sin² α)``, ``w``
    the attached-flow weight and ``C_L,s`` the attached lift at ``α0 tanh(α/α0)``.

    Args:
        ops: Backend.
        alpha: Angle of attack [rad].
        cl_attached: The attached-flow lift coefficient ``C_L0 + C_Lα α (+ control terms)`` [-].
        C_D0: Zero-lift drag coefficient [-].
        k_CD: Induced-drag factor [-].
        C_D90: Flat-plate normal-force coefficient at α = 90° [-].
        alpha_stall: Stall angle [rad].
        sharpness: Blending rate [1/rad].
        C_L_alpha: Lift slope of ``cl_attached`` [1/rad] (its value at the held angle).

    Returns:
        ``(C_L, C_D)``, each the shape of ``alpha``.
    """
    w = attached_weight(ops, alpha, alpha_stall, sharpness)
    sa, ca_ = ops.sin(alpha), ops.cos(alpha)
    cl = w * cl_attached + (1.0 - w) * (C_D90 * sa * ca_)
    held = alpha_stall * ops.tanh(alpha / alpha_stall)  # α held to ±α0, smoothly
    cl_stall = cl_attached + C_L_alpha * (held - alpha)
    front = ops.fmax(ca_, 0.0)
    stalled = k_CD * cl_stall * cl_stall * front * front + C_D90 * sa * sa
    cd = C_D0 + w * (k_CD * cl_attached * cl_attached) + (1.0 - w) * stalled
    return cl, cd


def pitching_moment_coefficient(ops: Any, alpha: Any, cm_attached: Any, *, C_D90: float,
                                alpha_stall: float, sharpness: float) -> Any:
    """Pitching-moment coefficient with stall: ``w C_m,att − (1 − w) ¼ C_D90 sin α``.

    The stalled wing is the flat plate of :func:`lift_drag_coefficients`, its normal force at
    mid-chord; the result is continuous and 2π-periodic in ``alpha``.

    Args:
        ops: Backend.
        alpha: Angle of attack [rad].
        cm_attached: The attached-flow coefficient ``C_m0 + C_mα α (+ control terms)`` [-].
        C_D90: Flat-plate normal-force coefficient at α = 90° [-].
        alpha_stall: Stall angle [rad].
        sharpness: Blending rate [1/rad].
    """
    w = attached_weight(ops, alpha, alpha_stall, sharpness)
    return w * cm_attached - (1.0 - w) * (0.25 * C_D90 * ops.sin(alpha))


def sideslip_angle_term(ops: Any, beta: Any) -> Any:
    """``sin β cos β``: the sideslip a side-force derivative multiplies [rad-like].

    Equal to β to third order; zero at β = ±90°, where the air comes square from the side, the
    wind axes' y is the body's x, and a force linear in β would push the aircraft forward
    (3.07 m/s² on the hovering quad-plane in a 7.7 m/s crosswind, measured).

    Args:
        ops: Backend.
        beta: Sideslip angle [rad].
    """
    return ops.sin(beta) * ops.cos(beta)


def ground_effect_gain(ops: Any, height: Any, diameter: float) -> Any:
    """Thrust gain ``T_g / T`` of a rotor at ``height`` [m] above the ground, seed 002 eq. 19.

    Below the ground (``height < 0``, a state the simulation can reach since it has no contact
    model) the gain stays at its ground value, 1.64.

    Args:
        ops: Backend.
        height: Rotor-disc height above the ground ``H`` [m].
        diameter: Rotor diameter ``D`` [m].
    """
    x = ops.fmin(ops.fmax(4.0 - (10.0 / 3.0) * height / diameter, 0.0), 4.0)
    # x^(1 + x/2) = x exp((x/2) log x): exactly 1 where x = 0 (the floor keeps log finite).
    return 1.0 + 0.01 * x * ops.exp(0.5 * x * ops.log(ops.fmax(x, 1e-12)))
