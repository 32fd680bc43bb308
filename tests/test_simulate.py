"""The simulator step: the compiled RK4 equals the numpy RK4 of the same equations."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_actuators, random_states

from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.compiled import FastStepper, rk4_step


@pytest.mark.parametrize("name", ["pvtol", "quadplane", "tiltrotor"])
def test_compiled_step_equals_numpy_rk4(name):
    veh = make_vehicle(name)
    rng = np.random.default_rng(0)
    x = random_states(name, rng, 40)
    u = random_actuators(veh, rng, 40)
    ud, udd = rng.normal(size=u.shape), rng.normal(size=u.shape) * 10
    extra = rng.normal(size=x.shape)
    for substeps in (1, 3):
        fast = FastStepper(veh, substeps).step(x, u, ud, udd, extra, 0.004)
        ref = rk4_step(veh, x, u, 0.004, ud, udd, substeps=substeps, extra=extra)
        np.testing.assert_allclose(fast, ref, rtol=1e-12, atol=1e-12)


def test_rk4_is_fourth_order_on_the_pvtol():
    # with friction the rates relax exponentially (τ = I / c ≈ 0.24 s): a real ODE
    veh = make_vehicle("pvtol", friction_pitch=0.05, friction_yaw=0.05)
    x0, u0 = veh.trim()
    u = u0 + np.array([0.5, 0.05, -0.3, -0.02])
    x = np.array([0.1, -0.1, 0.5, -0.3])
    coarse = rk4_step(veh, x, u, 0.2, substeps=1)
    fine = rk4_step(veh, x, u, 0.2, substeps=2)
    exact = rk4_step(veh, x, u, 0.2, substeps=256)
    ratio = np.linalg.norm(coarse - exact) / np.linalg.norm(fine - exact)
    assert 10 < ratio < 24  # 2^4 = 16 for a fourth-order method


def test_bad_actuators_raise():
    veh = make_vehicle("pvtol")
    with pytest.raises(ValueError, match="u:"):
        rk4_step(veh, np.zeros(4), np.full(4, np.nan), 0.01)
