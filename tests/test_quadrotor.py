"""The plain X quadrotor: model, environment, allocators and benchmark preset."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from conftest import assert_vector_equals_singles
from gymnasium.utils.env_checker import check_env

from tiltbench.allocators import available_allocators, make_allocator
from tiltbench.eval import runs
from tiltbench.eval.bench import run_bench
from tiltbench.vehicles import make_vehicle


def test_hover_trim_carries_the_weight_with_four_equal_thrusts():
    veh = make_vehicle("quadrotor")
    x0, u0 = veh.trim()
    p = veh.params
    np.testing.assert_allclose(u0, p.mass * p.gravity / 4, rtol=1e-12)
    np.testing.assert_allclose(veh.pseudo_control(x0, u0), [p.mass * p.gravity, 0, 0, 0],
                               atol=1e-15)
    np.testing.assert_allclose(veh.dynamics(x0, u0), 0.0, atol=1e-12)


def test_moment_signs_are_r_cross_f():
    """Front rotors up: nose up (M_y > 0); right rotors up: roll left (M_x < 0); CCW: +M_z."""
    veh = make_vehicle("quadrotor")
    x0, _ = veh.trim()
    b = veh.effectiveness(x0, np.zeros(4))
    d = veh.params.arm / np.sqrt(2)
    k = veh.params.torque_ratio
    np.testing.assert_allclose(b, [[1, 1, 1, 1], [-d, -d, d, d], [d, -d, -d, d],
                                   [k, -k, k, -k]], rtol=1e-12)
    # one rotor up at hover, the angular acceleration follows the moment it makes
    u = veh.trim()[1].copy()
    u[0] += 0.01  # front-right
    wdot = veh.dynamics(x0, u)[9:12]
    assert wdot[0] < 0 and wdot[1] > 0 and wdot[2] > 0


def test_thrust_accelerates_up_in_ned():
    veh = make_vehicle("quadrotor")
    x0, u0 = veh.trim()
    assert veh.dynamics(x0, 1.1 * u0)[5] < 0  # more thrust: z̈ < 0 (climbing)
    x = x0.copy()
    x[6] = np.radians(10.0)  # roll right: the thrust pushes east
    assert veh.dynamics(x, u0)[4] > 0


@pytest.mark.parametrize("mode", ["pseudo", "actuator"])
def test_env_passes_both_checkers(mode):
    env = gym.make("tiltbench/Quadrotor-v0", action_mode=mode)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check = pytest.importorskip("stable_baselines3.common.env_checker").check_env
    sb3_check(env.unwrapped, warn=True)
    assert env.action_space.shape == (4,)
    assert env.observation_space.shape == (16,)


def test_zero_pseudo_action_is_hover():
    env = gym.make("tiltbench/Quadrotor-v0", action_mode="pseudo", scenario="altitude_step",
                   max_episode_steps=200)
    env.reset(seed=0)
    core = env.unwrapped.core
    core.flight.x[0] = core.x_trim  # no start jitter
    for _ in range(200):
        env.step(np.zeros(4))
    assert np.abs(core.x[0, :3]).max() < 1e-9


def test_vector_env_equals_single_envs():
    n = 3
    vec = gym.make_vec("tiltbench/Quadrotor-v0", num_envs=n,
                       vectorization_mode="vector_entry_point", action_mode="pseudo")
    singles = [gym.make("tiltbench/Quadrotor-v0", action_mode="pseudo").unwrapped
               for _ in range(n)]
    obs_v, _ = vec.reset(seed=5)
    np.testing.assert_array_equal(obs_v, np.array([e.reset(seed=5 + i)[0]
                                                   for i, e in enumerate(singles)]))
    actions = np.random.default_rng(1).uniform(-0.5, 0.5, (80, n, 4))
    assert_vector_equals_singles(vec, singles, actions)


def test_allocators_that_run_on_it_meet_the_demand():
    veh = make_vehicle("quadrotor")
    names = available_allocators(veh)
    assert {"mixer", "piu", "wls", "qp", "sqp", "svd"} <= set(names)
    assert "nullspace" not in names and "edms" not in names
    x0, u0 = veh.trim()
    demand = veh.pseudo_control(x0, u0) + np.array([0.02, 2e-4, -1e-4, 5e-5])
    for name in ("mixer", "piu", "wls", "qp", "sqp", "svd"):
        res = make_allocator(name, veh).allocate(demand, u0=u0, x=x0)
        scale = np.array([0.1, 1e-3, 1e-3, 1e-3])
        assert np.all(np.abs(res.residual) / scale < 1e-4), (name, res.residual)


@pytest.mark.parametrize("scenario", ["attitude_steps", "altitude_step"])
def test_classical_loop_tracks_and_holds_the_other_axes(scenario):
    log = runs.fly(runs.RunSpec("quadrotor", "wls", scenario, 0, "full"))
    m = runs.log_metrics(runs.RunSpec("quadrotor", "wls", scenario), log,
                         make_vehicle("quadrotor"))
    assert m["success"] and not m["terminated"]
    # the square, constant effectiveness allocates exactly: nothing couples into the axes
    # the scenario holds beyond the attitude-to-altitude effect of tilting the thrust
    assert max(m["cross_coupling_mse"].values()) < 0.01


def test_benchmark_preset_runs(tmp_path):
    doc = run_bench("quadrotor", size="tiny", out=tmp_path, progress=False, plots=True)
    assert {r["vehicle"] for r in doc["runs"]} == {"quadrotor"}
    assert all(r["metrics"]["success"] for r in doc["runs"]), [r["error"] for r in doc["runs"]]
    assert (tmp_path / "quadrotor_attitude_steps.png").exists()
    assert "coupling" in doc and "quadrotor" in doc["coupling"]


def test_the_env_ends_on_height_but_not_on_horizontal_drift():
    """An attitude loop drifts horizontally (25 m over the benchmark's attitude steps with the
    classical loop), and the observation has no horizontal position: only the height, the
    attitude and the rates end an episode."""
    env = gym.make("tiltbench/Quadrotor-v0", action_mode="pseudo").unwrapped
    zero = np.zeros(env.action_space.shape, np.float32)
    env.reset(seed=0)
    env.core.flight.x[0, 0] = env.core.flight.x[0, 1] = 15.0  # 15 m away in x and y
    assert not env.step(zero)[2]
    env.reset(seed=0)
    env.core.flight.x[0, 2] += 15.0  # 15 m of height lost
    assert env.step(zero)[2]
