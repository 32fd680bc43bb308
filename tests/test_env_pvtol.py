"""tiltbench/PVTOL-v0: the Gymnasium and SB3 contracts, determinism, vector twin, faults."""

from __future__ import annotations

import pickle
import subprocess
import sys
import warnings
from functools import partial

import gymnasium as gym
import numpy as np
import pytest
from conftest import assert_vector_equals_singles
from gymnasium.utils.env_checker import check_env

from tiltbench.envs.core import TiltbenchEnv, TiltbenchVectorEnv

PVTOLEnv = partial(TiltbenchEnv, "pvtol")
PVTOLVectorEnv = partial(TiltbenchVectorEnv, "pvtol")

MODES = ["pseudo", "actuator"]


def _rollout(env, seed: int, n: int, actions: np.ndarray | None = None):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = [obs]
    for k in range(n):
        a = rng.uniform(-1, 1, env.action_space.shape) if actions is None else actions[k]
        obs, r, term, trunc, info = env.step(a)
        out.append(np.concatenate([obs, [r, term, trunc]]))
        if term or trunc:
            break
    return np.array(out, dtype=object)


@pytest.mark.slow
def test_registered_on_import_from_a_bare_program():
    code = ("import gymnasium as gym; env = gym.make('tiltbench:tiltbench/PVTOL-v0'); "
            "env.reset(seed=0); print(env.step(env.action_space.sample())[1])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert float(out.stdout.strip().splitlines()[-1]) <= 0.0


@pytest.mark.parametrize("mode", MODES)
def test_gymnasium_check_env_without_warnings(mode):
    env = gym.make("tiltbench/PVTOL-v0", action_mode=mode).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)


@pytest.mark.parametrize("mode", MODES)
def test_sb3_check_env(mode):
    sb3_check = pytest.importorskip("stable_baselines3.common.env_checker").check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sb3_check(PVTOLEnv(action_mode=mode), warn=True)


@pytest.mark.parametrize("mode", MODES)
def test_same_seed_same_rollout(mode):
    a = _rollout(PVTOLEnv(action_mode=mode, observation_noise=(0.01, 0.05),
                          disturbance_std=0.01, randomise_actuators=0.2), 3, 200)
    b = _rollout(PVTOLEnv(action_mode=mode, observation_noise=(0.01, 0.05),
                          disturbance_std=0.01, randomise_actuators=0.2), 3, 200)
    assert len(a) == len(b) == 201
    np.testing.assert_array_equal(np.vstack(a[1:]).astype(float), np.vstack(b[1:]).astype(float))
    c = _rollout(PVTOLEnv(action_mode=mode, observation_noise=(0.01, 0.05)), 4, 20)
    assert not np.array_equal(np.asarray(a[0]), np.asarray(c[0]))


def test_pickle_round_trip_continues_identically():
    env = PVTOLEnv()
    env.reset(seed=1)
    for _ in range(10):
        env.step(np.array([0.3, -0.2]))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(20):
        a = np.array([0.1, 0.4])
        o1, r1, *_ = env.step(a)
        o2, r2, *_ = clone.step(a)
        np.testing.assert_array_equal(o1, o2)
        assert r1 == r2


@pytest.mark.parametrize("mode", MODES)
def test_bad_actions_raise(mode):
    env = PVTOLEnv(action_mode=mode)
    env.reset(seed=0)
    n = env.action_space.shape[0]
    with pytest.raises(ValueError, match="action"):
        env.step(np.full(n, np.nan))
    with pytest.raises(ValueError, match="action"):
        env.step(np.zeros(n + 1))


@pytest.mark.parametrize("mode", MODES)
def test_out_of_range_action_acts_as_the_bound(mode):
    n = PVTOLEnv(action_mode=mode).action_space.shape[0]
    big = np.tile([5.0, -7.0], n // 2)
    a = _rollout(PVTOLEnv(action_mode=mode), 2, 50, np.tile(big, (50, 1)))
    b = _rollout(PVTOLEnv(action_mode=mode), 2, 50, np.tile(np.clip(big, -1, 1), (50, 1)))
    np.testing.assert_array_equal(np.vstack(a[1:]).astype(float), np.vstack(b[1:]).astype(float))


@pytest.mark.parametrize("mode", MODES)
def test_random_steps_stay_finite_and_rewards_add_up(mode):
    env = PVTOLEnv(action_mode=mode)
    env.reset(seed=5)
    rng = np.random.default_rng(5)
    steps = 10_000 if mode == "actuator" else 3_000
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
        assert np.all(np.isfinite(obs)) and np.isfinite(r)
        assert env.observation_space.contains(obs)
        total = info["reward_tracking"] + info["reward_cross_coupling"] + info["reward_effort"] \
            + info["reward_termination"]
        assert r == pytest.approx(total, rel=1e-12, abs=1e-12)
        if term or trunc:
            env.reset()


@pytest.mark.parametrize("mode", MODES)
def test_vector_env_equals_n_single_envs(mode):
    n = 4
    kwargs = {"action_mode": mode, "observation_noise": (0.005, 0.02),
              "randomise_actuators": 0.2, "max_episode_steps": 60}
    vec = PVTOLVectorEnv(num_envs=n, **kwargs)
    singles = [PVTOLEnv(**kwargs) for _ in range(n)]
    obs_v, _ = vec.reset(seed=10)
    obs_s = [e.reset(seed=10 + i)[0] for i, e in enumerate(singles)]
    np.testing.assert_array_equal(obs_v, np.array(obs_s))
    rng = np.random.default_rng(0)
    # 150 steps cross the 60-step episode ends: next-step autoreset
    actions = rng.uniform(-1, 1, (150, n, *vec.single_action_space.shape))
    assert_vector_equals_singles(vec, singles, actions)


def test_gym_make_vec_uses_the_vector_entry_point():
    vec = gym.make_vec("tiltbench/PVTOL-v0", num_envs=3, vectorization_mode="vector_entry_point",
                       action_mode="actuator")
    assert isinstance(vec.unwrapped, TiltbenchVectorEnv)
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (3, 10)


def test_seed_scenarios_and_truncation():
    env = PVTOLEnv(scenario="pitch_steps")
    env.reset(seed=0)
    steps = 0
    while True:
        *_, term, trunc, info = env.step(np.zeros(2))
        steps += 1
        if term or trunc:
            break
    assert trunc and not term and steps == int(round(62.0 / 0.005))
    # the yaw axis is not commanded in the pitch scenario: its error is cross-coupling
    assert info["reward_cross_coupling"] <= 0.0


def test_failed_tilt_servo_with_the_wls_allocator_keeps_flying():
    """Servo δ2 sticks at 1 s; WLS told of it keeps tracking with the remaining actuators."""
    env = PVTOLEnv(allocator="wls", fault={"actuator": 3, "time": 1.0, "kind": "stuck"},
                   scenario="yaw_steps")
    obs, _ = env.reset(seed=0)
    from tiltbench.control.pid import PVTOLAttitudeController

    ctrl = PVTOLAttitudeController(env.core.vehicle)
    for _ in range(int(30.0 / 0.005)):
        x = env.core.x
        v = ctrl(x, env.core.references())[0]
        obs, r, term, trunc, info = env.step(v / env.core.pseudo_scale)
        assert not term
    assert info["u"][3] == pytest.approx(info["u_command"][3], abs=1e-12)  # held where it stuck
    psi_err = abs(obs[1])
    assert psi_err < np.radians(2.0)


def test_render_rgb_array():
    env = PVTOLEnv(render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.array([0.5, 0.5]))
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert frame.std() > 0
    env.close()


@pytest.mark.parametrize("kwargs, name", [({"action_mode": "raw"}, "action_mode"),
                                          ({"scenario": "loop"}, "scenario"),
                                          ({"fault": {"actuator": 9, "kind": "stuck"}}, "fault"),
                                          ({"randomise_actuators": 1.5}, "randomise"),
                                          ({"error_scale": [0.1, 0.2, 0.3]}, "error_scale"),
                                          ({"error_scale": 0.0}, "error_scale")])
def test_bad_options_raise(kwargs, name):
    with pytest.raises(ValueError, match=name):
        PVTOLEnv(**kwargs)


def test_random_steps_can_hold_channels_to_measure_cross_coupling():
    from tiltbench.vehicles.scenario import random_steps

    rng = np.random.default_rng(0)
    held = []
    for _ in range(200):
        sc = random_steps(rng, ("theta", "psi"), np.radians([20.0, 30.0]), 10.0,
                          hold_fraction=0.5)
        assert sc.commanded  # at least one channel is commanded
        for c, ts, vs in zip(sc.channels, sc.times, sc.values, strict=True):
            if c not in sc.commanded:
                assert ts == (0.0,) and vs == (0.0,)
        held.append(len(sc.commanded) == 1)
    assert 0.4 < np.mean(held) < 0.8  # P(one held) = 2·0.25 of 0.75 kept draws ≈ 0.67
    # hold_fraction 0 draws exactly what it always drew
    a = random_steps(np.random.default_rng(1), ("theta", "psi"), np.ones(2), 10.0)
    b = random_steps(np.random.default_rng(1), ("theta", "psi"), np.ones(2), 10.0,
                     hold_fraction=0.0)
    assert a == b and a.commanded == ("theta", "psi")
    env = PVTOLEnv(hold_fraction=0.9)
    env.reset(seed=2)
    _, _, _, _, info = env.step(np.zeros(2))
    assert env.core.scenarios[0].commanded != ("theta", "psi")
    assert info["reward_cross_coupling"] <= 0.0
    with pytest.raises(ValueError, match="hold_fraction"):
        PVTOLEnv(hold_fraction=1.0)


def test_vector_reset_seed_lists_must_name_every_instance():
    vec = PVTOLVectorEnv(num_envs=3)
    with pytest.raises(ValueError, match="seed"):
        vec.reset(seed=[1])
    with pytest.raises(ValueError, match="seed"):
        vec.reset(seed=[1, 2, 3, 4])
    obs, _ = vec.reset(seed=[4, 5, 6])
    np.testing.assert_array_equal(obs, vec.reset(seed=4)[0])


def test_error_scale_sets_what_an_error_costs():
    """Half the error scale: four times the quadratic tracking cost on the same flight."""
    costs = []
    for scale in (None, np.radians(5.0)):
        env = PVTOLEnv(action_mode="actuator", error_scale=scale)
        env.reset(seed=2)
        _, _, _, _, info = env.step(np.zeros(env.action_space.shape, np.float32))
        for _ in range(20):
            _, _, _, _, info = env.step(np.zeros(env.action_space.shape, np.float32))
        costs.append(info["reward_tracking"])
    assert costs[0] < 0
    assert costs[1] == pytest.approx(4.0 * costs[0], rel=1e-9)
