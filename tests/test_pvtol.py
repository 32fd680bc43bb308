"""PVTOL bench (seed 000): eq. 2 moments, eq. 33 matrix, closed form P = ABC for any n."""

from __future__ import annotations

import numpy as np
import pytest

from tiltbench.vehicles import PVTOL, PVTOLParams, make_vehicle


def test_table1_effectiveness_reproduces_eq33():
    veh = make_vehicle("pvtol")
    x0, u0 = veh.trim()
    np.testing.assert_array_equal(u0, [4.12, 0.0, 4.12, 0.0])
    eq33 = np.array([[0.2050, -0.0424, -0.2050, 0.0424],
                     [0.0103, 0.8446, -0.0103, -0.8446]])
    np.testing.assert_allclose(np.round(veh.effectiveness(x0, u0), 4), eq33, atol=1e-12)
    np.testing.assert_allclose(np.round(veh.propulsion_matrix(u0), 4), eq33, atol=1e-12)


def test_two_rotor_moments_are_eq5():
    veh = make_vehicle("pvtol")
    rng = np.random.default_rng(0)
    u = rng.uniform(veh.lower, veh.upper, size=(100, 4))
    t1, d1, t2, d2 = u.T
    arm, k = 0.205, 0.0103
    m = (t1 * arm * np.cos(d1) - t2 * arm * np.cos(d2) - t1 * k * np.sin(d1)
         + t2 * k * np.sin(d2))
    n = (t1 * k * np.cos(d1) - t2 * k * np.cos(d2) + t1 * arm * np.sin(d1)
         - t2 * arm * np.sin(d2))
    np.testing.assert_allclose(veh.pseudo_control(np.zeros(4), u), np.column_stack([m, n]),
                               rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6])
def test_closed_form_equals_automatic_differentiation(n):
    rng = np.random.default_rng(n)
    for _ in range(5):
        params = PVTOLParams(
            arm=tuple(rng.uniform(0.05, 0.5, n)),
            torque_ratio=tuple(rng.uniform(0.005, 0.05, n)),
            forward=tuple(bool(b) for b in rng.integers(0, 2, n)),
            ccw=tuple(bool(b) for b in rng.integers(0, 2, n)),
        )
        veh = PVTOL(params)
        u = rng.uniform(veh.lower, veh.upper, size=(20, 2 * n))
        np.testing.assert_allclose(veh.propulsion_matrix(u), veh.effectiveness(np.zeros(4), u),
                                   rtol=1e-12, atol=1e-14)


def test_dynamics_is_eq19_with_friction():
    veh = make_vehicle("pvtol", friction_pitch=0.01, friction_yaw=0.02)
    x = np.array([0.1, -0.2, 0.5, -0.4])
    u = np.array([5.0, 0.1, 3.0, -0.2])
    m, n = veh.pseudo_control(x, u)
    xd = veh.dynamics(x, u)
    np.testing.assert_allclose(xd, [0.5, -0.4, (m - 0.01 * 0.5) / 0.012, (n + 0.02 * 0.4) / 0.013])


def test_n_rotor_trim_balances_moments():
    for n in range(1, 7):
        veh = make_vehicle("pvtol", n_rotors=n)
        x0, u0 = veh.trim()
        assert veh.n_u == 2 * n and veh.actuator_names[-1] == f"d{n}"
        if n % 2 == 0:
            np.testing.assert_allclose(veh.pseudo_control(x0, u0), 0.0, atol=1e-12)
