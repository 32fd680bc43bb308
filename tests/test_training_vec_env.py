"""The batched SB3 VecEnv steps exactly as SB3's DummyVecEnv over single environments."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from tiltbench.envs import env_ids
from tiltbench.training import BatchedVecEnv, make_vec_env


def _compare(env_id, n, steps, seed, **kw):
    ours = make_vec_env(env_id, n, seed=seed, monitor=False, **kw)
    ref = sb3_make_vec_env(env_id, n_envs=n, seed=seed, env_kwargs=kw, vec_env_cls=DummyVecEnv)
    np.testing.assert_array_equal(ours.reset(), ref.reset())
    rng = np.random.default_rng(seed)
    done_total = 0
    for k in range(steps):
        act = rng.uniform(-1.3, 1.3, (n, ours.action_space.shape[0])).astype(np.float32)
        o1, r1, d1, i1 = ours.step(act)
        o2, r2, d2, i2 = ref.step(act)
        np.testing.assert_array_equal(o1, o2, err_msg=f"step {k}")
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        assert r1.dtype == r2.dtype == np.float32
        for a, b in zip(i1, i2, strict=True):
            assert a["TimeLimit.truncated"] == b["TimeLimit.truncated"]
            assert ("terminal_observation" in a) == ("terminal_observation" in b)
            if "terminal_observation" in b:
                np.testing.assert_array_equal(a["terminal_observation"], b["terminal_observation"])
            for key in ("reward_tracking", "reward_cross_coupling", "allocator_status"):
                assert a[key] == b[key]
        done_total += int(d1.sum())
    return done_total


@pytest.mark.parametrize("mode", ["actuator", "pseudo"])
def test_equals_dummy_vec_env_step_for_step_with_resets(mode):
    # short episodes and over-range actions: truncations, terminations and autoresets happen
    dones = _compare("tiltbench/PVTOL-v0", 4, 260, 3, action_mode=mode, episode_seconds=0.4)
    assert dones >= 8


@pytest.mark.parametrize("env_id", sorted(set(env_ids()) - {"tiltbench/PVTOL-v0"}))
def test_equals_dummy_vec_env_on_every_env(env_id):
    dt = make_vec_env(env_id, 1).get_attr("dt")[0]
    assert _compare(env_id, 3, 60, 11, action_mode="actuator", episode_seconds=25 * dt) >= 6


def test_seeding_reproduces_and_unseeded_resets_continue():
    a = make_vec_env("tiltbench/QuadPlane-v0", 3, seed=5, action_mode="actuator")
    b = make_vec_env("tiltbench/QuadPlane-v0", 3, seed=5, action_mode="actuator")
    first = a.reset()
    np.testing.assert_array_equal(first, b.reset())
    second = a.reset()  # no new seeds: the generators continue, a new draw
    assert not np.array_equal(second, first)
    np.testing.assert_array_equal(second, b.reset())
    a.seed(9)
    b.seed(9)
    np.testing.assert_array_equal(a.reset(), b.reset())


def test_sb3_attribute_and_method_access_and_vecnormalize():
    venv = BatchedVecEnv("tiltbench/PVTOL-v0", 4, seed=0, render_mode="rgb_array")
    assert venv.get_attr("render_mode") == ["rgb_array"] * 4
    assert venv.get_attr("action_mode", indices=[1]) == ["pseudo"]
    assert venv.env_is_wrapped(DummyVecEnv) == [False] * 4
    venv.reset()
    frames = venv.env_method("render", indices=[0, 2])
    assert len(frames) == 2 and frames[0].ndim == 3
    norm = VecNormalize(venv)
    obs = norm.reset()
    obs, rew, done, info = norm.step(np.zeros((4, 2), dtype=np.float32))
    assert obs.shape == (4, venv.observation_space.shape[0]) and rew.shape == (4,)
    with pytest.raises(ValueError, match="indices"):
        venv.set_attr("dt", 0.01, indices=[0])
    venv.close()


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="n_envs"):
        BatchedVecEnv("tiltbench/PVTOL-v0", 0)
    with pytest.raises(ValueError, match="env_id"):
        make_vec_env("tiltbench/Blimp-v0", 2)
    with pytest.raises(ValueError, match="vec_env"):
        make_vec_env("tiltbench/PVTOL-v0", 2, vec_env="threads")
