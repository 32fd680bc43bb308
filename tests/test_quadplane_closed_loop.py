"""Seed 001 §4.4–4.5 in simulation: INDI on the quad-plane with the seed's allocators."""

from __future__ import annotations

import numpy as np
import pytest

from tiltbench.allocators import make_allocator
from tiltbench.control.closed_loop import run_closed_loop
from tiltbench.control.indi import QuadPlaneINDI
from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.quadplane_profile import manoeuvre as quadplane_manoeuvre

DT = 0.002


def _envelope(x: np.ndarray) -> bool:
    return abs(x[6]) < 1.2 and abs(x[7]) < 1.2 and abs(x[2]) < 20.0


def _fly(name: str, **options):
    veh = make_vehicle("quadplane")
    return run_closed_loop(veh, QuadPlaneINDI(), make_allocator(name, veh, **options),
                           quadplane_manoeuvre(), incremental=True, envelope=_envelope)


def _tilt_variation(log) -> float:
    """Tilt-command variation per second [rad/s] (seed 001 §4.5's oscillation)."""
    tilts = log.u_command[:, 4:]
    return float(np.abs(np.diff(tilts, axis=0)).sum() / log.t[-1])


def _errors(log) -> tuple[float, float]:
    """Final position error [m] and worst attitude error after the attitude has settled [°]."""
    pos = float(np.abs(log.x[-1, :3] - log.reference[-1, :3]).max())
    after = log.t >= 6.0
    att = float(np.degrees(np.abs(log.x[after, 6:8] - log.reference[after, 3:5])).max())
    return pos, att


@pytest.fixture(scope="module")
def sqp_log():
    return _fly("sqp")


def test_indi_with_sqp_flies_the_manoeuvre_smoothly(sqp_log):
    log = sqp_log
    assert not log.terminated and log.t[-1] == pytest.approx(18.0 - DT)
    pos, att = _errors(log)
    assert pos < 0.15 and att < 0.5
    assert _tilt_variation(log) < 2.0  # measured 0.44 rad/s
    assert set(log.status) <= {"optimal", "infeasible_demand", "max_iterations"}


def test_wls_with_the_seed_weights_oscillates(sqp_log):
    """Seed 001 Table 4: WLS with W_u = diag(3, …, 1) failed with "permanent and uncontrolled
    oscillations in the actuator solution". Our simulation shows the oscillation (tilt commands
    jumping between bounds, hundreds of rad/s of variation) but the vehicle keeps flying with a
    larger position error: the simulated actuators and the INDI loop absorb what, on the real
    vehicle, also excited unmodelled structure and ended the flight."""
    log = _fly("wls")
    assert _tilt_variation(log) > 50 * _tilt_variation(sqp_log)  # measured 337 vs 0.44 rad/s
    pos, _ = _errors(log)
    assert pos > 2 * _errors(sqp_log)[0]


@pytest.mark.slow
def test_seed001_table4_comparison(sqp_log):
    """The rest of Table 4, as our simulation shows it.

    * WLS with identity W_u: the seed reports motor saturation and oscillations after the
      position step; ours stays smooth (no yaw disturbance in the simulated manoeuvre, so the
      differential-motor yaw that saturated rotors 1 and 4 in flight is not excited).
    * WLS with the local tilting constraint, δc = 10° and 5°: bounded oscillations, smaller for
      the tighter constraint — as the seed reports.
    * PIU: clipped solutions cost attitude tracking, as in the seed.
    """
    ident = _fly("wls", W_u=np.ones(12))
    local10 = _fly("wls_local", delta_c=np.radians(10.0))
    local5 = _fly("wls_local", delta_c=np.radians(5.0))
    piu = _fly("piu")
    v_sqp = _tilt_variation(sqp_log)
    assert _tilt_variation(ident) < 5 * v_sqp
    assert _tilt_variation(local5) < _tilt_variation(local10)
    assert _tilt_variation(local10) > 20 * v_sqp
    for log in (ident, local10, local5, piu):
        assert not log.terminated
    assert _errors(piu)[1] > 3 * _errors(sqp_log)[1]
