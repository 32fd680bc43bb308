"""Quad-plane (seed 001): hover trim, tilt effects, sign table, model reduction."""

from __future__ import annotations

import numpy as np

from tiltbench.vehicles import make_vehicle

# Sign of ∂v/∂u at hover (rows ẍ ÿ z̈ ṗ q̇ ṙ; columns Ω1..4, b1..4, g1..4), from the geometry:
# rotors 1 front-left, 2 front-right, 3 rear-right, 4 rear-left (FRD), 1 and 3 CCW from above.
# Ω: lift on the left rolls right, on the front pitches up; CCW rotors yaw the body right.
# b: tilting thrust aft (b > 0) accelerates backwards; the aft force on a right-hand rotor yaws
#    the nose right; the rotated drag torque rolls with the spin sign.
# g: thrust tilts to the right (ÿ > 0); on a front rotor it yaws right; the rotated drag
#    torque pitches against the spin sign.
SIGNS = np.array([
    #  Ω1  Ω2  Ω3  Ω4   b1  b2  b3  b4   g1  g2  g3  g4
    [0, 0, 0, 0, -1, -1, -1, -1, 0, 0, 0, 0],  # ẍ
    [0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1],  # ÿ
    [-1, -1, -1, -1, 0, 0, 0, 0, 0, 0, 0, 0],  # z̈
    [1, -1, -1, 1, 1, -1, 1, -1, 0, 0, 0, 0],  # ṗ
    [1, 1, -1, -1, 0, 0, 0, 0, -1, 1, -1, 1],  # q̇
    [1, -1, 1, -1, -1, 1, 1, -1, 1, 1, -1, -1],  # ṙ
])


def test_hover_trim_has_zero_acceleration():
    for preset in ("gen2", "gen1"):
        veh = make_vehicle("quadplane", preset=preset)
        x0, u0 = veh.trim()
        np.testing.assert_allclose(veh.pseudo_control(x0, u0), 0.0, atol=1e-9)
        np.testing.assert_allclose(veh.dynamics(x0, u0), 0.0, atol=1e-9)
        assert np.all(u0[4:] == 0.0)


def test_gen2_hover_speed():
    veh = make_vehicle("quadplane")
    _, u0 = veh.trim()
    # symmetric Gen-2: each rotor lifts m g / 4
    np.testing.assert_allclose(u0[:4], np.sqrt(2.33 * 9.81 / 4 / 0.88e-5))


def test_equal_forward_elevation_accelerates_forward_without_moment():
    veh = make_vehicle("quadplane")
    x0, u0 = veh.trim()
    u = u0.copy()
    u[4:8] = np.radians(-20.0)
    v = veh.pseudo_control(x0, u)
    assert v[0] > 1.0
    np.testing.assert_allclose(v[[1, 3, 4, 5]], 0.0, atol=1e-12)
    np.testing.assert_allclose(v[0], 2.33 * 9.81 * np.sin(np.radians(20.0)) / 2.33, rtol=1e-12)


def test_each_actuator_moves_each_axis_with_its_geometric_sign():
    veh = make_vehicle("quadplane")
    x0, u0 = veh.trim()
    jac = veh.effectiveness(x0, u0)
    tol = 1e-10 * np.abs(jac).max(axis=1, keepdims=True)
    signs = np.where(np.abs(jac) <= tol, 0, np.sign(jac)).astype(int)
    np.testing.assert_array_equal(signs, SIGNS)


def test_dynamics_reduces_to_allocator_model():
    """With the terms eq. 18 omits set to zero (propeller inertia, lateral derivatives,
    actuator rates) and no sideslip, eq. 30 equals eq. 18 for any body rates."""
    veh = make_vehicle("quadplane").replace(J_p=0.0, C_Y_beta=0.0, C_l_beta=0.0, C_l_p=0.0,
                                            C_l_r=0.0, C_n_p=0.0, C_n_r=0.0)
    rng = np.random.default_rng(5)
    for _ in range(20):
        x = np.zeros(12)
        speed, heading = rng.uniform(0, 15), rng.uniform(-np.pi, np.pi)
        gamma = rng.uniform(-0.3, 0.3)
        x[3:6] = speed * np.array([np.cos(gamma) * np.cos(heading),
                                   np.cos(gamma) * np.sin(heading), -np.sin(gamma)])
        x[7], x[8] = rng.uniform(-0.5, 0.5), heading
        x[9:12] = rng.uniform(-2, 2, 3)
        u = rng.uniform(veh.lower, veh.upper)
        xd = veh.dynamics(x, u)
        np.testing.assert_allclose(xd[[3, 4, 5, 9, 10, 11]], veh.pseudo_control(x, u),
                                   rtol=1e-10, atol=1e-10)


def test_full_model_terms_act():
    veh = make_vehicle("quadplane")
    x0, u0 = veh.trim()
    base = veh.dynamics(x0, u0)
    ud = np.zeros(12)
    ud[0] = 1000.0  # spinning rotor 1 up: reaction torque yaws the body (eq. 37)
    assert veh.dynamics(x0, u0, u_dot=ud)[11] != base[11]
    udd = np.zeros(12)
    udd[4] = 100.0  # tilt acceleration of rotor 1 (eq. 39)
    assert veh.dynamics(x0, u0, u_ddot=udd)[10] != base[10]
    x = x0.copy()
    x[9] = 1.0  # roll rate: rotor inertial term (eq. 40); no airspeed, so no aero damping
    u = u0.copy()
    u[0] += 50.0  # at equal speeds the alternating propeller momenta cancel exactly
    assert veh.dynamics(x, u0)[10] == veh.replace(J_p=0.0).dynamics(x, u0)[10]
    assert veh.dynamics(x, u)[10] != veh.replace(J_p=0.0).dynamics(x, u)[10]
