"""Tiltrotor-v0's transition episode: outer-loop references, ramps, the longer observation."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from conftest import assert_vector_equals_singles

from tiltbench.envs.core import TiltbenchEnv, TiltbenchVectorEnv
from tiltbench.eval import metrics
from tiltbench.eval.policies import classical_policy, rollout
from tiltbench.eval.runs import RunSpec, fly
from tiltbench.training.sb3 import eval_scenarios
from tiltbench.vehicles.scenario import Scenario
from tiltbench.vehicles.tiltrotor_profile import bench_transition, transition

ENV = "tiltbench/Tiltrotor-v0"


def test_transition_episode_observes_the_outer_channels():
    env = gym.make(ENV, scenario="transition")
    core = env.unwrapped.core
    obs, _ = env.reset(seed=1)
    assert obs.shape == (20,) == env.observation_space.shape
    assert core.max_steps == round(50.0 / core.dt)
    sc = transition()
    for _ in range(60):
        obs, _, term, trunc, info = env.step(np.zeros(3, np.float32))
        assert not (term or trunc)
    t = info["time"]
    ref = sc.reference(t)
    np.testing.assert_allclose(core.references()[0], ref[:3], atol=1e-12)
    np.testing.assert_allclose(core.outer_references()[0], ref[3:], atol=1e-12)
    x = core.x[0]
    np.testing.assert_allclose(obs[15:], np.array([ref[3] - x[2], ref[4] - x[3], ref[3], ref[4],
                                                   x[12]], np.float32), rtol=1e-6, atol=1e-6)
    assert obs[:15].shape == gym.make(ENV).observation_space.shape  # the plain layout first


def test_linear_references_ramp_as_the_scenario():
    sc = Scenario("ramp", ("phi", "theta", "psi"), ((0.0,), (0.0, 0.1, 0.3), (0.0,)),
                  ((0.0,), (0.0, 0.2, -0.1), (0.0,)), 0.5, commanded=("theta",),
                  interpolation="linear")
    env = gym.make(ENV, scenario=sc)
    core = env.unwrapped.core
    env.reset(seed=0)
    seen = []
    for _ in range(80):
        seen.append((core.steps[0] * core.dt, core.references()[0, 1]))
        env.step(np.zeros(3, np.float32))
    t, r = np.array(seen).T
    np.testing.assert_allclose(r, sc.reference(t)[:, 1], atol=1e-12)
    assert r[10] == pytest.approx(0.1) and r[30] == pytest.approx(0.125)  # on both ramps
    assert r[-1] == -0.1  # the last value held


def test_vector_transition_equals_singles():
    n, kw = 2, {"scenario": "transition", "max_episode_steps": 30, "action_repeat": 2,
                "observation_noise": (0.001, 0.01)}
    vec = TiltbenchVectorEnv("tiltrotor", num_envs=n, **kw)
    singles = [TiltbenchEnv("tiltrotor", **kw) for _ in range(n)]
    obs_v, _ = vec.reset(seed=5)
    np.testing.assert_array_equal(obs_v, np.array([e.reset(seed=5 + i)[0]
                                                   for i, e in enumerate(singles)]))
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, (40, n, 3))
    assert_vector_equals_singles(vec, singles, actions)


def test_transition_refusals_name_the_argument():
    with pytest.raises(ValueError, match="scenario.*pseudo"):
        gym.make(ENV, scenario="transition", action_mode="actuator")
    wrong = Scenario("wrong", ("theta", "z"), ((0.0,), (0.0,)), ((0.0,), (0.0,)), 1.0)
    with pytest.raises(ValueError, match="scenario: channels"):
        gym.make(ENV, scenario=wrong).reset(seed=0)


def test_classical_loop_through_the_env_flies_as_the_benchmark():
    """The attitude PID as a policy, the outer loop run by the env: the benchmark's flight."""
    env = gym.make(ENV, scenario=bench_transition("tiny"))
    log, _ = rollout(env, classical_policy(env), seed=0)
    bench = fly(RunSpec("tiltrotor", "nullspace", "transition", size="tiny"))
    assert not log.terminated and set(log.channels) == {"phi", "theta", "psi", "z", "vx"}
    track, ref = metrics.tracking_mse(log), metrics.tracking_mse(bench)
    assert set(track) == set(ref) == {"theta", "z", "vx"}
    for ch in track:  # the env's start is jittered by up to 1° per axis
        assert track[ch] == pytest.approx(ref[ch], rel=0.05), ch
    assert np.max(log.x[:, 12]) > np.radians(20)  # the outer loop turned the rotors (28°)
    assert max(metrics.cross_coupling_mse(log).values()) < 0.1


def test_final_evaluation_keeps_the_training_observation():
    assert eval_scenarios(ENV) == ["random_steps"]
    assert eval_scenarios(ENV, {"scenario": "transition"}) == ["transition"]
    assert "manoeuvre" in eval_scenarios("tiltbench/QuadPlane-v0")
