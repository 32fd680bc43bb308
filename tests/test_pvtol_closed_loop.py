"""Seed 000 §3.1 in simulation: PID with the Table 3 gains, mixer vs SVD allocation."""

from __future__ import annotations

import numpy as np
import pytest

from tiltbench.allocators import make_allocator
from tiltbench.control.closed_loop import run_closed_loop
from tiltbench.control.pid import PID, PVTOLAttitudeController
from tiltbench.eval.step_response import step_response
from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.pvtol_profile import pitch_steps as pvtol_pitch_steps
from tiltbench.vehicles.pvtol_profile import yaw_steps as pvtol_yaw_steps
from tiltbench.vehicles.scenario import Scenario, random_steps

SPECS = {"theta": (0.35, 11.0), "psi": (0.25, 15.0)}  # Table 2: overshoot, settling [s]


@pytest.fixture(scope="module")
def runs():
    veh = make_vehicle("pvtol")
    out = {}
    for scenario in (pvtol_pitch_steps(), pvtol_yaw_steps()):
        for name in ("mixer", "svd"):
            out[scenario.name, name] = (scenario, run_closed_loop(
                veh, PVTOLAttitudeController(veh), make_allocator(name, veh), scenario))
    return out


def _responses(runs, scenario_name, allocator, channel):
    scenario, log = runs[scenario_name, allocator]
    assert not log.terminated
    y, _ = log.channel(channel)
    steps = scenario.step_times(channel)
    ends = [s[0] for s in steps[1:]] + [scenario.duration]
    return [step_response(log.t, y, t0, a, b, t_end)
            for (t0, a, b), t_end in zip(steps, ends, strict=True)]


@pytest.mark.parametrize("allocator", ["mixer", "svd"])
def test_pitch_meets_table2(runs, allocator):
    for resp in _responses(runs, "pitch_steps", allocator, "theta"):
        assert resp.overshoot < SPECS["theta"][0]
        assert resp.settling_time < SPECS["theta"][1]


@pytest.mark.parametrize("allocator", ["mixer", "svd"])
def test_yaw_settles_within_table2_but_overshoots_as_its_gains_imply(runs, allocator):
    """Table 2 asks yaw overshoot < 25 %, settling < 15 s. Settling is met; overshoot is not,
    and cannot be with the Table 3 yaw gains: on the seed's own design model (eq. 21, unit
    inertia) they give 38.8 % (characteristic polynomial s³ + s² + 1.5 s + 0.1, Simulink PID
    with N = 100). Without actuator dynamics and rate limits the simulated bench gives that
    figure. With the tilt servos that carry yaw in the loop — their 5.2 rad/s rate limit bounding
    consecutive commands (seed 002 eq. 5) and their 25 rad/s, 15 ms dynamics — it is 35.3 %
    (measured): still above the 25 % of Table 2. The discrepancy with Table 2 is the seed's
    gains', not the simulation's."""
    for resp in _responses(runs, "yaw_steps", allocator, "psi"):
        assert resp.settling_time < SPECS["psi"][1]
        assert 0.30 < resp.overshoot < 0.45
    veh = make_vehicle("pvtol", servo_rate_limit=1e9)  # the design model: no rate limit
    scenario = pvtol_yaw_steps()
    ideal = run_closed_loop(veh, PVTOLAttitudeController(veh), make_allocator(allocator, veh),
                            scenario, actuator_dynamics=False)
    y, _ = ideal.channel("psi")
    t0, a, b = scenario.step_times("psi")[0]
    resp = step_response(ideal.t, y, t0, a, b, scenario.step_times("psi")[1][0])
    assert resp.overshoot == pytest.approx(0.388, abs=0.015)


@pytest.mark.parametrize("scenario_name, other", [("pitch_steps", "psi"), ("yaw_steps", "theta")])
def test_svd_decouples_better_than_the_mixer(runs, scenario_name, other):
    mse = {}
    for name in ("mixer", "svd"):
        y, ref = runs[scenario_name, name][1].channel(other)
        mse[name] = np.mean(np.degrees(y - ref) ** 2)
    # measured with the servo rate limit bounding the commands: 95× lower in the pitch steps,
    # 3.2× in the yaw steps, where the rate-limited tilts cut the static mixer's thrust/tilt
    # pairing during the transients (without the bound: about 400×)
    assert mse["svd"] < 0.5 * mse["mixer"]


def test_trajectory_log_contents(runs):
    scenario, log = runs["pitch_steps", "svd"]
    n = int(round(scenario.duration / 0.005))
    assert log.t.shape == (n,) and log.x.shape == (n, 4) and log.u.shape == (n, 4)
    assert log.meta["allocator"] == "svd" and log.meta["actuator_dynamics"]
    assert set(log.status) <= {"optimal", "saturated"}
    # the actuator dynamics lag the commands; where nothing saturates (the derivative kick at
    # each reference step does, for a few samples), the allocated moments follow the demand
    assert np.abs(log.u - log.u_command).max() > 0
    ok = log.status == "optimal"
    assert ok.mean() > 0.95
    np.testing.assert_allclose(log.v_allocated[ok], log.v_demand[ok], atol=5e-3)


def test_step_response_figures_by_hand():
    t = np.linspace(0, 10, 1001)
    y = np.where(t < 1, 0.0, 1.0 - np.exp(-(t - 1)) * np.cos(3 * (t - 1)))
    r = step_response(t, y, 1.0, 0.0, 1.0, 10.0)
    # peak of 1 - e^{-s} cos(3 s) at the first maximum
    s = np.linspace(0, 3, 300001)
    assert r.overshoot == pytest.approx(np.max(-np.exp(-s) * np.cos(3 * s)), abs=1e-3)
    assert 3.0 < r.settling_time < 4.5
    with pytest.raises(ValueError, match="zero size"):
        step_response(t, y, 1.0, 1.0, 1.0, 10.0)


def test_scenarios_and_pid_validate():
    sc = pvtol_pitch_steps()
    np.testing.assert_allclose(sc.reference([0.0, 3.0, 30.0, 61.0])[:, 0],
                               np.radians([0, 20, -20, 0]))
    with pytest.raises(ValueError, match="times"):
        Scenario("bad", ("a",), ((1.0,),), ((0.0,),), 1.0)
    rs = random_steps(np.random.default_rng(0), ("theta", "psi"), np.radians([30, 30]), 20.0)
    assert np.all(np.abs(rs.reference(np.linspace(0, 20, 50))) <= np.radians(30))
    with pytest.raises(ValueError, match="dt"):
        PID(1.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="gains"):
        PVTOLAttitudeController(make_vehicle("pvtol"), gains="tuned")


def test_a_scenario_at_one_time_equals_its_array_lookup():
    """``Scenario.reference`` of one Python float (the loops' bisection path) is the array
    path's row, at the switching times themselves, between them, before 0 and after the end."""
    rs = random_steps(np.random.default_rng(3), ("theta", "psi"), np.radians([30, 30]), 20.0)
    times = sorted({t for ts in rs.times for t in ts}
                   | {t + 1e-9 for ts in rs.times for t in ts}
                   | {t - 1e-9 for ts in rs.times for t in ts} | {-1.0, 25.0, 0.0})
    rows = rs.reference(np.array(times))
    for t, row in zip(times, rows, strict=True):
        one = rs.reference(float(t))
        assert one.shape == (2,) and one.dtype == np.float64
        np.testing.assert_array_equal(one, row)
