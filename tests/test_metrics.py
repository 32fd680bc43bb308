"""Every metric against a hand-computed example on a synthetic trajectory log."""

from __future__ import annotations

import numpy as np
import pytest

from tiltbench.control.closed_loop import TrajectoryLog
from tiltbench.eval import metrics


def _log(**over) -> TrajectoryLog:
    n = 4
    x = np.zeros((n, 4))
    x[:, 0] = np.radians([1.0, -1.0, 1.0, -1.0])  # θ error ±1° around a zero reference
    x[:, 1] = np.radians(2.0)  # ψ off by 2° throughout
    fields = dict(
        t=np.arange(n) * 0.5, x=x, reference=np.zeros((n, 2)),
        v_demand=np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0], [0.0, 1.0]]),
        v_allocated=np.array([[1.0, 1.0], [0.0, 2.0], [1.0, 1.0], [0.0, 2.0]]),
        v_actual=np.zeros((n, 2)),
        u_command=np.array([[0.0, 0.0], [1.0, 0.5], [0.0, 0.5], [1.0, 0.5]]),
        u=np.zeros((n, 2)), solve_time=np.array([1.0, 2.0, 3.0, 4.0]) * 1e-6,
        iterations=np.ones(n, dtype=int), status=np.array(["optimal"] * n, dtype=object),
        channels=("theta", "psi"), commanded=np.array([True, False]),
        meta={"dt": 0.5, "state_index": (0, 1)})
    fields.update(over)
    return TrajectoryLog(**fields)


def test_tracking_and_cross_coupling_mse_in_degrees():
    log = _log()
    assert metrics.tracking_mse(log) == {"theta": pytest.approx(1.0)}
    assert metrics.cross_coupling_mse(log) == {"psi": pytest.approx(4.0)}
    assert metrics.percent_change(4.0, 1.0) == pytest.approx(-75.0)
    with pytest.raises(ValueError, match="reference"):
        metrics.percent_change(0.0, 1.0)


def test_residual_stats():
    r = metrics.residual_stats(_log())
    assert r["residual_rms"] == pytest.approx(1.0)
    assert r["residual_max"] == pytest.approx(1.0)
    assert r["residual_angle_deg"] == pytest.approx(22.5)  # 45° and 0°, alternating


def test_actuator_use():
    log = _log()
    lower, upper = np.array([0.0, -1.0]), np.array([1.0, 1.0])
    assert metrics.saturation_fraction(log, lower, upper) == pytest.approx(1.0)  # u0 at 0 or 1
    assert metrics.saturation_fraction(log, np.array([-1.0, -1.0]), np.array([2.0, 2.0])) == 0.0
    # |Δ| of column 0: 1 + 1 + 1 = 3 over 2 s
    assert metrics.tilt_variation(log, [0]) == pytest.approx(1.5)


def test_high_frequency_share():
    t = np.arange(100) * 0.01
    sig = np.sin(2 * np.pi * 1.0 * t) + np.sin(2 * np.pi * 10.0 * t)
    assert metrics.high_frequency_share(sig, 0.01, 5.0) == pytest.approx(0.5, abs=1e-9)
    assert metrics.high_frequency_share(np.sin(2 * np.pi * t), 0.01, 5.0) == \
        pytest.approx(0.0, abs=1e-12)
    assert metrics.high_frequency_share(np.ones(10), 0.1, 1.0) == 0.0


def test_energy_total_and_per_phase():
    log = _log()
    e = metrics.energy(log, lambda x, u: np.full((len(x), 2), 5.0),
                       phase=lambda x: "hover" if x[0] > 0 else "cruise")
    assert e["total"] == pytest.approx(10.0 * 4 * 0.5)
    assert e["hover"] == pytest.approx(10.0) and e["cruise"] == pytest.approx(10.0)


def test_solve_time_and_success():
    log = _log()
    s = metrics.solve_time_stats(log)
    assert s["solve_time_us_median"] == pytest.approx(2.5)
    assert s["solve_time_us_p99"] == pytest.approx(3.97)
    assert metrics.success(log, {"theta": 1.5})
    assert not metrics.success(log, {"theta": 0.5})
    assert not metrics.success(_log(terminated=True), {"theta": 1.5})


def test_metrics_on_a_real_run():
    """The seed-000 comparison through the metrics: svd's cross-coupling far below mixer's."""
    from tiltbench.allocators import make_allocator
    from tiltbench.control.closed_loop import run_closed_loop
    from tiltbench.control.pid import PVTOLAttitudeController
    from tiltbench.vehicles import make_vehicle
    from tiltbench.vehicles.pvtol_profile import pitch_steps as pvtol_pitch_steps

    veh = make_vehicle("pvtol")
    scenario = pvtol_pitch_steps(hold=12.0)
    cc = {}
    for name in ("mixer", "svd"):
        log = run_closed_loop(veh, PVTOLAttitudeController(veh), make_allocator(name, veh),
                              scenario)
        cc[name] = metrics.cross_coupling_mse(log)["psi"]
        assert set(metrics.tracking_mse(log)) == {"theta"}
        assert metrics.success(log, {"theta": 10.0})
    assert metrics.percent_change(cc["mixer"], cc["svd"]) < -90.0


def test_failure_reason_says_why():
    log = _log()
    assert metrics.failure_reason(log, {"theta": 1.5}) is None
    reason = metrics.failure_reason(log, {"theta": 0.5})
    assert reason.startswith("tracking: theta RMS") and "> 0.5" in reason
    assert metrics.failure_reason(_log(terminated=True), {"theta": 1.5}).startswith(
        "left the envelope")


def test_vector_angle_is_accurate_near_zero_and_pi():
    from tiltbench.eval.metrics import vector_angle

    a = np.array([[1.0, 0.0, 0.0]] * 3)
    b = np.array([[1.0, 1e-9, 0.0], [np.cos(0.3), np.sin(0.3), 0.0], [-1.0, 1e-9, 0.0]])
    got = vector_angle(a, b)
    assert got[0] == pytest.approx(1e-9, rel=1e-6)  # arccos of the cosine gives 0 here
    assert got[1] == pytest.approx(0.3, rel=1e-12)
    assert got[2] == pytest.approx(np.pi - 1e-9, rel=1e-12)
    cos0 = float(a[0] @ b[0] / np.linalg.norm(b[0]))
    assert np.arccos(min(cos0, 1.0)) == 0.0  # what the plain formula returned
