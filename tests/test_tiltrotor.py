"""Tiltrotor (seed 002): eq. 9 structure in hover, elevons in level flight, Table 4 energy."""

from __future__ import annotations

import numpy as np
import pytest

from tiltbench.vehicles import energy, make_vehicle
from tiltbench.vehicles.tiltrotor import PHASES, flight_phase

ROLL, PITCH, YAW = 0, 1, 2
T_M, T_N, T_B, A_B, A_T, A_D = range(6)


@pytest.fixture
def veh():
    return make_vehicle("tiltrotor")


@pytest.mark.parametrize("phase", list(PHASES))
def test_trim_is_an_equilibrium(veh, phase):
    x0, u0 = veh.trim(phase)
    xd = veh.dynamics(x0, u0)
    np.testing.assert_allclose(xd[3:], 0.0, atol=1e-9)
    assert np.all(u0 >= veh.lower) and np.all(u0 <= veh.upper)


def test_hover_structure_is_eq9(veh):
    x0, u0 = veh.trim("vtol")
    p = veh.params
    b = veh.effectiveness(x0, u0)
    # T_n only on roll, T_b only on pitch, A_b on yaw (and, through h, roll), nothing from the
    # elevons without airspeed.
    np.testing.assert_allclose(b[:, T_N], [-2 * p.L, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(b[:, T_B], [0.0, -p.l, 0.0], atol=1e-12)
    np.testing.assert_allclose(b[:, A_B], [-p.h * u0[T_B], 0.0, -p.l * u0[T_B]], atol=1e-12)
    np.testing.assert_allclose(b[:, [A_T, A_D]], 0.0, atol=1e-12)
    np.testing.assert_allclose(b[PITCH, T_M], 2 * p.n, atol=1e-12)


def test_level_flight_elevons_dominate_pitch_and_roll(veh):
    x0, u0 = veh.trim("level")
    span = veh.upper - veh.lower
    b = np.abs(veh.effectiveness(x0, u0)) * span  # effect over each effector's range (eq. 14)
    assert np.argmax(b[ROLL]) == A_D
    assert np.argmax(b[PITCH]) == A_T
    assert b[ROLL, T_N] < 1e-9 * b[ROLL, A_D]  # rotors horizontal: T_n moved to yaw
    assert b[YAW, T_N] > 0


def test_energy_model_reproduces_table4(veh):
    for table, k in ((energy.EFFICIENCY_RIGHT, 104.0), (energy.EFFICIENCY_LEFT, 104.0),
                     (energy.EFFICIENCY_FAN, 8.0)):
        sigma = np.array(energy.THROTTLE_GRID)
        thrust = k * sigma**2
        power = energy.rotor_power(energy_ops(), thrust, k, table)
        eta = thrust * 1000.0 / energy.G0 / power
        np.testing.assert_allclose(eta, table, rtol=1e-12)
    # interpolated between points and held outside
    mid = energy.rotor_power(energy_ops(), 104.0 * 0.55**2, 104.0, energy.EFFICIENCY_RIGHT)
    eta_mid = 104.0 * 0.55**2 * 1000.0 / energy.G0 / mid
    np.testing.assert_allclose(eta_mid, (3.63 + 3.28) / 2, rtol=1e-12)
    assert energy.rotor_power(energy_ops(), 0.0, 104.0, energy.EFFICIENCY_RIGHT) == 0.0


def test_ground_effect_eq19():
    # seed 002 §IV.A: 910 mm propeller about 800 mm above the ground -> T_g/T ≈ 1.011
    assert energy.ground_effect_ratio(0.8, 0.91) == pytest.approx(1.011, abs=5e-4)
    assert energy.ground_effect_ratio(2.0, 0.91) == 1.0  # out of ground effect
    hs = np.linspace(0.0, 1.2 * 0.91, 20)
    assert np.all(np.diff(energy.ground_effect_ratio(hs, 0.91)) < 0)  # fades with height
    with pytest.raises(ValueError, match="diameter"):
        energy.ground_effect_ratio(1.0, 0.0)


def test_power_of_each_effector(veh):
    x0, u0 = veh.trim("vtol")
    pw = veh.power(x0, u0)
    sigma = np.sqrt(u0[T_M] / 104.0)
    expected = u0[T_M] * 1000 / energy.G0 / energy.table_efficiency(sigma, energy.EFFICIENCY_RIGHT)
    np.testing.assert_allclose(pw[0], expected, rtol=1e-12)
    assert pw[1] < pw[0]  # the left rotor is slightly more efficient (Table 4)
    assert pw[3] == pytest.approx(3 * veh.params.servo_idle_power)  # no hinge load at V = 0


def test_flight_phases_follow_table3():
    assert flight_phase(0.0, 0.0) == "vtol"
    assert flight_phase(7.0, 8.0) == "transition_1"
    assert flight_phase(30.0, 15.0) == "transition_2"
    assert flight_phase(60.0, 25.0) == "transition_3"
    assert flight_phase(90.0, 34.0) == "level"
    for name, (tilt, speed) in PHASES.items():
        assert flight_phase(tilt, speed) == name


def test_trim_rejects_bad_input(veh):
    with pytest.raises(ValueError, match="phase"):
        veh.trim("cruise")
    with pytest.raises(ValueError, match="tilt_deg"):
        veh.trim(tilt_deg=120.0)


def energy_ops():
    from tiltbench.vehicles.backend import NUMPY

    return NUMPY
