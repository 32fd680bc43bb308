"""Every period is one compiled call, and it equals the flight step written out in Python.

:meth:`tiltbench.control.flight.Flight.advance` and the environment's period
(:func:`tiltbench.envs.period.fly_period`) run the same kernels
(:func:`tiltbench.control.flight.advance_flight`: faults, actuator model, servos, RK4 in
the wind, sensors). :func:`oracle_advance` below is that step in plain numpy, the test
oracle; with ``Flight.compiled`` switched off the kernels run around the RK4 one by one, and
the environments post-process in a second call. Each must give the same numbers bit for bit.
"""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import tiltbench  # noqa: F401
from tiltbench.allocators import make_allocator
from tiltbench.control.closed_loop import run_closed_loop
from tiltbench.control.flight import FAULT_KINDS, Flight
from tiltbench.control.pid import PVTOLAttitudeController
from tiltbench.control.plant import draw_plant
from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.pvtol_profile import pitch_steps


def oracle_advance(fl: Flight, cmd: np.ndarray, extra: np.ndarray | None) -> np.ndarray:
    """One period of ``fl`` in numpy: what :func:`advance_flight` must compute."""
    veh, f = fl.vehicle, fl.fault
    cmd = np.array(cmd, dtype=float)
    fl.cmd = cmd
    on = None if f is None else fl.steps * fl.dt >= f.time
    faulty = on is not None and on.any()
    drive = cmd
    if faulty:
        drive = cmd.copy()
        j = f.actuator
        for i in np.flatnonzero(on):
            if f.kind == "failed" and fl._motor[j]:
                drive[i, j] = veh.lower[j]
            elif f.kind in ("failed", "stuck"):
                if np.isnan(fl.stuck[i, j]):
                    fl.stuck[i, j] = fl.u[i, j]
                drive[i, j] = fl.stuck[i, j]
            elif f.kind in ("stuck_lower", "stuck_upper"):
                drive[i, j] = veh.lower[j] if f.kind == "stuck_lower" else veh.upper[j]
    if fl.act is not None:
        new = fl.act.step(drive, check=False)
        rate, accel = fl.act.rate, fl.act.accel
        fl.rates[:] = rate
        fl.accels[:] = accel
    else:
        new, rate, accel = np.clip(drive, veh.lower, veh.upper), None, None
    if faulty:
        j = f.actuator
        if f.kind == "failed" and fl._motor[j]:
            new[on, j] = 0.0
        elif f.kind in ("stuck_lower", "stuck_upper"):
            new[on, j] = drive[on, j]
            if fl.act is not None:
                fl.act.y1[on, j] = drive[on, j]
        elif f.kind == "loss":
            h = f.health(veh.n_u)
            for i in np.flatnonzero(on):
                new[i] = fl.u[i] + h * (new[i] - fl.u[i])
                if fl.act is not None:
                    fl.act.y1[i] = new[i]
    phys = new
    if fl._servos:
        half = 0.5 * fl.plant.backlash
        fl._play[:] = np.clip(fl._play, new - half, new + half)
        phys = fl._play + fl.plant.servo_offset
    wind = None if fl.wind is None else fl.wind.advance()
    fl.x = fl.stepper.step(fl.x, phys, rate, accel, extra, fl.dt, wind)
    fl.u, fl.u_physical = new, phys
    if fl._senses:
        n = fl._history.shape[1]
        fl._slot[0] = (fl._slot[0] + 1) % n
        fl._history[:, fl._slot[0]] = fl.x
        draw = fl.plant.sensor_noise * fl._noise_rng.standard_normal(fl.x.shape)
        old = fl._history[:, (fl._slot[0] + 1) % n]
        if np.any(fl.plant.noise_correlation > 0):
            fl._error[:] = fl._keep * fl._error + fl._fresh * draw
            fl.x_measured = old + fl._error
        else:
            fl.x_measured = old + draw
        if fl._imu is not None:
            fl._imu_slot = (fl._imu_slot + 1) % fl._imu.shape[1]
            fl._imu[:, fl._imu_slot] = fl._indi_now(np.arange(fl.batch))
    else:
        fl.x_measured = fl.x
    fl.steps += 1
    return new


def _plant(veh, variant: int):
    plant = draw_plant(veh, np.random.default_rng(variant), 1.0)
    if variant == 1:  # a slow, delayed navigation error on every measured state
        plant = dataclasses.replace(plant, sensor_delay=2, noise_correlation=np.where(
            plant.sensor_noise > 0, 0.3, 0.0))
    if variant == 2 and veh.WIND_STATE is not None:
        plant = plant.with_wind({"mean": [2.0, -1.0, 0.0], "turbulence": "light"})
    if variant == 3:
        plant = dataclasses.replace(plant, imu_delay=2)
    return plant


@pytest.mark.parametrize("kind", [None, *FAULT_KINDS])
@pytest.mark.parametrize("name", ["pvtol", "quadplane", "tiltrotor", "quadrotor"])
def test_the_compiled_flight_step_equals_the_oracle(name: str, kind: str | None) -> None:
    """Drawn plants (noise, delay, servo offsets and backlash), correlated noise, wind and
    turbulence, a delayed IMU, every fault kind on the first and last actuator, a constant
    derivative term every third period and a reset mid-flight: bit for bit."""
    veh = make_vehicle(name)
    x0, u0 = veh.trim()
    indi = hasattr(veh, "measured_pseudo_control")
    for variant in range(4):
        for j in ([0] if kind is None else [0, veh.n_u - 1]):
            fault = None if kind is None else {"actuator": j, "kind": kind, "time": 0.05,
                                               "value": 0.4}
            flights = [Flight(veh, 3, plant=_plant(veh, variant), fault=fault,
                              incremental=variant == 3 and indi) for _ in range(2)]
            for fl in flights:
                for i in range(3):
                    fl.reset_instance(i, x0, u0)
            rng = np.random.default_rng(7)
            for k in range(40):
                cmd = np.clip(u0 + 0.3 * (veh.upper - veh.lower) * rng.uniform(-1, 1, (3, veh.n_u)),
                              veh.lower, veh.upper)
                extra = None if k % 3 else 0.01 * rng.standard_normal((3, veh.n_x))
                if k == 20:
                    for fl in flights:
                        fl.reset_instance(1, x0, u0)
                new = flights[0].advance(cmd, extra)
                np.testing.assert_array_equal(new, oracle_advance(flights[1], cmd, extra))
                a, b = flights
                for attr in ("x", "x_measured", "u", "u_physical", "cmd", "rates", "accels",
                             "stuck", "steps"):
                    np.testing.assert_array_equal(getattr(a, attr), getattr(b, attr),
                                                  err_msg=f"{attr}, variant {variant}")
                if a._imu is not None:
                    np.testing.assert_array_equal(a._indi_measured(np.arange(3)),
                                                  b._indi_measured(np.arange(3)))


ENVS = ["PVTOL-v0", "QuadPlane-v0", "Tiltrotor-v0", "Quadrotor-v0"]


OPTIONS = {
    "model": {},
    # a drawn plant (noise, delay, servos) with a fault, random moments and, where the
    # vehicle flies in the air, wind and turbulence
    "plant": {"plant": 1.0, "plant_seed": 4, "disturbance_std": 0.05,
              "fault": {"actuator": 0, "kind": "stuck", "time": 0.02}},
}


def _options(env_id: str, which: str) -> dict:
    opts = dict(OPTIONS[which])
    if which == "plant" and env_id != "PVTOL-v0":
        opts["wind"] = {"mean": [2.0, -1.0, 0.0], "turbulence": "light"}
    return opts


def _fly_single(env_id: str, mode: str, compiled: bool, which: str, steps: int = 100) -> list:
    env = gym.make(f"tiltbench/{env_id}", action_mode=mode, **_options(env_id, which)).unwrapped
    assert env.core.flight.compiled  # every configuration is one compiled call
    env.core.flight.compiled = compiled
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    out = []
    for _ in range(steps):
        a = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        out.append((obs.copy(), r, term, trunc, {k: np.array(v, copy=True)
                                                 for k, v in info.items()}))
        if term or trunc:
            env.reset()
    return out


def _assert_same(a: list, b: list) -> None:
    assert len(a) == len(b)
    for (oa, ra, ta, ua, ia), (ob, rb, tb, ub, ib) in zip(a, b, strict=True):
        np.testing.assert_array_equal(oa, ob)
        assert (ra, ta, ua) == (rb, tb, ub)
        assert list(ia) == list(ib)
        for k in ia:
            np.testing.assert_array_equal(ia[k], ib[k], err_msg=k)


@pytest.mark.parametrize("which", list(OPTIONS))
@pytest.mark.parametrize("mode", ["actuator", "pseudo"])
@pytest.mark.parametrize("env_id", ENVS)
def test_single_env_one_call_period_equals_the_split_one(env_id: str, mode: str,
                                                         which: str) -> None:
    _assert_same(_fly_single(env_id, mode, True, which),
                 _fly_single(env_id, mode, False, which))


@pytest.mark.parametrize("which", list(OPTIONS))
@pytest.mark.parametrize("mode", ["actuator", "pseudo"])
def test_vector_env_one_call_period_equals_the_split_one(mode: str, which: str) -> None:
    def fly(compiled: bool) -> list:
        vec = gym.make_vec("tiltbench/PVTOL-v0", num_envs=6,
                           vectorization_mode="vector_entry_point", action_mode=mode,
                           **_options("PVTOL-v0", which))
        vec.unwrapped.core.flight.compiled = compiled
        vec.reset(seed=1)
        rng = np.random.default_rng(2)
        out = []
        for _ in range(120):
            obs, r, term, trunc, info = vec.step(rng.uniform(-1, 1, vec.action_space.shape))
            out.append((obs.copy(), r.copy(), term.copy(), trunc.copy(),
                        np.array(info["u"], copy=True)))
        return out

    runs = fly(True), fly(False)
    if mode == "actuator":  # random commands end episodes: an autoreset is compared too
        assert any(step[2].any() or step[3].any() for step in runs[0])
    for a, b in zip(*runs, strict=True):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)


def test_the_plant_changes_the_flight_it_is_given_to() -> None:
    """The plant's noise, servos and wind reach the compiled period (so the equalities above
    compare flights that use them)."""
    runs = {}
    for which in OPTIONS:
        env = gym.make("tiltbench/QuadPlane-v0", **_options("QuadPlane-v0", which)).unwrapped
        env.reset(seed=0)
        for _ in range(20):
            env.step(np.zeros(env.action_space.shape, np.float32))
        flight = env.core.flight
        runs[which] = flight
    model, plant = runs["model"], runs["plant"]
    assert model.x_measured is model.x and model.u_physical is model.u
    assert not np.array_equal(plant.x_measured, plant.x)  # noisy, delayed
    assert not np.array_equal(plant.u_physical, plant.u)  # offset, backlash
    assert not np.array_equal(plant.stuck[0], np.full(plant.vehicle.n_u, np.nan),
                              equal_nan=True)  # the stuck actuator froze


@pytest.mark.parametrize("with_plant", [False, True])
def test_closed_loop_one_call_equals_the_split_one(monkeypatch: pytest.MonkeyPatch,
                                                   with_plant: bool) -> None:
    veh = make_vehicle("pvtol")
    scenario = pitch_steps()
    plant = draw_plant(veh, np.random.default_rng(3)) if with_plant else None
    fault = {"actuator": 1, "kind": "loss", "time": 1.0, "value": 0.5} if with_plant else None
    runs = []
    for compiled in (True, False):
        original = Flight.__init__

        def init(self: Flight, *args: object, _compiled: bool = compiled, _init=original,
                 **kw: object) -> None:
            _init(self, *args, **kw)
            self.compiled = self.compiled and _compiled

        monkeypatch.setattr(Flight, "__init__", init)
        runs.append(run_closed_loop(veh, PVTOLAttitudeController(veh),
                                    make_allocator("svd", veh), scenario, plant=plant,
                                    fault=fault))
        monkeypatch.undo()
    a, b = runs
    assert a.x.shape[0] > 100
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.u, b.u)


def test_period_constants_follow_a_reset_that_replaces_their_arrays() -> None:
    """A reset that grows the reference tables (a scenario with more switches) replaces arrays
    the compiled period reads from its constants (envs.period.PeriodConstants); the next
    period must read the new ones, as the split path does."""
    from tiltbench.vehicles.scenario import Scenario

    def scenario(n: int) -> Scenario:
        times = (tuple(0.02 * k for k in range(n)), (0.0,))
        values = (tuple(np.radians(np.linspace(0.0, 5.0, n)).tolist()), (0.0,))
        return Scenario(name=f"steps{n}", channels=("theta", "psi"), times=times,
                        values=values, commanded=("theta",), duration=1.0)

    def fly(compiled: bool) -> list:
        env = gym.make("tiltbench/PVTOL-v0", action_mode="actuator",
                       scenario=scenario(2)).unwrapped
        env.core.flight.compiled = compiled
        out = []
        for n in (2, 40):  # the second episode's tables are 20x longer
            env.core.scenario_spec = scenario(n)
            env.reset(seed=0)
            before = env.core._ref_t
            for _ in range(30):
                obs, r, *_ = env.step(np.zeros(env.action_space.shape, np.float32))
                out.append((obs.copy(), r))
            assert env.core._ref_t is before
        assert env.core._ref_t.shape[-1] >= 40
        return out

    a, b = fly(True), fly(False)
    for (oa, ra), (ob, rb) in zip(a, b, strict=True):
        np.testing.assert_array_equal(oa, ob)
        assert ra == rb
    assert not np.array_equal(a[29][0], a[59][0])  # the second reference moved the flight


def test_the_period_flies_any_layout_of_actions_alike() -> None:
    """F-ordered actions handed to the core straight, between C-ordered ones (a second
    compiled version of the period), give the same flight."""
    def fly(orders: str) -> list:
        vec = gym.make_vec("tiltbench/PVTOL-v0", num_envs=4,
                           vectorization_mode="vector_entry_point", action_mode="actuator")
        core = vec.unwrapped.core
        vec.reset(seed=5)
        rng = np.random.default_rng(4)
        out = []
        for i in range(40):
            a = np.asarray(rng.uniform(-1, 1, (4, core.n_action)), order=orders[i % 2])
            reward = core.step(a)[0]
            out.append((np.array(core.x, copy=True), np.array(reward, copy=True)))
        return out

    c = fly("CC")
    mixed = fly("CF")
    for (xa, ra), (xb, rb) in zip(c, mixed, strict=True):
        np.testing.assert_array_equal(xa, xb)
        np.testing.assert_array_equal(ra, rb)
