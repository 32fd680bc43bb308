"""Seed 002 §V.B: the classical controller flies hover → transitions I–III → level flight."""

from __future__ import annotations

import numpy as np
import pytest

from tiltbench.allocators import make_allocator
from tiltbench.control.closed_loop import run_closed_loop
from tiltbench.control.tiltrotor import TiltrotorAttitudeController, TransitionOuterLoop
from tiltbench.eval import metrics
from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.tiltrotor import PHASES
from tiltbench.vehicles.tiltrotor import state_phase as _phase
from tiltbench.vehicles.tiltrotor_profile import transition as tiltrotor_transition


def fly(vehicle, allocator, scenario, x0=None):
    return run_closed_loop(vehicle, TiltrotorAttitudeController(vehicle), allocator, scenario,
                           outer_loop=TransitionOuterLoop(vehicle), x0=x0,
                           envelope=lambda x: abs(x[6]) < 1.0 and abs(x[7]) < 1.0)


@pytest.fixture(scope="module")
def veh():
    return make_vehicle("tiltrotor")


@pytest.fixture(scope="module")
def nullspace_log(veh):
    return fly(veh, make_allocator("nullspace", veh), tiltrotor_transition())


def test_scenario_profile():
    sc = tiltrotor_transition()
    assert sc.duration == pytest.approx(50.0)
    ref = sc.reference(np.array([0.0, 5.0, 22.5, 40.0, 50.0]))
    np.testing.assert_allclose(ref[:, 3], [0.0, 0.0, -20.0, -40.0, -40.0])  # climb 40 m
    np.testing.assert_allclose(ref[:, 4], [0.0, 0.0, 17.0, 34.0, 34.0])  # to 34 m/s
    pitch = np.degrees(sc.reference(np.linspace(0.0, 50.0, 5001))[:, 1])
    assert pitch.max() == pytest.approx(10.0)  # θ ≤ 10° (Fig. 15)
    with pytest.raises(ValueError, match="interpolation"):
        type(sc)("s", ("a",), ((0.0,),), ((0.0,),), 1.0, interpolation="cubic")


def test_nullspace_flies_the_whole_transition(nullspace_log):
    log = nullspace_log
    assert not log.terminated
    assert np.all(np.isfinite(log.x)) and np.all(np.isfinite(log.u))
    phases = [_phase(x) for x in log.x]
    assert set(phases) == set(PHASES)  # every Table 3 phase, in flight order
    order = list(dict.fromkeys(phases))
    assert order == ["vtol", "transition_1", "transition_2", "transition_3", "level"]
    end = log.x[-1]
    assert np.degrees(end[12]) == pytest.approx(90.0)  # rotors fully forward
    assert np.linalg.norm(end[3:6]) == pytest.approx(34.0, abs=1.0)
    # 40 m up at the end of the climb (t = 40 s). In level flight the rotors point forward and
    # nothing holds the altitude but the wing at the profile's pitch: it drifts with the trim
    # (0.22 m/s up since the model's effector authorities were calibrated, 42.2 m at 50 s).
    at40 = log.x[np.searchsorted(log.t, 40.0)]
    assert at40[2] == pytest.approx(-40.0, abs=1.0)
    assert abs(end[2] - at40[2]) / 10.0 < 0.5  # m/s, over the last 10 s
    # pitch follows its profile (roll and yaw: test_lateral_channels_reject_an_offset)
    assert metrics.tracking_mse(log)["theta"] < 4.0  # deg², i.e. under 2° RMS
    # the fan retires in transition III (the seed's Fig. 17): no fan thrust in level flight
    level = np.array([p == "level" for p in phases])
    assert np.abs(log.u[level, 2]).max() < 1e-6
    assert log.status[level][-1] == "optimal"


def test_nullspace_spends_less_allocation_energy_than_gi(veh, nullspace_log):
    gi = fly(veh, make_allocator("nullspace", veh, decouple=False, minimise_energy=False),
             tiltrotor_transition())
    assert not gi.terminated
    e_ns = metrics.energy(nullspace_log, veh.allocation_power, _phase)
    e_gi = metrics.energy(gi, veh.allocation_power, _phase)
    assert e_ns["transition_2"] < e_gi["transition_2"]
    assert e_ns["total"] < e_gi["total"]


@pytest.mark.parametrize("allocator", ["nullspace", "gi"])
def test_lateral_channels_reject_an_offset(veh, allocator):
    """Roll and yaw start 4° and 6° off: the lateral effectors (T_n, A_b, then A_d) bring them
    back and hold them through the transition. (The symmetric model with no disturbance leaves
    them at 1e-17°, so an undisturbed run would test nothing.)"""
    x0, _ = veh.trim()
    x0 = x0.copy()
    x0[6], x0[8] = np.radians(4.0), np.radians(6.0)
    alloc = make_allocator("nullspace", veh) if allocator == "nullspace" else \
        make_allocator("nullspace", veh, decouple=False, minimise_energy=False)
    log = fly(veh, alloc, tiltrotor_transition(), x0=x0)
    assert not log.terminated
    lateral = np.degrees(np.abs(log.x[:, [6, 8]]))
    assert lateral.max() < 8.0
    settled = log.t > 5.0
    assert lateral[settled].max() < 0.5
    moved = np.abs(np.diff(log.u[:, [1, 3]], axis=0)).max()
    assert moved > 0  # the roll/yaw effectors were used


def test_outer_loop_rows_equal_one_call_per_loop(veh):
    """The batched outer loop gives each row what its own loop gives, memories included."""
    rng = np.random.default_rng(4)
    x0, u0 = veh.trim("transition_2")
    n = 6
    singles = [TransitionOuterLoop(veh) for _ in range(n)]
    batched = [TransitionOuterLoop(veh) for _ in range(n)]
    for step in range(5):
        x = x0 + 0.05 * rng.normal(size=(n, veh.n_x))
        u = u0 + 0.02 * rng.normal(size=(n, veh.n_u)) * (veh.upper - veh.lower)
        ref = np.zeros((n, 5 if step % 2 else 3))  # with and without z / vx references
        ref[:, 3:] = rng.normal(size=(n, ref.shape[1] - 3))
        want = [lp(0.0, x[k], u[k], ref[k]) for k, lp in enumerate(singles)]
        got_x, got_u = TransitionOuterLoop.rows(batched, np.zeros(n), x, u, ref)
        np.testing.assert_array_equal(got_x, [w[0] for w in want])
        np.testing.assert_array_equal(got_u, [w[1] for w in want])
    # differently tuned loops still get their own law
    mixed = [TransitionOuterLoop(veh), TransitionOuterLoop(veh, k_v=2.0)]
    one = [TransitionOuterLoop(veh), TransitionOuterLoop(veh, k_v=2.0)]
    got_x, got_u = TransitionOuterLoop.rows(mixed, np.zeros(2), x[:2], u[:2], ref[:2])
    for k in range(2):
        wx, wu = one[k](0.0, x[k], u[k], ref[k])
        np.testing.assert_array_equal(got_u[k], wu)
        np.testing.assert_array_equal(got_x[k], wx)
    assert got_u[0, 0] != got_u[1, 0]
