"""Numbers the seeds print, reproduced (within the seeds' rounding)."""

from __future__ import annotations

import numpy as np
import pytest

from tiltbench.allocators import make_allocator
from tiltbench.allocators.svd import pvtol_static_design
from tiltbench.vehicles import make_vehicle

# -- seed 000 -----------------------------------------------------------------------------

EQ34 = np.array([[2.433, 0.122, 0.707, -0.025],
                 [-0.029, 0.592, 0.025, 0.707],
                 [-2.433, -0.122, 0.707, -0.025],
                 [0.029, -0.592, 0.025, 0.707]])


def test_seed000_svd_matrix_eq34():
    """Eq. 34: ``[P⁺ | null basis]`` of the Table 1 matrix.

    The null-space columns and the thrust rows agree to the printed 3 decimals. Two tilt-row
    entries of P⁺ do not: the exact pseudo-inverse of eq. 33 gives 0.5905 and −0.0297 where
    the seed prints 0.592 and −0.029. Inverting the seed's own eq. 34 back gives
    ``P[1, 1] = 0.8425`` instead of eq. 33's 0.8446, so the seed computed eq. 34 from a slightly
    different P; the test allows that 1.5e-3 and no more.
    """
    d = pvtol_static_design(make_vehicle("pvtol"))
    ours = np.column_stack([d["pinv"], d["null"]])
    np.testing.assert_allclose(np.round(ours[:, 2:], 3), EQ34[:, 2:], atol=1e-12)
    np.testing.assert_allclose(np.round(ours[[0, 2], :2], 3), EQ34[[0, 2], :2], atol=1e-12)
    np.testing.assert_allclose(ours[:, :2], EQ34[:, :2], atol=1.5e-3)


def test_seed000_free_parameters_and_final_mixer_eq35_to_39():
    """b = −0.035 a (eq. 36), a = 5.82 (Fig. 7) and the final mixer of eq. 39.

    The seed's a minimises the nonlinear moment error for small demands; our design grid is
    ±0.05 N m (a grows with the grid: ±0.5 N m gives 5.89, see the SVD module docstring).
    """
    veh = make_vehicle("pvtol")
    d = pvtol_static_design(veh)
    a, b = d["coeff"]
    assert b / a == pytest.approx(-0.035, abs=5e-4)
    assert round(a, 2) == 5.82
    svd = make_allocator("svd", veh)
    # eq. 39 as a linear map: columns M_des, N_des and the constant
    basis = [np.array([0.1, 0.0]), np.array([0.0, 0.1])]  # small: inside the ±30° tilts
    const = svd.allocate(np.zeros(2)).u
    cols = np.column_stack([(svd.allocate(e).u - const) / 0.1 for e in basis])
    np.testing.assert_allclose(np.round(const, 2), [4.12, 0.0, 4.12, 0.0], atol=1e-12)
    eq39 = np.array([[2.433, 0.122], [-0.029, 0.592], [-2.433, -0.122], [0.029, -0.592]])
    np.testing.assert_allclose(cols, eq39, atol=1.5e-3)  # the eq. 34 discrepancy above


def test_seed000_decentralised_mixer_eq40():
    """Eq. 40: T1 = 4.12 + 2.43 M, δ1 = 0.592 N.

    1 / (2 l) = 2.439: the seed prints it truncated to 2.43.
    """
    mixer = make_allocator("mixer", make_vehicle("pvtol"))
    const = mixer.allocate(np.zeros(2)).u
    dm = (mixer.allocate(np.array([0.1, 0.0])).u - const) / 0.1
    dn = (mixer.allocate(np.array([0.0, 0.1])).u - const) / 0.1
    assert const[0] == pytest.approx(4.12)
    assert np.floor(dm[0] * 100) / 100 == pytest.approx(2.43)
    assert dn[1] == pytest.approx(0.592, abs=5e-4)
    assert dm[1] == 0.0 and dn[0] == 0.0  # decentralised: no cross terms
    np.testing.assert_allclose([dm[2], dn[3]], [-dm[0], -dn[1]])


# -- seed 001, eqs. 14-17 -----------------------------------------------------------------


@pytest.fixture
def eq14():
    """Seed 001 eq. 14: ν = (0, 0, −10, 0, 0, 0), motors at 700 rad/s, tilts slightly out.

    ν is the INDI increment over the measured acceleration with ẏ0 = 0 (eq. 8): that is the
    reading under which PIU asks for ≈1161 rad/s as eq. 16 prints (the absolute-demand reading
    asks for 1283 rad/s).
    """
    veh = make_vehicle("quadplane")
    x, u0 = veh.trim()
    u0 = u0.copy()
    u0[:4] = 700.0
    u0[4:8] = 0.0
    u0[8:] = [-0.1, 0.1, 0.1, -0.1]
    return veh, x, u0, np.array([0.0, 0.0, -10.0, 0.0, 0.0, 0.0]), np.zeros(6)


def test_seed001_wls_saturates_motors_and_azimuths_eq15(eq14):
    veh, x, u0, v, ydot0 = eq14
    res = make_allocator("wls", veh).allocate(v, u0=u0, x=x, ydot0=ydot0)
    np.testing.assert_allclose(res.u[:4], 950.0)
    np.testing.assert_allclose(res.u[4:8], 0.0, atol=1e-9)
    # eq. 15: (.78, −.78, −.78, .78) — the inward limits
    np.testing.assert_allclose(res.u[8:], np.radians(45.0) * np.array([1, -1, -1, 1]), atol=1e-9)
    assert res.status == "infeasible_demand"


def test_seed001_piu_asks_for_motors_above_the_limit_eq16(eq14):
    veh, x, u0, v, ydot0 = eq14
    res = make_allocator("piu", veh).allocate(v, u0=u0, x=x, ydot0=ydot0)
    assert res.status == "saturated"
    assert np.all(res.saturated[:4])
    assert np.all(res.u_request[:4] > 950.0)
    np.testing.assert_allclose(res.u_request[:4], 1161.0, rtol=0.01)  # eq. 16 (measured 1167)
    np.testing.assert_allclose(res.u[:4], 950.0)


def test_seed001_sqp_saturates_motors_and_levels_the_rotors_eq17(eq14):
    veh, x, u0, v, ydot0 = eq14
    for method in ("newton", "ipopt"):
        res = make_allocator("sqp", veh, method=method).allocate(v, u0=u0, x=x, ydot0=ydot0)
        np.testing.assert_allclose(res.u[:4], 950.0)
        np.testing.assert_allclose(res.u[4:], 0.0, atol=0.01)
    # and the nonlinear answer produces more upward acceleration than WLS's (its point, §4.2.1)
    wls = make_allocator("wls", veh).allocate(v, u0=u0, x=x, ydot0=ydot0)
    assert res.achieved[2] < wls.achieved[2]
