"""``action_repeat``: one agent step is k control periods with the action held."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import tiltbench  # noqa: F401
from tiltbench.envs import rewards


def _held(env_id: str, k: int, actions: np.ndarray, **kw):
    """Step a repeat-1 env k periods per action; sums as the repeat-k env should."""
    env = gym.make(env_id, **kw)
    obs, _ = env.reset(seed=3)
    out = []
    for a in actions:
        total, info = 0.0, {}
        terms: dict[str, float] = {}
        for _ in range(k):
            obs, r, term, trunc, info = env.step(a)
            total += r
            for key, v in info.items():
                if key.startswith("reward_"):
                    terms[key] = terms.get(key, 0.0) + v
            if term or trunc:
                break
        out.append((obs, total, term, trunc, terms, info["time"]))
        if term or trunc:
            break
    return out


@pytest.mark.parametrize("env_id, mode", [("tiltbench/PVTOL-v0", "actuator"),
                                          ("tiltbench/QuadPlane-v0", "pseudo")])
def test_repeat_equals_held_actions(env_id: str, mode: str) -> None:
    kw = dict(action_mode=mode, episode_seconds=0.2)
    if mode == "pseudo":
        kw["allocator"] = "wls"
    k = 7  # the episode's periods are not a multiple of 7: it is truncated inside a step
    probe = gym.make(env_id, **kw)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.3, 0.3, (200, probe.action_space.shape[0])).astype(np.float32)
    want = _held(env_id, k, actions, **kw)
    env = gym.make(env_id, action_repeat=k, **kw)
    obs, _ = env.reset(seed=3)
    n = 0
    for a, (w_obs, w_r, w_term, w_trunc, w_terms, w_time) in zip(actions, want, strict=False):
        obs, r, term, trunc, info = env.step(a)
        n += 1
        np.testing.assert_array_equal(obs, w_obs)
        assert r == pytest.approx(w_r, rel=1e-12, abs=1e-12)
        assert (term, trunc) == (w_term, w_trunc)
        assert info["time"] == pytest.approx(w_time)
        for key, v in w_terms.items():
            assert info[key] == pytest.approx(v, rel=1e-12, abs=1e-12)
        if term or trunc:
            break
    assert n == len(want) and trunc  # it ran to the truncation


def test_repeat_stops_counting_at_termination() -> None:
    """A crash inside a repeated step: observation and penalty of the period it crashed in."""
    kw = dict(action_mode="actuator", episode_seconds=2.0)
    a = np.array([1, -1, 0, 0], dtype=np.float32)  # one rotor full, one off: it tips over
    want = _held("tiltbench/PVTOL-v0", 25, [a] * 200, **kw)
    assert want[-1][2], "the unbalanced action must leave the envelope"
    assert len(want) == 2  # terminated in the second agent step (period 45 of 50)
    env = gym.make("tiltbench/PVTOL-v0", action_repeat=25, **kw)
    env.reset(seed=3)
    for _ in want:
        obs, r, term, trunc, info = env.step(a)
    np.testing.assert_array_equal(obs, want[-1][0])
    assert term and r == pytest.approx(want[-1][1])
    assert info["reward_termination"] < 0


def test_repeat_vector_env_matches_single() -> None:
    kw = dict(action_mode="actuator", episode_seconds=0.3, action_repeat=4)
    vec = gym.make_vec("tiltbench/PVTOL-v0", num_envs=3, vectorization_mode="vector_entry_point",
                       **kw)
    singles = [gym.make("tiltbench/PVTOL-v0", **kw) for _ in range(3)]
    obs, _ = vec.reset(seed=[1, 2, 3])
    for s, e in zip((1, 2, 3), singles, strict=True):
        e.reset(seed=s)
    rng = np.random.default_rng(1)
    for _ in range(30):
        a = rng.uniform(-1, 1, (3, 4)).astype(np.float32)
        obs, r, term, trunc, _ = vec.step(a)
        for i, e in enumerate(singles):
            o, ri, ti, tu, _ = e.step(a[i])
            np.testing.assert_array_equal(obs[i], o)
            assert r[i] == pytest.approx(ri)
            if ti or tu:
                e.reset()
        # vector env autoresets on the next step, the singles at once: compare until the first end
        if (term | trunc).any():
            break


@pytest.mark.parametrize("bad", [0, -1, 1.5, "2", True])
def test_repeat_validated(bad) -> None:
    with pytest.raises(ValueError, match="action_repeat"):
        gym.make("tiltbench/PVTOL-v0", action_repeat=bad)


def test_termination_weight_covers_hover_cost() -> None:
    assert rewards.termination_weight([2.0, 2.0], [1.0, 1.0]) == 8.0
    assert rewards.termination_weight([0.5], [1.0]) == 4.0  # the declared floor
    env = gym.make("tiltbench/QuadPlane-v0", action_mode="actuator")
    assert env.unwrapped.core.weights["termination"] == pytest.approx(29.0)
    env = gym.make("tiltbench/QuadPlane-v0", action_mode="actuator", termination_penalty=4.0)
    assert env.unwrapped.core.weights["termination"] == 4.0


def test_alive_bonus_counts_the_periods_in_the_envelope():
    env = gym.make("tiltbench/PVTOL-v0", action_mode="actuator", episode_seconds=2.0,
                   action_repeat=25, reward_weights={"alive": 3.0, "termination": 0.0})
    env.reset(seed=3)
    a = np.array([1, -1, 0, 0], dtype=np.float32)  # tips over in period 45 (see above)
    _, _, term, _, info = env.step(a)
    assert not term and info["reward_alive"] == pytest.approx(3.0 * 25)
    _, _, term, _, info = env.step(a)
    assert term and info["reward_alive"] == pytest.approx(3.0 * 19)  # periods 26..44 alive
    assert info["reward_termination"] == 0.0
    plain = gym.make("tiltbench/PVTOL-v0", action_mode="actuator")
    plain.reset(seed=0)
    assert plain.step(a)[4]["reward_alive"] == 0.0  # off by default


def test_tracking_log_term_is_log1p_of_the_tracking_cost():
    kw = dict(action_mode="actuator", episode_seconds=2.0)
    lin = gym.make("tiltbench/QuadPlane-v0", **kw)
    log = gym.make("tiltbench/QuadPlane-v0", **kw,
                   reward_weights={"tracking": 0.0, "tracking_log": 2.0,
                                   "tracking_distance": 0.5})
    rep = gym.make("tiltbench/QuadPlane-v0", **kw, action_repeat=5,
                   reward_weights={"tracking": 0.0, "tracking_log": 2.0})
    for env in (lin, log, rep):
        env.reset(seed=4)
    a = np.zeros(lin.action_space.shape, dtype=np.float32)
    a[0] = 0.3  # drifts away from the reference
    costs = []
    for _ in range(100):
        _, _, _, _, i1 = lin.step(a)
        _, _, _, _, i2 = log.step(a)
        costs.append(-i1["reward_tracking"])
        assert i2["reward_tracking"] == 0.0 and i1["reward_tracking_log"] == 0.0
        assert i2["reward_tracking_log"] == pytest.approx(-2.0 * np.log1p(costs[-1]))
        core = lin.unwrapped.core
        err = (core.references()[0] - core.x[0, list(core.spec.state_index)]) / core.error_scale
        assert i2["reward_tracking_distance"] == pytest.approx(
            -0.5 * np.sum(np.log1p(np.abs(err[core._mask[0]]))))
        assert core._mask[0].sum() >= 1
    assert max(costs) > 5  # where log1p(c) is far below c
    for k in range(20):  # a repeated action sums the periods' log costs
        _, _, _, _, i3 = rep.step(a)
        assert i3["reward_tracking_log"] == pytest.approx(
            -2.0 * np.log1p(costs[5 * k:5 * k + 5]).sum())


def test_cross_coupling_log_term_is_log1p_of_the_cross_coupling_cost():
    kw = dict(action_mode="pseudo", episode_seconds=2.0, hold_fraction=0.9)
    lin = gym.make("tiltbench/PVTOL-v0", **kw)
    log = gym.make("tiltbench/PVTOL-v0", **kw, reward_weights={
        "cross_coupling": 0.0, "cross_coupling_log": 3.0, "cross_coupling_distance": 2.0})
    lin.reset(seed=2)
    log.reset(seed=2)
    a = np.ones(lin.action_space.shape, dtype=np.float32)  # turns the held axis too
    seen = []
    for _ in range(400):
        _, _, _, _, i1 = lin.step(a)
        _, _, _, _, i2 = log.step(a)
        seen.append(-i1["reward_cross_coupling"])
        assert i2["reward_cross_coupling_log"] == pytest.approx(-3.0 * np.log1p(seen[-1]))
        core = lin.unwrapped.core
        err = (core.references()[0] - core.x[0, list(core.spec.state_index)]) / core.error_scale
        held = ~core._mask[0]
        assert i2["reward_cross_coupling_distance"] == pytest.approx(
            -2.0 * np.sum(np.log1p(np.abs(err[held]))))
    assert max(seen) > 1.0  # the held axis moved


def test_actuator_actions_about_the_trim():
    env = gym.make("tiltbench/QuadPlane-v0", action_mode="actuator", actuator_about_trim=True)
    core = env.unwrapped.core
    env.reset(seed=0)
    zero = np.zeros(core.vehicle.n_u, dtype=np.float32)
    np.testing.assert_allclose(core.actuator_command(zero), core.u_trim)
    full = core.actuator_command(np.ones_like(zero))
    assert np.all(full <= core.vehicle.upper) and np.any(full == core.vehicle.upper)  # clipped
    u = core.u_trim + 0.1 * core.half
    np.testing.assert_allclose(core.actuator_command(core.actuator_action(u)), u, rtol=1e-6)
    _, _, _, _, info = env.step(zero)
    np.testing.assert_allclose(info["u_command"], core.u_trim)
    plain = gym.make("tiltbench/QuadPlane-v0", action_mode="actuator").unwrapped.core
    np.testing.assert_allclose(plain.actuator_command(zero), plain.mid)  # the default
    with pytest.raises(ValueError, match="actuator_about_trim"):
        gym.make("tiltbench/QuadPlane-v0", action_mode="actuator", actuator_about_trim="yes")


def test_random_limits_option_widens_the_steps():
    base = gym.make("tiltbench/QuadPlane-v0", action_mode="actuator").unwrapped.core
    wide = gym.make("tiltbench/QuadPlane-v0", action_mode="actuator",
                    random_limits=[2, 2, 2, 0.6, 0.6, 0.6]).unwrapped.core
    np.testing.assert_allclose(base.random_limits, base.spec.random_limits)
    peak = np.zeros(6)
    for seed in range(30):
        wide.rngs[0] = np.random.default_rng(seed)
        wide.reset_instance(0)
        sc = wide.scenarios[0]
        peak = np.maximum(peak, [max(abs(v) for v in vs) for vs in sc.values])
    assert np.all(peak <= [2, 2, 2, 0.6, 0.6, 0.6])
    assert np.all(peak[3:] > base.spec.random_limits[3:])  # past the profile's 20°, 20°, 30°
    for bad in ([1.0, 2.0], float("nan"), -1.0, "wide"):
        with pytest.raises(ValueError, match="random_limits"):
            gym.make("tiltbench/QuadPlane-v0", random_limits=bad)
