"""Reference-frame algebra on component lists, shared by the quad-plane and the tiltrotor.

Vectors are lists of three components and matrices lists of three rows, so the same code runs
on every backend of :mod:`tiltbench.vehicles.backend`. Frames follow seed 001 appendix A.1:
earth NED, body FRD, ZYX Euler angles ``(φ, θ, ψ)``.
"""

from __future__ import annotations

from typing import Any

from tiltbench.vehicles.backend import Ops

Vec = list
Mat = list


def r_eb(ops: Ops, phi: Any, theta: Any, psi: Any) -> Mat:
    """Body-to-earth rotation, seed 001 eq. 26 (``x_e = R_eb x_b``), ZYX Euler angles [rad]."""
    cf, sf = ops.cos(phi), ops.sin(phi)
    ct, st = ops.cos(theta), ops.sin(theta)
    cp, sp = ops.cos(psi), ops.sin(psi)
    return [
        [ct * cp, -cf * sp + sf * st * cp, sf * sp + cf * st * cp],
        [ct * sp, cf * cp + sf * st * sp, -sf * cp + cf * st * sp],
        [-st, sf * ct, cf * ct],
    ]


def r_bp(ops: Ops, b: Any, g: Any) -> Mat:
    """Propeller-to-body rotation of a dual-axis tilting rotor, seed 001 eq. 27.

    Args:
        ops: Backend.
        b: Elevation tilt [rad] (rotation about body y; ``b = -π/2`` points the thrust forward).
        g: Azimuth tilt [rad] (rotation about body x).
    """
    cb, sb = ops.cos(b), ops.sin(b)
    cg, sg = ops.cos(g), ops.sin(g)
    return [
        [cb, 0.0, sb],
        [sg * sb, cg, -sg * cb],
        [-cg * sb, sg, cg * cb],
    ]


def r_bw(ops: Ops, alpha: Any, beta: Any) -> Mat:
    """Wind-to-body rotation, seed 001 eq. 28 (``x_b = R_bw x_w``), angles [rad]."""
    ca_, sa = ops.cos(alpha), ops.sin(alpha)
    cb, sb = ops.cos(beta), ops.sin(beta)
    return [
        [ca_ * cb, -ca_ * sb, -sa],
        [sb, cb, 0.0],
        [sa * cb, -sa * sb, ca_],
    ]


def matvec(m: Mat, v: Vec) -> Vec:
    """``m @ v`` for a 3×3 component matrix and a 3-vector."""
    return [m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2] for i in range(3)]


def transpose(m: Mat) -> Mat:
    """Transpose of a 3×3 component matrix."""
    return [[m[j][i] for j in range(3)] for i in range(3)]


def cross(a: Vec, b: Vec) -> Vec:
    """Cross product ``a × b``."""
    return [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]


def add(*vs: Vec) -> Vec:
    """Sum of 3-vectors."""
    return [sum(v[i] for v in vs) for i in range(3)]


def scale(s: Any, v: Vec) -> Vec:
    """Scalar times 3-vector."""
    return [s * v[0], s * v[1], s * v[2]]


def euler_rates(ops: Ops, phi: Any, theta: Any, w: Vec) -> Vec:
    """ZYX Euler-angle rates from body rates, seed 001 eq. 29 (``Θ̇ = T ω``) [rad/s]."""
    sf, cf = ops.sin(phi), ops.cos(phi)
    tt, ct = ops.tan(theta), ops.cos(theta)
    p, q, r = w
    return [
        p + sf * tt * q + cf * tt * r,
        cf * q - sf * r,
        (sf * q + cf * r) / ct,
    ]


def rigid_body_rates(inertia: tuple[float, float, float], w: Vec, moment: Vec) -> Vec:
    """Body angular acceleration ``I⁻¹ (M − ω × I ω)`` for a diagonal inertia [kg m²]."""
    iw = [inertia[0] * w[0], inertia[1] * w[1], inertia[2] * w[2]]
    gyro = cross(w, iw)
    return [(moment[i] - gyro[i]) / inertia[i] for i in range(3)]
