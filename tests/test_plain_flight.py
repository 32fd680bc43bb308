"""The compiled period of a plain flight (no fault, servo or sensor model) equals the general one.

:attr:`tiltbench.control.flight.Flight.plain` sends ``Flight.advance`` and the environment's
period through one compiled call (:func:`tiltbench.control.flight.advance_plain`,
:func:`tiltbench.envs.period.fly_period`); switching it off takes the general Python path.
Both must give the same numbers bit for bit.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import tiltbench  # noqa: F401
from tiltbench.allocators import make_allocator
from tiltbench.control.closed_loop import run_closed_loop
from tiltbench.control.flight import Flight
from tiltbench.control.pid import PVTOLAttitudeController
from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.pvtol_profile import pitch_steps

ENVS = ["PVTOL-v0", "QuadPlane-v0", "Tiltrotor-v0", "Quadrotor-v0"]


def _fly_single(env_id: str, mode: str, plain: bool, steps: int = 150) -> list:
    env = gym.make(f"tiltbench/{env_id}", action_mode=mode).unwrapped
    assert env.core.flight.plain  # the default configuration is a plain flight
    env.core.flight.plain = plain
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


@pytest.mark.parametrize("mode", ["actuator", "pseudo"])
@pytest.mark.parametrize("env_id", ENVS)
def test_single_env_plain_period_equals_general(env_id: str, mode: str) -> None:
    _assert_same(_fly_single(env_id, mode, True), _fly_single(env_id, mode, False))


@pytest.mark.parametrize("mode", ["actuator", "pseudo"])
def test_vector_env_plain_period_equals_general(mode: str) -> None:
    def fly(plain: bool) -> list:
        vec = gym.make_vec("tiltbench/PVTOL-v0", num_envs=6,
                           vectorization_mode="vector_entry_point", action_mode=mode)
        vec.unwrapped.core.flight.plain = plain
        vec.reset(seed=1)
        rng = np.random.default_rng(2)
        out = []
        for _ in range(120):  # random actions end episodes: autoresets included
            obs, r, term, trunc, info = vec.step(rng.uniform(-1, 1, vec.action_space.shape))
            out.append((obs.copy(), r.copy(), term.copy(), trunc.copy(),
                        np.array(info["u"], copy=True)))
        return out

    for a, b in zip(fly(True), fly(False), strict=True):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)


def test_plain_flight_is_off_with_a_fault_or_plant_sensors() -> None:
    env = gym.make("tiltbench/PVTOL-v0", fault={"actuator": 0, "kind": "stuck", "time": 0.5})
    assert not env.unwrapped.core.flight.plain
    env = gym.make("tiltbench/PVTOL-v0", plant=0.1)
    flight = env.unwrapped.core.flight
    assert flight.plain == (not flight._senses and not flight._servos)


def test_closed_loop_plain_equals_general(monkeypatch: pytest.MonkeyPatch) -> None:
    veh = make_vehicle("pvtol")
    scenario = pitch_steps()
    runs = []
    for plain in (True, False):
        original = Flight.__init__

        def init(self: Flight, *args: object, _plain: bool = plain, _init=original,
                 **kw: object) -> None:
            _init(self, *args, **kw)
            self.plain = self.plain and _plain

        monkeypatch.setattr(Flight, "__init__", init)
        runs.append(run_closed_loop(veh, PVTOLAttitudeController(veh),
                                    make_allocator("svd", veh), scenario))
        monkeypatch.undo()
    a, b = runs
    assert a.x.shape[0] > 100
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.u, b.u)


def test_period_constants_follow_a_reset_that_replaces_their_arrays() -> None:
    """A reset that grows the reference tables (a scenario with more switches) replaces arrays
    the compiled period reads from its constants (envs.period.PeriodConstants); the next
    period must read the new ones, as the general path does."""
    from tiltbench.vehicles.scenario import Scenario

    def scenario(n: int) -> Scenario:
        times = (tuple(0.02 * k for k in range(n)), (0.0,))
        values = (tuple(np.radians(np.linspace(0.0, 5.0, n)).tolist()), (0.0,))
        return Scenario(name=f"steps{n}", channels=("theta", "psi"), times=times,
                        values=values, commanded=("theta",), duration=1.0)

    def fly(plain: bool) -> list:
        env = gym.make("tiltbench/PVTOL-v0", action_mode="actuator",
                       scenario=scenario(2)).unwrapped
        env.core.flight.plain = plain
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
