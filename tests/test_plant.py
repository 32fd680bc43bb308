"""Plant ≠ model: perturbed parameters, sensors and servos (tiltbench/control/plant.py)."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import tiltbench  # noqa: F401 - registers the environments
from tiltbench.control.closed_loop import run_closed_loop
from tiltbench.control.flight import Flight
from tiltbench.control.plant import Plant, draw_plant, nominal_plant, profile_noise
from tiltbench.control.registry import classical_controller, classical_outer_loop
from tiltbench.eval import metrics
from tiltbench.eval.bench import without_timings
from tiltbench.eval.runs import RunSpec, build_allocator, execute_run, fly, log_metrics, scenario
from tiltbench.vehicles import available_vehicles, get_profile, make_vehicle
from tiltbench.vehicles.profile import perturbed


@pytest.mark.parametrize("name", available_vehicles())
def test_perturbed_draws_inside_the_profile_ranges(name):
    veh = make_vehicle(name)
    prof = get_profile(veh).plant
    a = perturbed(veh, np.random.default_rng(5))
    b = perturbed(veh, np.random.default_rng(5))
    assert a.params == b.params and a.params != veh.params
    assert perturbed(veh, np.random.default_rng(5), 0.0) is veh
    for field_name, width in prof.relative.items():
        common, each = width if isinstance(width, tuple) else (0.0, width)
        nom = np.atleast_1d(getattr(veh.params, field_name))
        got = np.atleast_1d(getattr(a.params, field_name))
        ratio = got / nom
        lim = (1 + common) * (1 + each)
        assert np.all(ratio <= lim + 1e-12) and np.all(ratio >= (1 - common) * (1 - each) - 1e-12)
    half = perturbed(veh, np.random.default_rng(5), 0.5)  # the same draws, half as far
    for field_name in prof.relative:
        nom = np.atleast_1d(getattr(veh.params, field_name))
        d_full = np.atleast_1d(getattr(a.params, field_name)) - nom
        d_half = np.atleast_1d(getattr(half.params, field_name)) - nom
        assert np.all(np.abs(d_half) <= np.abs(d_full) + 1e-12)


def test_a_shared_factor_and_a_small_imbalance_per_rotor():
    veh = make_vehicle("pvtol")
    ks = np.array([perturbed(veh, np.random.default_rng(s)).params.torque_ratio
                   for s in range(200)]) / veh.params.torque_ratio[0]
    assert np.ptp(ks[:, 0]) > 0.4  # ±30 % for both
    assert np.max(np.abs(ks[:, 0] / ks[:, 1] - 1)) < 0.07  # within ±3 % of each other


def test_bad_spreads_and_plants_are_refused():
    veh = make_vehicle("quadplane")
    for bad in (-0.1, float("nan"), "1", True):
        with pytest.raises(ValueError, match="spread"):
            perturbed(veh, np.random.default_rng(0), bad)
        with pytest.raises(ValueError, match="spread"):
            draw_plant(veh, np.random.default_rng(0), bad)
    with pytest.raises(ValueError, match="sensor_noise"):
        Plant(veh, np.zeros(3))
    with pytest.raises(ValueError, match="sensor_delay"):
        Plant(veh, np.zeros(veh.n_x), -1)
    with pytest.raises(ValueError, match="plant"):
        Flight(make_vehicle("pvtol"), plant=nominal_plant(veh))


def _fly(veh, alloc, sc, plant, size="tiny"):
    fp = get_profile(veh).flight
    return run_closed_loop(veh, classical_controller(veh), build_allocator(alloc, veh),
                           scenario(veh.name, sc, size), envelope=fp.inside,
                           incremental=fp.incremental, outer_loop=classical_outer_loop(veh),
                           plant=plant)


@pytest.mark.parametrize("name,alloc,sc", [("pvtol", "mixer", "pitch_steps"),
                                           ("quadplane", "wls", "manoeuvre")])
def test_the_model_as_plant_flies_exactly_the_nominal_loop(name, alloc, sc):
    veh = make_vehicle(name)
    a = _fly(veh, alloc, sc, None)
    b = _fly(veh, alloc, sc, nominal_plant(veh))
    c = _fly(veh, alloc, sc, draw_plant(veh, np.random.default_rng(3), 0.0))
    assert np.array_equal(a.x, b.x) and np.array_equal(a.u_command, b.u_command)
    assert np.array_equal(a.x, c.x)
    d = _fly(veh, alloc, sc, draw_plant(veh, np.random.default_rng(3)))
    assert not np.array_equal(a.x, d.x)


def test_a_wrong_torque_ratio_costs_the_mixer_cross_coupling():
    veh = make_vehicle("pvtol")
    k = tuple(1.3 * v for v in veh.params.torque_ratio)
    plant = Plant(veh.replace(torque_ratio=k), np.zeros(veh.n_x))
    nominal = metrics.cross_coupling_mse(_fly(veh, "mixer", "pitch_steps", None))["psi"]
    off = metrics.cross_coupling_mse(_fly(veh, "mixer", "pitch_steps", plant))["psi"]
    assert off > 1.3 * nominal


def test_sensors_delay_and_noise_what_the_loop_sees():
    veh = make_vehicle("quadplane")
    x0, u0 = veh.trim()
    delayed = Plant(veh, np.zeros(veh.n_x), 3)
    fl = Flight(veh, 1, plant=delayed, actuator_dynamics=False)
    fl.reset_instance(0, x0, u0)
    truth = []
    cmd = u0.copy()
    cmd[0] += 50.0  # one motor faster: the state moves
    for _ in range(8):
        truth.append(fl.x[0].copy())
        fl.advance(cmd[None])
    truth.append(fl.x[0].copy())
    assert np.array_equal(fl.x_measured[0], truth[-4])  # three periods old
    assert not np.array_equal(fl.x_measured[0], fl.x[0])
    std = np.linspace(0.01, 0.12, veh.n_x)
    noisy = Flight(veh, 400, plant=Plant(veh, std), actuator_dynamics=False)
    for i in range(400):
        noisy.reset_instance(i, x0, u0)
    noisy.advance(np.tile(u0, (400, 1)))
    err = noisy.x_measured - noisy.x
    assert np.allclose(err.std(axis=0), std, rtol=0.15)
    assert np.all(np.abs(err.mean(axis=0)) < 4 * std / np.sqrt(400))


def test_backlash_and_offset_shift_what_the_airframe_gets():
    veh = make_vehicle("quadplane")
    x0, u0 = veh.trim()
    j = veh.actuator_names.index("b1")
    band = np.zeros(veh.n_u)
    band[j] = 0.02
    offset = np.zeros(veh.n_u)
    offset[j] = 0.01
    fl = Flight(veh, 1, plant=Plant(veh, np.zeros(veh.n_x), 0, offset, band),
                actuator_dynamics=False)
    fl.reset_instance(0, x0, u0)
    assert fl.u_physical[0, j] == pytest.approx(u0[j] + 0.01)
    seen = []
    for delta in (0.005, 0.009, 0.02, 0.015, 0.0):
        cmd = u0.copy()
        cmd[j] += delta
        fl.advance(cmd[None])
        seen.append(fl.u_physical[0, j] - 0.01 - u0[j])
        assert fl.u[0, j] == pytest.approx(u0[j] + delta)  # the loop's belief
    # inside the ±0.01 band nothing moves; then it follows 0.01 behind, both ways
    assert seen == pytest.approx([0.0, 0.0, 0.01, 0.01, 0.01])


def test_seeds_above_zero_fly_a_drawn_plant_and_record_it():
    nominal = execute_run(RunSpec("pvtol", "svd", "pitch_steps", 0, "tiny"))
    drawn = execute_run(RunSpec("pvtol", "svd", "pitch_steps", 2, "tiny"))
    again = execute_run(RunSpec("pvtol", "svd", "pitch_steps", 2, "tiny"))
    assert nominal["plant"] is None and nominal["error"] is None
    plant = drawn["plant"]
    assert set(plant["parameters"]) >= {"torque_ratio", "I_yy", "I_zz"}
    assert plant["sensor_delay_periods"] == 1 and plant["sensor_noise"]["theta"] > 0
    assert drawn["plant"] == again["plant"]
    assert without_timings(drawn)["metrics"] == without_timings(again)["metrics"]


def test_env_option_flies_a_plant_and_observes_the_measured_state():
    base = gym.make("tiltbench/PVTOL-v0", action_mode="actuator")
    same = gym.make("tiltbench/PVTOL-v0", action_mode="actuator", plant=0.0, plant_seed=4)
    other = gym.make("tiltbench/PVTOL-v0", action_mode="actuator", plant=1.0, plant_seed=4)
    drawn = other.unwrapped.core.plant
    assert drawn is not None and drawn.changes
    assert dataclasses.asdict(drawn.vehicle.params) != dataclasses.asdict(
        base.unwrapped.core.vehicle.params)
    obs = [e.reset(seed=1)[0] for e in (base, same, other)]
    action = np.full(base.action_space.shape, 0.1, dtype=np.float32)
    for _ in range(20):
        obs = [e.step(action)[0] for e in (base, same, other)]
    assert np.array_equal(obs[0], obs[1]) and not np.array_equal(obs[0], obs[2])
    with pytest.raises(ValueError, match="plant"):
        gym.make("tiltbench/PVTOL-v0", plant=-1.0)


def test_report_sets_the_model_beside_the_perturbed_plants(tmp_path):
    import json

    from tiltbench.cli import main

    assert main(["bench", "--vehicles", "pvtol", "--allocators", "mixer", "svd",
                 "--scenarios", "pitch_steps", "--seeds", "3", "--size", "tiny", "--out",
                 str(tmp_path), "--jobs", "1", "--quiet", "--no-plots"]) in (0, 1)
    doc = json.loads((tmp_path / "results.json").read_text())
    plants = {r["seed"]: r["plant"] for r in doc["runs"] if r["allocator"] == "mixer"}
    assert plants[0] is None and plants[1] and plants[2] and plants[1] != plants[2]
    report = (tmp_path / "report.md").read_text()
    assert "## Design model and perturbed plants" in report
    assert "| pvtol | pitch_steps | mixer | cross-coupling psi |" in report
    assert " ± " in report and "| 2 / 2 |" in report
    assert "On the drawn plants" in report  # the seed 000 comparison, perturbed as well


def test_the_calibrated_seed000_bench_reproduces_its_results_file():
    """docs/measurements/pvtol_bench.json (benchmarks/calibrate_pvtol_bench.py) holds."""
    import importlib.util
    import json
    from pathlib import Path

    root = Path(tiltbench.__file__).parent.parent
    spec = importlib.util.spec_from_file_location(
        "calibrate", root / "benchmarks" / "calibrate_pvtol_bench.py")
    cal = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cal)
    doc = json.loads((root / "docs" / "measurements" / "pvtol_bench.json").read_text())
    c = doc["calibrated"]
    plant = cal.bench_plant(c["friction_n_m_s_per_rad"], c["arm_imbalance_m"],
                            c["torque_ratio_imbalance"])
    row = next(r for r in doc["rows"] if r["experiment"] == "yaw_steps" and r["kind"] == "cross")
    got = cal.fly("mixer", plant, "yaw_steps")
    assert got["cross"] == pytest.approx(row["mixer"], rel=1e-9)
    # the bar: the mixer's cross-coupling within 2x of the seed's hardware
    for r in doc["rows"]:
        if r["kind"] == "cross":
            assert 0.5 < r["mixer"] / r["seed_mixer"] < 2.0


def test_a_plant_record_reads_back_from_json_unchanged():
    import json

    plant = draw_plant(make_vehicle("pvtol"), np.random.default_rng(1))
    record = plant.describe()
    assert json.loads(json.dumps(record)) == record


def test_a_policy_env_draws_the_plant_the_classical_run_flies():
    from tiltbench.eval.runs import plant_seed, run_plant

    spec = RunSpec("pvtol", "svd", "pitch_steps", 2, "tiny")
    env = gym.make("tiltbench/PVTOL-v0", plant=1.0, plant_seed=plant_seed(spec))
    assert env.unwrapped.core.plant.describe() == run_plant(spec, make_vehicle("pvtol")).describe()
    assert plant_seed(RunSpec("pvtol", "svd", "pitch_steps", 0, "tiny")) is None


def test_a_correlated_measurement_error_keeps_its_deviation_and_its_time_constant():
    """Plant.noise_correlation: a first-order Gauss-Markov error of the declared standard
    deviation whose autocorrelation after one period is exp(-dt / tau); white where tau = 0."""
    from tiltbench.control.flight import Flight
    veh = make_vehicle("pvtol")
    sigma, tau = np.zeros(veh.n_x), np.zeros(veh.n_x)
    sigma[:2], tau[0] = 0.01, 0.05  # state 0 correlated, state 1 white
    plant = Plant(veh, sigma, noise_correlation=tau, seed=4)
    flight = Flight(veh, 1, veh.control_dt, plant=plant)
    x0, u0 = veh.trim()
    flight.reset_instance(0, x0, u0)
    errors = []
    for _ in range(8000):
        flight.advance(flight.u)
        errors.append(flight.x_measured[0, :2] - flight.x[0, :2])
    e = np.array(errors)
    assert e.std(axis=0) == pytest.approx([0.01, 0.01], rel=0.1)
    lag1 = [np.corrcoef(e[:-1, k], e[1:, k])[0, 1] for k in range(2)]
    assert lag1[0] == pytest.approx(np.exp(-veh.control_dt / 0.05), abs=0.03)
    assert abs(lag1[1]) < 0.03
    assert plant.describe()["noise_correlation_s"] == {veh.state_names[0]: 0.05}
    with pytest.raises(ValueError, match="noise_correlation"):
        Plant(veh, sigma, noise_correlation=-tau)


@pytest.mark.slow
def test_tiltrotor_navigation_noise_reaches_the_moment_demand_through_the_attitude():
    """docs/plants.md: seed 002's saving shrinks under noise because attitude noise drives the
    attitude PID's moment demand; position and velocity noise barely reach it."""
    veh = make_vehicle("tiltrotor")
    full = profile_noise(veh)

    def demand(states: list[int]) -> np.ndarray:
        noise = np.zeros(veh.n_x)
        noise[states] = full[states]
        plant = Plant(veh, noise, seed=3) if states else None
        return fly(RunSpec("tiltrotor", "gi", "transition", 0, "tiny"), plant=plant).v_demand

    clean = demand([])
    through_position = np.abs(demand(list(range(6))) - clean).max()
    through_attitude = np.abs(demand([6, 7, 8]) - clean).max()
    assert through_attitude > 1.0  # N m: the size of the transition's whole pitch trim
    assert through_position < 0.2 * through_attitude


def test_imu_delay_hands_indi_the_measurement_of_k_periods_ago():
    """``Plant.imu_delay``: the allocator's ``ydot0`` is the airframe's of ``k`` periods ago.

    The state measurement stays exact (only INDI's feedback is late), and ``k = 0`` flies the
    model's loop bit for bit.
    """
    veh = make_vehicle("quadplane")
    seen = []

    class Recorder:
        """Records the ``ydot0`` it is handed and answers the trim."""

        def allocate(self, v, u0=None, x=None, dt=None, health=None, ydot0=None, u_prev=None):
            seen.append(np.array(ydot0))
            return None

    x0, u0 = veh.trim()
    rng = np.random.default_rng(0)
    cmds = u0 + 0.02 * rng.standard_normal((8, veh.n_u)) * (veh.upper - veh.lower)
    for k in (0, 3):
        seen.clear()
        fl = Flight(veh, incremental=True, plant=Plant(veh, np.zeros(veh.n_x), imu_delay=k))
        fl.reset_instance(0, x0, u0)
        now = [fl._indi_now(np.array([0]))[0]]
        for cmd in cmds:
            fl.allocate(0, Recorder(), np.zeros(veh.n_v))
            fl.advance(np.clip(cmd, veh.lower, veh.upper)[None])
            assert np.array_equal(fl.x_measured, fl.x)
            now.append(fl._indi_now(np.array([0]))[0])
        # period j allocates on the measurement of period max(j - k, 0) (at rest before)
        for j, got in enumerate(seen):
            assert np.array_equal(got, now[max(j - k, 0)]), (k, j)
        assert k == 0 or not np.array_equal(seen[-1], now[len(seen) - 1])
    with pytest.raises(ValueError, match="imu_delay"):
        Plant(veh, np.zeros(veh.n_x), imu_delay=1.5)
    assert Plant(veh, np.zeros(veh.n_x), imu_delay=2).describe()["imu_delay_periods"] == 2


def test_a_late_imu_degrades_the_weighted_wls_first():
    """Seed 001 Table 4's mechanism: 32 ms of INDI delay leaves ``sqp`` inside the success
    bounds and takes the seed-``W_u`` ``wls`` out of them (on time both succeed)."""
    veh = make_vehicle("quadplane")
    out = {}
    for alloc in ("wls", "sqp"):
        for k in (0, 16):
            log = _fly(veh, alloc, "manoeuvre", Plant(veh, np.zeros(veh.n_x), imu_delay=k),
                       size="full")
            out[alloc, k] = log.terminated, log_metrics(
                RunSpec("quadplane", alloc, "manoeuvre", 0, "full"), log, veh)["success"]
    assert out["wls", 0] == (False, True) and out["sqp", 0] == (False, True)
    assert out["sqp", 16] == (False, True)
    assert out["wls", 16] == (False, False)
