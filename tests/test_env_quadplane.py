"""tiltbench/QuadPlane-v0: contracts, determinism, vector twin, INDI pseudo mode, motor failure."""

from __future__ import annotations

import warnings
from functools import partial

import gymnasium as gym
import numpy as np
import pytest
from conftest import assert_vector_equals_singles
from gymnasium.utils.env_checker import check_env

from tiltbench.control.indi import QuadPlaneINDI
from tiltbench.envs.core import TiltbenchEnv, TiltbenchVectorEnv

QuadPlaneEnv = partial(TiltbenchEnv, "quadplane")
QuadPlaneVectorEnv = partial(TiltbenchVectorEnv, "quadplane")

MODES = ["pseudo", "actuator"]


@pytest.mark.parametrize("mode", MODES)
def test_check_env_gymnasium_and_sb3(mode):
    sb3_check = pytest.importorskip("stable_baselines3.common.env_checker").check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make("tiltbench/QuadPlane-v0", action_mode=mode,
                           allocator="wls").unwrapped, skip_render_check=True)
        sb3_check(QuadPlaneEnv(action_mode=mode, allocator="wls"), warn=True)


@pytest.mark.parametrize("mode", MODES)
def test_same_seed_same_rollout_and_bad_actions(mode):
    def roll():
        env = QuadPlaneEnv(action_mode=mode, allocator="wls", observation_noise=(0.001, 0.01))
        obs, _ = env.reset(seed=7)
        rng = np.random.default_rng(1)
        out = [obs]
        for _ in range(200):
            obs, r, term, trunc, info = env.step(rng.uniform(-0.2, 0.2, env.action_space.shape))
            out.append(np.append(obs, r))
            total = info["reward_tracking"] + info["reward_cross_coupling"] + \
                info["reward_effort"] + info["reward_termination"]
            assert r == pytest.approx(total, rel=1e-12, abs=1e-12)
            if term or trunc:
                break
        return np.concatenate(out), env

    a, env = roll()
    b, _ = roll()
    np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="action"):
        env.step(np.full(env.action_space.shape, np.nan))
    with pytest.raises(ValueError, match="action"):
        env.step(np.zeros(3))


def test_zero_pseudo_action_is_hover():
    """With ``u_d`` at the hover trim (the seed's ``u_d`` — motors at 100 rad/s — trades some
    vertical acceleration for motor speed by design), zero demanded acceleration holds still."""
    from tiltbench.allocators import make_allocator
    from tiltbench.vehicles import make_vehicle

    veh = make_vehicle("quadplane")
    env = QuadPlaneEnv(allocator=make_allocator("sqp", veh, u_d=veh.trim()[1]))
    env.reset(seed=0)
    for _ in range(500):
        obs, r, term, trunc, _ = env.step(np.zeros(6))
    assert not term
    speeds = np.abs(env.core.x[0, 3:6])
    assert speeds.max() < 0.05  # holds still (only the start jitter's attitude is left)


def test_indi_policy_tracks_the_seed_manoeuvre_through_the_env():
    """The env's pseudo mode with an INDI error controller as the 'policy' = the closed loop."""
    env = QuadPlaneEnv(scenario="manoeuvre", allocator="sqp")
    env.reset(seed=0)
    ctrl = QuadPlaneINDI()
    while True:
        v = ctrl(env.core.x, env.core.references())[0]
        obs, r, term, trunc, info = env.step(np.clip(v / env.core.pseudo_scale, -1, 1))
        if term or trunc:
            break
    assert trunc and not term
    assert np.abs(obs[:3]).max() < 0.2  # position errors [m]
    assert np.abs(obs[3:5]).max() < np.radians(1.0)


def test_vector_env_equals_n_singles():
    n = 3
    kwargs = {"action_mode": "actuator", "max_episode_steps": 40}
    vec = QuadPlaneVectorEnv(num_envs=n, **kwargs)
    singles = [QuadPlaneEnv(**kwargs) for _ in range(n)]
    obs_v, _ = vec.reset(seed=4)
    obs_s = [e.reset(seed=4 + i)[0] for i, e in enumerate(singles)]
    np.testing.assert_array_equal(obs_v, np.array(obs_s))
    actions = np.random.default_rng(0).uniform(-0.05, 0.05, (90, n, 12))
    actions[..., :4] += 0.5  # around hover speed
    assert_vector_equals_singles(vec, singles, actions)


def test_random_actuator_steps_stay_finite():
    env = QuadPlaneEnv(action_mode="actuator")
    env.reset(seed=3)
    rng = np.random.default_rng(3)
    for _ in range(3000):
        obs, r, term, trunc, _ = env.step(rng.uniform(-1, 1, 12))
        assert np.all(np.isfinite(obs)) and np.isfinite(r)
        assert env.observation_space.contains(obs)
        if term or trunc:
            env.reset()


def _fly_with_fault(allocator: str, fault: dict, scenario: str = "manoeuvre"):
    env = QuadPlaneEnv(allocator=allocator, fault=fault, scenario=scenario)
    env.reset(seed=0)
    ctrl = QuadPlaneINDI()
    statuses = []
    while True:
        v = ctrl(env.core.x, env.core.references())[0]
        obs, r, term, trunc, info = env.step(np.clip(v / env.core.pseudo_scale, -1, 1))
        statuses.append(info["allocator_status"])
        if term or trunc:
            return obs, term, info, statuses, env


@pytest.mark.parametrize("allocator, servo", [
    ("sqp", 4), ("wls", 8),
    pytest.param("sqp", 8, marks=pytest.mark.slow), pytest.param("wls", 4, marks=pytest.mark.slow),
])
def test_stuck_tilt_servo_mid_flight_is_flown_around(allocator, servo):
    """Rotor 1's elevation (4) or azimuth (8) servo sticks at 1 s; told of it, WLS and SQP fly
    the whole seed-001 manoeuvre on the other eleven actuators (measured: SQP's errors as
    without the fault, 0.09–0.12 m and 0.12°; WLS 0.6 m, its usual oscillation)."""
    obs, term, info, _, _ = _fly_with_fault(allocator, {"actuator": servo, "time": 1.0,
                                                        "kind": "stuck"})
    assert not term
    limit = 0.2 if allocator == "sqp" else 1.0
    assert np.abs(obs[:3]).max() < limit
    assert np.degrees(np.abs(obs[3:6])).max() < 2.0


def test_a_dead_motor_is_beyond_this_airframe_in_hover():
    """Rotor 1 stops at 1 s. Three rotors at 950 rad/s lift 23.8 N against a 22.9 N weight, but
    balancing roll and pitch forces the diagonal rotor down (SQP ends with rotor 3 at its
    100 rad/s minimum): about 16 N, so the vehicle sinks whatever the allocator does. The
    allocator says so: the demand becomes infeasible."""
    _, _, info, statuses, env = _fly_with_fault("sqp", {"actuator": 0, "time": 1.0,
                                                        "kind": "failed"}, "random_steps")
    assert info["u"][0] == 0.0
    after = statuses[int(1.5 / 0.002):]
    assert np.mean([s == "infeasible_demand" for s in after]) > 0.5
    veh = env.core.vehicle
    assert 3 * veh.params.K_T * veh.params.omega_max**2 > veh.params.mass * veh.params.gravity


def test_render_rgb_array():
    env = QuadPlaneEnv(render_mode="rgb_array", allocator="wls")
    env.reset(seed=0)
    env.step(np.zeros(6))
    frame = env.render()
    assert frame.ndim == 3 and frame.dtype == np.uint8 and frame.std() > 0
    env.close()


@pytest.mark.parametrize("mode", ["pseudo", "actuator"])
def test_a_dead_motor_stays_inside_the_observation_space(mode):
    """A failed motor stops at 0 rad/s, below its 100 rad/s bound: still a valid observation."""
    env = QuadPlaneEnv(action_mode=mode, allocator="wls",
                       fault={"actuator": 0, "time": 0.02, "kind": "failed"})
    obs, _ = env.reset(seed=0)
    for _ in range(200):
        obs, _, term, trunc, _ = env.step(np.zeros(env.action_space.shape))
        assert env.observation_space.contains(obs), obs[-12:]
        if term or trunc:
            break
    assert env.unwrapped.core.u[0, 0] == 0.0  # the motor did stop
