"""The action-rate reward term: every change of the actuator commands costs."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest


@pytest.mark.parametrize("mode", ["actuator", "pseudo", "residual"])
def test_action_rate_term_is_the_mean_squared_command_change(mode):
    env = gym.make("tiltbench/PVTOL-v0", action_mode=mode,
                   reward_weights={"action_rate": 2.0})
    core = env.unwrapped.core
    env.reset(seed=0)
    prev = core.u_trim.copy()  # a new episode starts from the trim command
    rng = np.random.default_rng(0)
    for _ in range(20):
        _, r, term, trunc, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
        cmd = np.asarray(info["u_command"])
        expected = -2.0 * np.mean(((cmd - prev) / core.half) ** 2)
        assert info["reward_action_rate"] == pytest.approx(expected, rel=1e-12, abs=1e-15)
        prev = cmd
        if term or trunc:
            break


def test_action_rate_tells_bang_bang_from_steady_commands():
    def total(actions):
        env = gym.make("tiltbench/PVTOL-v0", action_mode="actuator",
                       reward_weights={"action_rate": 1.0})
        env.reset(seed=1)
        return sum(env.step(a)[4]["reward_action_rate"] for a in actions)

    steady = [np.full(4, 0.2, np.float32)] * 10
    bang = [np.full(4, (-1.0) ** k, np.float32) for k in range(10)]
    assert total(bang) < 50 * total(steady) < 0


def test_action_rate_is_off_by_default():
    env = gym.make("tiltbench/PVTOL-v0", action_mode="actuator")
    env.reset(seed=0)
    assert env.step(np.ones(4, np.float32))[4]["reward_action_rate"] == 0.0
