"""Wind and Dryden turbulence: the model's statistics, the physics, the loops that fly in it."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import tiltbench  # noqa: F401
from tiltbench.control.plant import Plant
from tiltbench.control.wind import INTENSITY, Wind, WindField, dryden_scales
from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.compiled import FastStepper, rk4_step


def test_dryden_scales_follow_mil_hdbk_1797() -> None:
    lengths, sigmas = dryden_scales(100 * 0.3048, 30 * 0.514444)  # 100 ft, moderate
    base = 0.177 + 0.000823 * 100
    np.testing.assert_allclose(lengths, [100 / base ** 1.2 * 0.3048] * 2 + [30.48])
    sw = 0.1 * 30 * 0.514444
    np.testing.assert_allclose(sigmas, [sw / base ** 0.4] * 2 + [sw])


@pytest.mark.parametrize("dt", [0.01, 0.05])
def test_gusts_have_the_model_variance_and_correlation(dt: float) -> None:
    wind = Wind(mean=[6.0, 0.0, 0.0], turbulence="moderate", altitude=20.0, seed=3)
    field = WindField(wind, dt)
    g = field.gusts(200_000)
    lengths, sigmas = dryden_scales(20.0, INTENSITY["moderate"])
    np.testing.assert_allclose(g.std(axis=0), sigmas, rtol=0.08)
    # the longitudinal gust is first order: autocorrelation exp(-V tau / L_u)
    lag = max(1, int(round(0.5 * lengths[0] / 6.0 / dt)))
    u = g[:, 0] - g[:, 0].mean()
    rho = float(u[:-lag] @ u[lag:] / (u @ u))
    assert rho == pytest.approx(np.exp(-6.0 * lag * dt / lengths[0]), abs=0.08)


def test_calm_wind_is_the_mean_and_gusts_point_along_it() -> None:
    field = WindField(Wind(mean=[0.0, 3.0, 0.0]), 0.01, batch=2)
    np.testing.assert_array_equal(field.advance(), [[0.0, 3.0, 0.0]] * 2)
    np.testing.assert_allclose(Wind(mean=[0.0, 3.0, 0.0]).axes()[0], [0.0, 1.0, 0.0])


@pytest.mark.parametrize("bad", [{"mean": [1.0, 2.0]}, {"turbulence": "storm"},
                                 {"turbulence": -1.0}, {"altitude": 0.0}, {"seed": -1},
                                 {"speed": 0.0}])
def test_bad_wind_names_the_argument(bad: dict) -> None:
    with pytest.raises(ValueError, match=next(iter(bad))):
        Wind(**bad)


@pytest.mark.parametrize("name", ["quadplane", "tiltrotor", "quadrotor"])
def test_flying_with_the_wind_is_still_air(name: str) -> None:
    """Moving with the air at its speed is flying in still air at rest (but moving)."""
    veh = make_vehicle(name)
    x0, u0 = veh.trim()
    w = np.array([4.0, -2.0, 0.5])
    pos, vel = veh.WIND_STATE
    x_moving = x0.copy()
    x_moving[list(vel)] = x0[list(vel)] + w
    still = veh.dynamics(x0, u0)
    windy = veh.dynamics_in_wind(x_moving, u0, None, None, w)
    expect = still.copy()
    expect[list(pos)] += w
    np.testing.assert_allclose(windy, expect, atol=1e-12)


@pytest.mark.parametrize("name", ["quadplane", "tiltrotor", "quadrotor"])
def test_wind_backends_agree(name: str) -> None:

    veh = make_vehicle(name)
    rng = np.random.default_rng(1)
    x0, u0 = veh.trim()
    x = x0 + 0.1 * rng.standard_normal(veh.n_x)
    u = np.clip(u0 + 0.05 * (veh.upper - veh.lower) * rng.standard_normal(veh.n_u),
                veh.lower, veh.upper)
    ud, udd, w = rng.standard_normal(veh.n_u), rng.standard_normal(veh.n_u), \
        np.array([5.0, 1.0, -0.5])
    ref = veh.dynamics_in_wind(x, u, ud, udd, w)
    cas = np.array(veh.casadi_function("dynamics_in_wind")(x, u, ud, udd, w)).ravel()
    np.testing.assert_allclose(cas, ref, rtol=1e-12, atol=1e-12)
    step = FastStepper(veh)
    assert step.compiled
    xs = step.step(x[None], u[None], ud[None], udd[None], None, 0.01, w[None])
    xn = rk4_step(veh, x[None], u[None], 0.01, ud[None], udd[None], wind=w[None])
    np.testing.assert_allclose(xs, xn, rtol=1e-11, atol=1e-12)
    d = step.derivatives(x[None], u[None], ud[None], udd[None], w[None])
    np.testing.assert_allclose(d[0], ref, rtol=1e-12, atol=1e-12)
    # no wind: the same as before, bit for bit
    np.testing.assert_array_equal(step.step(x[None], u[None], ud[None], udd[None], None, 0.01),
                                  step.step(x[None], u[None], ud[None], udd[None], None, 0.01,
                                            np.zeros((1, 3))))


def test_pvtol_refuses_wind() -> None:
    veh = make_vehicle("pvtol")
    assert veh.WIND_STATE is None
    with pytest.raises(ValueError, match="wind"):
        Plant(vehicle=veh, sensor_noise=np.zeros(veh.n_x), wind=Wind(mean=[1.0, 0, 0]))


def test_quadplane_env_feels_the_wind_and_the_model_does_not() -> None:
    calm = gym.make("tiltbench/QuadPlane-v0").unwrapped
    windy = gym.make("tiltbench/QuadPlane-v0",
                     wind={"mean": [5.0, 0.0, 0.0], "turbulence": "moderate"}).unwrapped
    assert windy.core.flight.wind is not None and calm.core.flight.wind is None
    a = np.zeros(calm.action_space.shape, np.float32)
    for env in (calm, windy):
        env.reset(seed=0)
        for _ in range(50):
            obs, r, term, trunc, info = env.step(a)
        assert np.all(np.isfinite(obs))
        assert info["allocator_status"] in ("optimal", "infeasible_demand")
    # the wind pushes the aircraft: its velocity moves away from the calm run's
    assert np.abs(windy.core.x[0, 3:6] - calm.core.x[0, 3:6]).max() > 0.05
    # the allocators' model is the design model, without the wind
    assert windy.core.allocators[0].vehicle.params == calm.core.allocators[0].vehicle.params


def test_same_wind_seed_same_flight() -> None:
    def fly() -> np.ndarray:
        env = gym.make("tiltbench/Tiltrotor-v0", wind={"turbulence": "severe", "seed": 4})
        env.reset(seed=1)
        for _ in range(30):
            obs, *_ = env.step(np.zeros(env.action_space.shape, np.float32))
        return obs

    np.testing.assert_array_equal(fly(), fly())
