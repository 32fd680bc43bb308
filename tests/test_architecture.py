"""The architecture's promises: layers, profiles, one flight step, declared reward terms."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import tiltbench
from tiltbench.allocators import make_allocator
from tiltbench.control.closed_loop import run_closed_loop
from tiltbench.control.flight import Fault
from tiltbench.control.registry import classical_controller, classical_outer_loop
from tiltbench.envs import env_ids, rewards
from tiltbench.eval import runs
from tiltbench.eval.policies import classical_policy, rollout
from tiltbench.vehicles import available_vehicles, get_profile, make_vehicle

PACKAGE = Path(tiltbench.__file__).parent
VEHICLE_NAMES = re.compile(r"[\"'](pvtol|quadplane|tiltrotor|quadrotor)[\"']")


def test_layers_contract_is_kept():
    exe = shutil.which("lint-imports") or str(Path(sys.executable).with_name("lint-imports"))
    out = subprocess.run([exe], cwd=PACKAGE.parent, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "1 kept, 0 broken" in out.stdout


def test_no_import_cycles():
    import grimp

    graph = grimp.build_graph("tiltbench")
    cycles = []
    for mod in graph.modules:
        for dep in graph.find_modules_directly_imported_by(mod):
            if dep != mod and dep.startswith("tiltbench.") and \
                    graph.find_shortest_chain(importer=dep, imported=mod) is not None:
                cycles.append((mod, dep))
    # a package __init__ importing its own submodules (which import the package's siblings)
    # is not a cycle of behaviour; everything else is
    real = [(a, b) for a, b in cycles if not (b.startswith(a + ".") or a.startswith(b + "."))]
    assert real == []


def test_no_vehicle_name_outside_the_vehicles_package():
    """Vehicle knowledge lives in the profiles: no other module names a vehicle."""
    offenders = []
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE)
        if rel.parts[0] == "vehicles":
            continue
        for k, line in enumerate(path.read_text().splitlines(), start=1):
            code = line.split("#")[0]
            if VEHICLE_NAMES.search(code) and "LOCAL_MINIMA_VEHICLE =" not in code:
                offenders.append(f"{rel}:{k}: {line.strip()}")
    assert offenders == []


def test_every_vehicle_has_a_profile_and_an_env():
    assert available_vehicles() == ["pvtol", "quadplane", "quadrotor", "tiltrotor"]
    assert set(env_ids().values()) == set(available_vehicles())
    for name in available_vehicles():
        prof = get_profile(name)
        assert prof.name == name == make_vehicle(name).name
        assert prof.env.env_id in gym.registry


def test_unknown_vehicle_raises_instead_of_falling_through():
    for call in (lambda: get_profile("blimp"), lambda: make_vehicle("blimp"),
                 lambda: runs.RunSpec("blimp", "wls", "x")):
        with pytest.raises(ValueError, match="blimp"):
            call()

    class Blimp(type(make_vehicle("pvtol"))):
        name = "blimp"

    with pytest.raises(ValueError, match="no profile"):
        make_allocator("wls", Blimp())


def _assert_rate_bounded(vehicle, u_command, held=()):
    """Consecutive commands move at most ``rate_limit · dt`` (1e-9) where it is finite."""
    rate = vehicle.rate_limit * vehicle.control_dt
    finite = np.isfinite(rate)
    assert finite.any()
    steps = np.abs(np.diff(u_command, axis=0))[:, finite]
    assert np.all(steps <= rate[finite] + 1e-9), np.max(steps - rate[finite])
    return float(np.max(steps / rate[finite]))


@pytest.mark.parametrize("vehicle", ["pvtol", "quadplane", "tiltrotor"])
def test_closed_loops_respect_the_rate_limits(vehicle):
    """Every benchmark closed loop: the allocator sees dt, so the rate bounds hold in flight.

    Measured before the fix: the PVTOL pitch steps with svd moved the tilt commands at
    7.56 rad/s against the 5.2 rad/s limit.
    """
    veh = make_vehicle(vehicle)
    fp = get_profile(veh).flight
    for alloc in ("svd", "wls"):
        used = [_assert_rate_bounded(veh, runs.fly(runs.RunSpec(vehicle, alloc, scen, 0,
                                                                 "tiny")).u_command)
                for scen in fp.scenarios]
        # the limit is approached in some scenario, so the check is not vacuous (the calibrated
        # tiltrotor's transition uses 0.39 of its rate limits, the others more than half; the
        # quad-plane's landing barely tilts)
        assert max(used) > 0.3, used


@pytest.mark.parametrize("env_id", sorted(env_ids()))
def test_envs_respect_the_rate_limits(env_id):
    env = gym.make(env_id, action_mode="pseudo", allocator="wls")
    veh = env.unwrapped.core.vehicle
    if not np.isfinite(veh.rate_limit).any():
        pytest.skip(f"{veh.name}: no actuator has a rate limit")
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    cmds = []
    for _ in range(150):
        _, _, term, trunc, info = env.step(rng.uniform(-1, 1, env.action_space.shape))
        cmds.append(info["u_command"])
        if term or trunc:
            break
    _assert_rate_bounded(veh, np.array(cmds))


def test_policy_rollouts_fly_the_same_step_as_the_closed_loop():
    """The classical policy through the env equals the classical closed loop, sample by sample.

    Both go through :class:`~tiltbench.control.flight.Flight`; with the same scenario, start
    and allocator the logs match (up to the float32 action round trip of the env).
    """
    veh = make_vehicle("pvtol")
    sc = get_profile(veh).flight.scenarios["pitch_steps"]("tiny")
    env = gym.make("tiltbench/PVTOL-v0", scenario=sc, action_mode="actuator")
    log_env, _ = rollout(env, classical_policy(env, "wls"), seed=0, start="trim")
    log_cl = run_closed_loop(veh, classical_controller(veh), make_allocator("wls", veh), sc)
    assert log_env.x.shape == log_cl.x.shape
    np.testing.assert_allclose(log_env.x, log_cl.x, atol=2e-5)
    np.testing.assert_allclose(log_env.v_actual, log_cl.v_actual, atol=1e-4)
    assert not np.array_equal(log_env.v_actual, log_env.v_allocated)  # actuators lag


def test_reward_terms_follow_their_declaration():
    env = gym.make("tiltbench/PVTOL-v0")
    env.reset(seed=0)
    _, r, _, _, info = env.step(env.action_space.sample())
    names = [t.name for t in rewards.REWARD_TERMS]
    assert [k for k in info if k.startswith("reward_")] == [f"reward_{n}" for n in names]
    assert r == pytest.approx(sum(info[f"reward_{n}"] for n in names), abs=1e-12)


def test_kernel_signals_equal_the_declared_costs():
    """A term the step kernel computes has the value its declared cost gives."""
    env = gym.make("tiltbench/PVTOL-v0", action_mode="actuator", max_episode_steps=400)
    core = env.unwrapped.core
    env.reset(seed=3)
    rng = np.random.default_rng(3)
    seen_termination = False
    prev = core.u_trim.copy()
    for _ in range(400):
        a = rng.uniform(-1, 1, 4)
        _, _, term, trunc, info = env.step(a)
        cmd = core.mid + np.clip(a, -1, 1) * core.half
        rate = np.array([np.mean(((cmd - prev) / core.half) ** 2)])
        prev = cmd
        err = (core.references()[0] - core.x[0, [0, 1]]) / core.error_scale
        mask = core._mask[0]
        sig = rewards.StepSignals(
            tracking=np.array([np.sum(err[mask] ** 2)]),
            cross_coupling=np.array([np.sum(err[~mask] ** 2)]),
            effort=np.array([np.mean(((cmd - core.u_trim) / core.half) ** 2)]),
            terminated=np.array([term]), steps_left=core.max_steps - core.steps,
            x=core.x, command=cmd[None, :], error=err[None, :], commanded=mask[None, :],
            command_rate=rate)
        for t in rewards.REWARD_TERMS:
            want = -core.weights[t.name] * t.cost(sig)[0]
            assert info[f"reward_{t.name}"] == pytest.approx(want, rel=1e-9, abs=1e-12), t.name
        seen_termination |= term
        if term or trunc:
            break
    assert seen_termination  # random full-range thrusts leave the envelope


def test_a_new_reward_term_is_one_declaration(monkeypatch):
    term = rewards.RewardTerm("body_rate", 0.5, lambda s: np.sum(s.x[:, 2:4] ** 2, axis=1),
                              "squared body rates")
    monkeypatch.setattr(rewards, "REWARD_TERMS", (*rewards.REWARD_TERMS, term))
    env = gym.make("tiltbench/PVTOL-v0", reward_weights={"body_rate": 2.0})
    env.reset(seed=0)
    for _ in range(20):
        _, r, _, _, info = env.step(np.ones(2))
    q, rr = env.unwrapped.core.x[0, 2:4]
    assert info["reward_body_rate"] == pytest.approx(-2.0 * (q * q + rr * rr))
    assert r == pytest.approx(sum(v for k, v in info.items() if k.startswith("reward_")))
    with pytest.raises(ValueError, match="reward_weights"):
        gym.make("tiltbench/PVTOL-v0", reward_weights={"nope": 1.0})


def test_fault_specs_are_validated_where_they_enter():
    veh = make_vehicle("quadplane")
    assert Fault.parse({"actuator": 3, "time": 1.0, "kind": "loss", "value": 0.5}, veh) == \
        Fault(3, 1.0, "loss", 0.5)
    for spec, key in (({"actuator": 3, "kind": "stuck"}, "time"),
                      ({"actuator": 1.7, "time": 1.0, "kind": "stuck"}, "actuator"),
                      ({"actuator": 3, "time": float("nan"), "kind": "stuck"}, "time"),
                      ({"actuator": 3, "time": 1.0, "kind": "loss", "value": 2.0}, "value"),
                      ({"actuator": 3, "time": 1.0, "kind": "loss", "value": float("nan")},
                       "value"),
                      ({"actuator": 30, "time": 1.0, "kind": "stuck"}, "actuator"),
                      ({"actuator": 3, "time": 1.0, "kind": "melted"}, "kind")):
        with pytest.raises(ValueError, match=key):
            gym.make("tiltbench/QuadPlane-v0", fault=spec)


def test_outer_loop_and_controller_come_from_the_profile():
    veh = make_vehicle("tiltrotor")
    assert type(classical_controller(veh)).__name__ == "TiltrotorAttitudeController"
    assert type(classical_outer_loop(veh)).__name__ == "TransitionOuterLoop"
    assert classical_outer_loop(make_vehicle("pvtol")) is None
