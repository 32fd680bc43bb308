"""The residual action mode: the classical loop flies, the agent adds a bounded correction."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from tiltbench.allocators import make_allocator
from tiltbench.control.closed_loop import run_closed_loop
from tiltbench.control.registry import classical_controller
from tiltbench.envs import env_ids
from tiltbench.eval.policies import classical_policy, rollout
from tiltbench.vehicles import get_profile, make_vehicle

IDS = sorted(env_ids())


def _zero(obs, env):
    return np.zeros(env.action_space.shape, dtype=np.float32)


@pytest.mark.parametrize("space", ["pseudo", "actuator"])
@pytest.mark.parametrize("env_id", IDS)
def test_zero_correction_flies_the_classical_loop_bit_for_bit(env_id, space):
    kw = {"max_episode_steps": 120}
    res = gym.make(env_id, action_mode="residual", residual_space=space, **kw)
    base = gym.make(env_id, action_mode=space, **kw)
    log_r, ret_r = rollout(res, _zero, seed=3)
    # the baseline in pseudo space: the controller's demand as it asked for it (a pseudo-mode
    # policy's action is clipped to ±1, the residual mode's classical demand is not)
    policy = classical_policy(base) if space == "actuator" else _unclipped(base)
    log_c, ret_c = rollout(base, policy, seed=3)
    np.testing.assert_array_equal(log_r.x, log_c.x)
    np.testing.assert_array_equal(log_r.u_command, log_c.u_command)
    if space == "actuator":  # (the unclipped baseline's log records its zero action)
        np.testing.assert_array_equal(log_r.v_demand, log_c.v_demand)
    assert ret_r == ret_c


def _unclipped(env):
    """A pseudo-mode env's classical loop with its demand not clipped to the action range."""
    from tiltbench.envs.residual import ClassicalLoop

    core = env.unwrapped.core
    loop = ClassicalLoop(core)
    step = core.step

    def unclipped_step(action, active=None):  # the env clips the policy's action to ±1
        return step(loop.demand(core, 0, core.references()[0])[None, :].astype(float), active)

    core.step = unclipped_step
    reset = core.reset_instance

    def reset_both(i, start="jittered"):
        reset(i, start)
        loop.reset(i)

    core.reset_instance = reset_both
    return _zero


def test_a_large_manoeuvre_flies_the_benchmarks_classical_loop():
    """30° steps ask PID for more than pseudo_scale: the residual mode flies that demand."""
    from tiltbench.eval.runs import RunSpec, fly

    sc = get_profile("pvtol").flight.heldout["large_pitch_steps"]("full")
    env = gym.make("tiltbench/PVTOL-v0", scenario=sc, action_mode="residual", allocator="svd")
    log_env, _ = rollout(env, _zero, seed=0, start="trim")
    log_bench = fly(RunSpec("pvtol", "svd", "large_pitch_steps"))
    assert not log_env.terminated and len(log_env.t) == len(log_bench.t)
    np.testing.assert_allclose(log_env.x, log_bench.x, atol=2e-5)
    clipped = gym.make("tiltbench/PVTOL-v0", scenario=sc, action_mode="pseudo", allocator="svd")
    log_clip, _ = rollout(clipped, classical_policy(clipped), seed=0)
    assert np.max(np.abs(log_clip.x[:, 0] - log_bench.x[:, 0])) > np.radians(1.0)


def test_zero_correction_equals_the_closed_loop_on_a_named_scenario():
    """Through the env (float32 actions) the residual loop is the package's closed loop."""
    veh = make_vehicle("pvtol")
    sc = get_profile(veh).flight.scenarios["pitch_steps"]("tiny")
    env = gym.make("tiltbench/PVTOL-v0", scenario=sc, action_mode="residual",
                   residual_space="actuator", allocator="wls")
    log_env, _ = rollout(env, _zero, seed=0, start="trim")
    log_cl = run_closed_loop(veh, classical_controller(veh), make_allocator("wls", veh), sc)
    np.testing.assert_allclose(log_env.x, log_cl.x, atol=2e-5)


def test_observation_ends_with_the_classical_action_and_the_space_says_so():
    env = gym.make("tiltbench/QuadPlane-v0", action_mode="residual")
    plain = gym.make("tiltbench/QuadPlane-v0", action_mode="pseudo")
    obs, _ = env.reset(seed=0)
    n = env.action_space.shape[0]
    assert env.observation_space.shape[0] == plain.observation_space.shape[0] + n
    assert env.observation_space.contains(obs)
    classical = env.unwrapped.core.residual.base[0]
    np.testing.assert_array_equal(obs[-n:], classical)
    assert np.any(classical != 0)


def test_the_correction_is_bounded_by_the_scale():
    scale = 0.05
    env = gym.make("tiltbench/PVTOL-v0", action_mode="residual", residual_space="actuator",
                   residual_scale=scale, actuator_dynamics=False)
    core = env.unwrapped.core
    env.reset(seed=1)
    base = core.residual.classical(core).copy()
    env.step(np.ones(env.action_space.shape, dtype=np.float32))
    applied = core.residual.last[0]
    np.testing.assert_allclose(applied, np.clip(base[0] + scale, -1, 1))
    # in actuator units: at most scale · half-travel from the classical command
    cmd = core.actuator_command(applied)
    assert np.all(np.abs(cmd - core.actuator_command(base[0])) <= scale * core.half + 1e-12)


def test_the_vector_env_equals_single_residual_envs():
    from conftest import assert_vector_equals_singles

    kw = {"action_mode": "residual", "episode_seconds": 0.15}  # episodes end: autoresets
    vec = gym.make_vec("tiltbench/PVTOL-v0", num_envs=3, vectorization_mode="vector_entry_point",
                       **kw)
    singles = [gym.make("tiltbench/PVTOL-v0", **kw) for _ in range(3)]
    vec.reset(seed=[5, 6, 7])
    for i, env in enumerate(singles):
        env.reset(seed=5 + i)
    rng = np.random.default_rng(0)
    actions = [rng.uniform(-1, 1, (3, 2)).astype(np.float32)
               for _ in range(70)]
    assert_vector_equals_singles(vec, singles, actions)


@pytest.mark.parametrize(("kw", "match"), [
    ({"residual_space": "wing"}, "residual_space"),
    ({"residual_scale": 0.0}, "residual_scale"),
    ({"residual_scale": 1.5}, "residual_scale"),
    ({"residual_scale": [0.1, 0.2, 0.3]}, "residual_scale"),
    ({"residual_channels": "held"}, "residual_channels"),
    ({"residual_channels": "commanded", "residual_space": "actuator"}, "residual_channels")])
def test_bad_residual_options_are_named(kw, match):
    with pytest.raises(ValueError, match=match):
        gym.make("tiltbench/PVTOL-v0", action_mode="residual", **kw)


def test_the_classical_baseline_of_a_residual_env_is_the_zero_correction():
    env = gym.make("tiltbench/PVTOL-v0", action_mode="residual")
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(classical_policy(env)(obs, env), np.zeros(2, np.float32))


def test_with_action_repeat_the_classical_loop_still_runs_every_period():
    """The correction is held over the repeat; the classical loop underneath is not."""
    kw = {"scenario": "pitch_steps", "actuator_dynamics": True}
    res = gym.make("tiltbench/PVTOL-v0", action_mode="residual", action_repeat=5, **kw)
    base = gym.make("tiltbench/PVTOL-v0", action_mode="pseudo", **kw)
    res.reset(seed=2)
    base.reset(seed=2)
    policy = classical_policy(base)
    obs = None
    for _ in range(40):
        res.step(np.zeros(2, np.float32))
        for _ in range(5):
            obs = base.step(policy(obs, base))[0]
        np.testing.assert_array_equal(res.unwrapped.core.x, base.unwrapped.core.x)


def _fly(env, action, steps=60):
    env.reset(seed=4)
    for _ in range(steps):
        env.step(np.asarray(action, np.float32))
    return env.unwrapped.core.x.copy()


def test_commanded_channels_leave_the_held_ones_to_the_classical_loop():
    """With residual_channels="commanded" a correction of a held channel's entry does nothing."""
    kw = {"action_mode": "residual", "scenario": "pitch_steps", "residual_scale": 0.5}
    gated = gym.make("tiltbench/PVTOL-v0", residual_channels="commanded", **kw)
    free = gym.make("tiltbench/PVTOL-v0", **kw)
    gated.reset(seed=4)
    assert gated.unwrapped.core.commanded_channels.tolist() == [[True, False]]  # yaw held
    zero = _fly(gated, [0.0, 0.0])
    np.testing.assert_array_equal(_fly(gated, [0.0, 1.0]), zero)  # yaw's entry: gated off
    assert not np.array_equal(_fly(free, [0.0, 1.0]), zero)  # without the gate it acts
    pitched = _fly(gated, [1.0, 0.0])
    np.testing.assert_array_equal(pitched, _fly(free, [1.0, 0.0]))  # pitch's entry: as before
    assert not np.array_equal(pitched, zero)


def test_channel_pseudo_is_checked_against_the_channels():
    from dataclasses import replace

    env = get_profile("pvtol").env
    for bad in [(0,), (0, 0), (0, 2)]:
        with pytest.raises(ValueError, match="channel_pseudo"):
            replace(env, channel_pseudo=bad)


@pytest.mark.parametrize("seed", [0, 2])
def test_the_benchmark_flies_a_zero_residual_policy_as_its_classical_loop(seed):
    """The bench's policy path starts at the trim and draws the run's aircraft as ``fly`` does.

    A shipped residual agent whose action is replaced by zero is the classical loop it
    corrects: its metrics equal ``fly``'s on the model (seed 0) and on a drawn plant with
    sensor noise and randomised actuators (seed 2). From the training's jittered start, or
    with the noise stream shifted by one draw, the held yaw differs by an order of magnitude.
    """
    from tiltbench.eval.runs import RunSpec, execute_run

    spec = RunSpec("quadrotor", "wls", "opposite_steps", seed=seed)

    def zero(policy):
        return lambda obs, env: np.zeros(env.action_space.shape, dtype=np.float32)

    flown = execute_run(spec, policy="quadrotor-residual-sac", perturb=zero)
    assert flown["error"] is None
    flown, classical = flown["metrics"], execute_run(spec)["metrics"]
    for metric in ("tracking_mse", "cross_coupling_mse"):
        assert flown[metric].keys() == classical[metric].keys()
        for ch, value in classical[metric].items():
            assert flown[metric][ch] == pytest.approx(value, rel=1e-6, abs=1e-9), (metric, ch)


def test_reset_options_are_checked_and_trim_starts_at_the_trim():
    env = gym.make("tiltbench/Quadrotor-v0")
    core = env.unwrapped.core
    env.reset(seed=1, options={"start": "trim"})
    np.testing.assert_array_equal(core.x[0], core.x_trim)
    env.reset(seed=1)
    assert not np.array_equal(core.x[0], core.x_trim)
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"begin": "trim"})
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"start": "level"})
    vec = gym.make_vec("tiltbench/Quadrotor-v0", num_envs=2,
                       vectorization_mode="vector_entry_point")
    vec.reset(seed=0, options={"start": "trim"})
    np.testing.assert_array_equal(vec.unwrapped.core.x, np.tile(core.x_trim, (2, 1)))
