"""Actuator models: seed 001 eqs. 22–24 sample for sample, exact delay and rate limit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.actuators import ActuatorModel, first_order, rediscretise, second_order

SEED_TF = {  # (num in z^-1, den in z^-1, delay samples), seed 001 eqs. 22-24 at 500 Hz
    "motor": ([0.0, 0.05824], [1.0, -0.9418], 0),
    "elevation": ([0.0, 0.006779, 0.006384], [1.0, -1.822, 0.8353], 6),
    "azimuth": ([0.0, 0.00386, 0.003679], [1.0, -1.858, 0.8659], 6),
}
COLUMN = {"motor": 0, "elevation": 4, "azimuth": 8}


def _quadplane_model(batch: int = 1) -> tuple[ActuatorModel, np.ndarray]:
    veh = make_vehicle("quadplane")
    model = veh.actuator_model(batch=batch)
    _, u0 = veh.trim()
    model.reset(u0)
    return model, u0


@pytest.mark.parametrize("kind", list(SEED_TF))
def test_small_step_equals_seed_transfer_function(kind):
    model, u0 = _quadplane_model()
    j = COLUMN[kind]
    amp = 50.0 if kind == "motor" else 0.01  # small enough that no rate limit acts
    cmd = u0.copy()
    cmd[j] += amp
    out = np.array([model.step(cmd)[0, j] for _ in range(400)])
    num, den, delay = SEED_TF[kind]
    # The model rests at u0 with input history u0 / DC gain (the seed's fits are not exactly
    # unit gain), so the response is u0 plus the transfer function's response to the input
    # increment. The command is c[0], held from sample 0; out[k] is y[k + 1].
    increment = cmd[j] - u0[j] * sum(den) / sum(num)
    steps = np.zeros(401)
    steps[delay:] = increment
    expected = u0[j] + signal.lfilter(num, den, steps)[1:]
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-12)


def test_delay_is_exact():
    model, u0 = _quadplane_model()
    cmd = u0.copy()
    cmd[4] += 0.01
    out = np.array([model.step(cmd)[0, 4] for _ in range(10)])
    # z^-6 pure delay, then the numerator's z^-1 (the hold): y moves 7 samples after c[0]
    assert np.all(out[:6] == u0[4])
    assert out[6] > u0[4]


def test_rate_limit_is_exact():
    model, u0 = _quadplane_model()
    cmd = u0.copy()
    cmd[4] = np.radians(-80.0)  # large elevation step
    cmd[8] = np.radians(40.0)  # large azimuth step
    prev = model.position.copy()
    slopes_el, slopes_az = [], []
    for _ in range(60):
        y = model.step(cmd)
        slopes_el.append((y[0, 4] - prev[0, 4]) / 0.002)
        slopes_az.append((y[0, 8] - prev[0, 8]) / 0.002)
        prev = y.copy()
    assert min(slopes_el) == pytest.approx(-11.34, abs=1e-9)
    assert max(slopes_az) == pytest.approx(9.95, abs=1e-9)
    assert np.all(np.array(slopes_el) >= -11.34 - 1e-9)
    assert np.all(np.array(slopes_az) <= 9.95 + 1e-9)


def test_position_limits_hold():
    model, u0 = _quadplane_model()
    cmd = u0.copy()
    cmd[:4] = 5000.0
    cmd[8:] = 3.0
    for _ in range(2000):
        y = model.step(cmd)
    assert np.all(y[0] <= model.upper) and np.all(y[0] >= model.lower)
    np.testing.assert_allclose(y[0, :4], 950.0)  # motor DC gain 1.0007 pushes into the limit
    # The command is clipped to ±45°; the seed's azimuth fit (eq. 23) has DC gain 0.954, so the
    # servo settles short of the limit, exactly as the identified model says.
    dc = (0.00386 + 0.003679) / (1 - 1.858 + 0.8659)
    np.testing.assert_allclose(y[0, 8:], np.radians(45.0) * dc, rtol=1e-6)


def test_rediscretised_step_matches_at_common_samples():
    """ZOH discretisations are exact for step inputs, so the 250 Hz model reproduces the
    identified 500 Hz step response at the shared instants."""
    veh = make_vehicle("quadplane")
    _, u0 = veh.trim()
    fast = veh.actuator_model(dt=0.002)
    slow = veh.actuator_model(dt=0.004)
    fast.reset(u0)
    slow.reset(u0)
    cmd = u0.copy()
    cmd[0] += 40.0
    cmd[4] += 0.01
    cmd[8] += 0.01
    y_fast = np.array([fast.step(cmd)[0] for _ in range(200)])
    y_slow = np.array([slow.step(cmd)[0] for _ in range(100)])
    np.testing.assert_allclose(y_slow, y_fast[1::2], atol=1e-9, rtol=0)


def test_rediscretise_same_rate_is_identity():
    ch = make_vehicle("quadplane").actuator_channels()[4]
    assert rediscretise(ch, 0.002) is ch


def test_continuous_builders_have_unit_gain_and_expected_pole():
    fo = first_order(0.035, 0.005)
    assert fo.dc_gain == pytest.approx(1.0)
    assert -fo.den[1] == pytest.approx(np.exp(-0.005 / 0.035))
    so = second_order(25.0, 0.7, 0.005)
    assert so.dc_gain == pytest.approx(1.0)
    poles = np.roots(so.den)
    np.testing.assert_allclose(np.abs(np.log(poles)) / 0.005, 25.0, rtol=1e-9)


def test_motor_preset_is_seed_30_rad_per_s():
    ch = make_vehicle("quadplane").actuator_channels()[0]
    # pole 0.9418 at 500 Hz ⇔ corner frequency ≈ 30 rad/s (Table 1)
    assert -np.log(-ch.den[1]) / 0.002 == pytest.approx(30.0, rel=0.01)


def test_batched_randomised_instances_are_reproducible_and_differ():
    veh = make_vehicle("pvtol")
    a = veh.actuator_model(batch=8, rng=np.random.default_rng(7), spread=0.3)
    b = veh.actuator_model(batch=8, rng=np.random.default_rng(7), spread=0.3)
    np.testing.assert_array_equal(a.num, b.num)
    assert not np.allclose(a.num[0], a.num[1])
    _, u0 = veh.trim()
    a.reset(u0)
    cmd = np.tile(u0, (8, 1))
    cmd[:, 1] += 0.2
    for _ in range(30):
        y = a.step(cmd)
    assert np.unique(np.round(y[:, 1], 12)).size > 1


def test_batch_of_identical_instances_equals_single():
    veh = make_vehicle("tiltrotor")
    _, u0 = veh.trim()
    single, many = veh.actuator_model(), veh.actuator_model(batch=5)
    single.reset(u0)
    many.reset(u0)
    rng = np.random.default_rng(3)
    for _ in range(50):
        cmd = rng.uniform(veh.lower, veh.upper)
        np.testing.assert_array_equal(np.repeat(single.step(cmd), 5, axis=0), many.step(cmd))


def test_bad_input_raises():
    veh = make_vehicle("pvtol")
    model = veh.actuator_model()
    with pytest.raises(ValueError, match="command"):
        model.step(np.zeros(3))
    with pytest.raises(ValueError, match="command"):
        model.step(np.full(4, np.nan))
    with pytest.raises(ValueError, match="dt"):
        veh.actuator_model(dt=-1.0)
    with pytest.raises(ValueError, match="rng"):
        veh.actuator_model(spread=0.2)
    with pytest.raises(ValueError, match="lower"):
        ActuatorModel(veh.actuator_channels(), veh.upper, veh.lower, 0.005)



def test_the_zoh_discretisation_matches_scipy_signal():
    """second_order and rediscretise (expm, no scipy.signal) against scipy.signal.

    ``second_order`` gives cont2discrete's coefficients; a rediscretised channel's sampled
    step response equals the original's at the common sample instants (a ZOH discretisation
    of a step is exact at every rate).
    """
    from scipy import signal

    from tiltbench.vehicles.actuators import first_order, rediscretise, second_order

    def step(spec, n):
        _, y = signal.dlsim((np.array(spec.num), np.array(spec.den), spec.dt), np.ones(n))
        return y[:, 0]

    for wn, zeta, dt in [(31.4, 0.7, 0.0025), (120.0, 1.3, 0.01), (5.0, 0.3, 0.02)]:
        num, den, _ = signal.cont2discrete(([wn**2], [1.0, 2 * zeta * wn, wn**2]), dt, "zoh")
        spec = second_order(wn, zeta, dt)
        np.testing.assert_allclose(spec.num[1:], np.ravel(num)[1:], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(spec.den, den, rtol=1e-12, atol=1e-15)
        for base in (spec, first_order(0.05, dt)):
            again = rediscretise(base, 0.004)
            y_again, y_base = step(again, 500), step(base, int(round(2.0 / base.dt)))
            every = int(round(0.02 / 0.004)), int(round(0.02 / base.dt))  # y[m]: t = m dt
            np.testing.assert_allclose(y_again[every[0]::every[0]][:90],
                                       y_base[every[1]::every[1]][:90], atol=1e-9)
