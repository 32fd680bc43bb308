"""tiltbench/Tiltrotor-v0: contracts, vector twin, attitude tracking via seed 002's allocators."""

from __future__ import annotations

import warnings
from functools import partial

import gymnasium as gym
import numpy as np
import pytest
from conftest import assert_vector_equals_singles
from gymnasium.utils.env_checker import check_env

from tiltbench.envs.core import TiltbenchEnv, TiltbenchVectorEnv

TiltrotorEnv = partial(TiltbenchEnv, "tiltrotor")
TiltrotorVectorEnv = partial(TiltbenchVectorEnv, "tiltrotor")

MODES = ["pseudo", "actuator"]


@pytest.mark.parametrize("mode", MODES)
def test_check_env_gymnasium_and_sb3(mode):
    sb3_check = pytest.importorskip("stable_baselines3.common.env_checker").check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make("tiltbench/Tiltrotor-v0", action_mode=mode).unwrapped,
                  skip_render_check=True)
        sb3_check(TiltrotorEnv(action_mode=mode, phase="level"), warn=True)


def test_vector_env_equals_n_singles():
    n = 3
    kwargs = {"action_mode": "pseudo", "phase": "transition_2", "max_episode_steps": 50,
              "observation_noise": (0.001, 0.01)}
    vec = TiltrotorVectorEnv(num_envs=n, **kwargs)
    singles = [TiltrotorEnv(**kwargs) for _ in range(n)]
    obs_v, _ = vec.reset(seed=2)
    np.testing.assert_array_equal(obs_v, np.array([e.reset(seed=2 + i)[0]
                                                   for i, e in enumerate(singles)]))
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, (120, n, 3))
    assert_vector_equals_singles(vec, singles, actions)


def _attitude_pd(env: TiltrotorEnv) -> np.ndarray:
    """A rate-damped attitude PD on the body moments, as the 'policy'."""
    x = env.core.x[0]
    p = env.core.vehicle.params
    err = env.core.references()[0] - x[6:9]
    moment = np.array([p.J_x, p.J_y, p.J_z]) * (16.0 * err - 8.0 * x[9:12])
    return np.clip(moment / env.core.pseudo_scale, -1.0, 1.0)


@pytest.mark.parametrize("phase, allocator", [("vtol", "nullspace"), ("level", "nullspace"),
                                              ("vtol", "edms"), ("level", "edms")])
def test_attitude_tracking_at_a_phase(phase, allocator):
    env = TiltrotorEnv(phase=phase, allocator=allocator)
    env.reset(seed=1)
    errors = []
    while True:
        obs, r, term, trunc, info = env.step(_attitude_pd(env))
        errors.append(np.abs(obs[:3]))
        if term or trunc:
            break
    assert trunc and not term
    errors = np.array(errors)
    # random steps of up to 10-20°: settled within a few degrees most of the time
    assert np.median(errors.max(axis=1)) < np.radians(3.0)
    if phase == "vtol":  # the collective loop holds the altitude in hover
        assert abs(env.core.x[0, 2] - env.core.x_trim[2]) < 1.0
    else:  # at 90° tilt T_m holds airspeed; pitch steps move the flight path (and altitude)
        assert np.linalg.norm(env.core.x[0, 3:6]) == pytest.approx(33.0, abs=3.0)


def test_phase_and_collective_loop():
    env = TiltrotorEnv(phase="level")
    env.reset(seed=0)
    assert env.core.x_trim[12] == pytest.approx(np.pi / 2)
    for _ in range(500):
        env.step(np.zeros(3))
    speed = np.linalg.norm(env.core.x[0, 3:6])
    assert speed == pytest.approx(33.0, abs=0.5)  # airspeed held by T_m at 90° tilt
    with pytest.raises(ValueError, match="phase"):
        TiltrotorEnv(phase="cruise")


def test_render_rgb_array():
    env = TiltrotorEnv(render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.zeros(3))
    frame = env.render()
    assert frame.ndim == 3 and frame.dtype == np.uint8 and frame.std() > 0
    env.close()
