"""Roll a policy (trained, random or classical) through an environment, logged like a closed loop.

The log is the classical closed loop's, so that :mod:`tiltbench.eval.metrics` measures all of
them alike.

:func:`rollout` runs one episode of a single :class:`~tiltbench.envs.core.TiltbenchEnv` and
returns a :class:`~tiltbench.control.closed_loop.TrajectoryLog` (states, references, the
pseudo-control demanded and achieved, actuator commands and positions, decision times) plus the
episode return. Policies are callables ``policy(obs, env) -> action``:

* :func:`random_policy` — uniform actions in ``[-1, 1]``;
* :func:`classical_policy` — the vehicle's classical controller (PID of seed 000, INDI of
  seed 001, the tiltrotor attitude PID), its output scaled to the action space (pseudo mode), or
  allocated by the environment's allocator and normalised (actuator mode);
* :func:`sb3_policy` — a Stable-Baselines3 model, with its ``VecNormalize`` statistics.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from tiltbench.control.closed_loop import TrajectoryLog

Policy = Callable[[np.ndarray, Any], np.ndarray]


def random_policy(seed: int = 0) -> Policy:
    """Uniform random actions (its own generator, so evaluation is reproducible)."""
    rng = np.random.default_rng(seed)
    return lambda obs, env: rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32)


def classical_controller(vehicle: Any, dt: float) -> Any:
    """The vehicle's classical outer loop producing pseudo-controls."""
    from tiltbench.control.indi import QuadPlaneINDI
    from tiltbench.control.pid import PVTOLAttitudeController
    from tiltbench.control.tiltrotor import TiltrotorAttitudeController

    if vehicle.name == "pvtol":
        return PVTOLAttitudeController(vehicle, dt=dt)
    if vehicle.name == "quadplane":
        return QuadPlaneINDI()
    return TiltrotorAttitudeController(vehicle, dt=dt)


def classical_policy(env: Any, allocator: str | None = None) -> Policy:
    """The classical baseline of an environment, as a policy.

    Args:
        env: The (unwrapped) environment; its core gives the vehicle, scales and allocator.
        allocator: Allocator for the actuator mode (default the environment's default).
    """
    from tiltbench.allocators import make_allocator

    core = env.unwrapped.core
    ctrl = classical_controller(core.vehicle, core.dt)
    alloc = None
    if core.action_mode == "actuator":
        alloc = make_allocator(allocator or core.spec.default_allocator, core.vehicle)

    def policy(obs: np.ndarray, env_: Any) -> np.ndarray:
        c = env_.unwrapped.core
        if c.steps[0] == 0:
            ctrl.reset()
        v = np.asarray(ctrl(c.x[:1], c.references()[:1]))[0]
        if c.action_mode == "pseudo":
            return np.clip(v / c.pseudo_scale, -1.0, 1.0).astype(np.float32)
        ydot0 = (c.stepper.measured_pseudo_control(c.x[0], c.u[0], c._rates[0], c._accels[0])
                 if c.spec.incremental else None)
        u = alloc.allocate(v, u0=c.u[0], x=c.x[0], ydot0=ydot0).u
        if c.spec.outer_loop is not None:
            u = c.spec.outer_loop(c, 0, u)
        return np.clip((u - c.mid) / c.half, -1.0, 1.0).astype(np.float32)

    return policy


def sb3_policy(model: Any, vecnormalize: Any = None, deterministic: bool = True) -> Policy:
    """A Stable-Baselines3 model as a policy (observations normalised as in training)."""
    def policy(obs: np.ndarray, env: Any) -> np.ndarray:
        o = obs[None, :]
        if vecnormalize is not None:
            o = vecnormalize.normalize_obs(o)
        action, _ = model.predict(o, deterministic=deterministic)
        return np.asarray(action, dtype=np.float32)[0]

    return policy


def rollout(env: gym.Env, policy: Policy, seed: int = 0,
            max_steps: int | None = None) -> tuple[TrajectoryLog, float]:
    """One episode; the log and the episode return.

    Args:
        env: A single tiltbench environment (wrapped or not).
        policy: ``policy(obs, env) -> action``.
        seed: Reset seed.
        max_steps: Stop after this many steps (default: the episode's end).
    """
    from tiltbench.allocators.fastmodel import fast_model

    core = env.unwrapped.core
    veh = core.vehicle
    model = fast_model(veh)  # compiled pseudo-control: the same equations, one sample each
    obs, _ = env.reset(seed=seed)
    logs: dict[str, list] = {k: [] for k in ("t", "x", "ref", "vd", "va", "uc", "u", "st",
                                             "status")}
    total, terminated, k = 0.0, False, 0
    while True:
        t_state, x, ref = core.steps[0] * core.dt, core.x[0].copy(), core.references()[0]
        t0 = time.perf_counter()
        action = policy(obs, env)
        decide = time.perf_counter() - t0
        obs, r, term, trunc, info = env.step(action)
        total += float(r)
        u = np.asarray(info["u"], float)
        if core.action_mode == "pseudo":
            vd = np.clip(action, -1, 1) * core.pseudo_scale
        else:
            vd = model.value(x, core.mid + np.clip(action, -1, 1) * core.half)
        logs["t"].append(t_state)
        logs["x"].append(x)
        logs["ref"].append(ref)
        logs["vd"].append(vd)
        logs["va"].append(model.value(x, np.asarray(info["u_command"], float)))
        logs["uc"].append(np.asarray(info["u_command"], float))
        logs["u"].append(u)
        logs["st"].append(decide)
        logs["status"].append(str(info.get("allocator_status", "")) or "policy")
        k += 1
        if term or trunc or (max_steps is not None and k >= max_steps):
            terminated = bool(term)
            break
    arr = {key: np.array(v) for key, v in logs.items()}
    sc = core.scenarios[0]
    log = TrajectoryLog(
        t=arr["t"], x=arr["x"], reference=arr["ref"], v_demand=arr["vd"], v_allocated=arr["va"],
        v_actual=arr["va"], u_command=arr["uc"], u=arr["u"], solve_time=arr["st"],
        iterations=np.ones(len(arr["t"]), int), status=arr["status"].astype(object),
        channels=tuple(core.spec.channels), commanded=sc.commanded_mask,
        meta={"vehicle": veh.name, "allocator": "policy", "scenario": sc.name, "dt": core.dt,
              "state_index": tuple(core.spec.state_index), "actuator_dynamics": True,
              "incremental": core.spec.incremental},
        terminated=terminated)
    return log, total


def evaluate(env_id: str, policy_factory: Callable[[gym.Env], Policy],
             env_kwargs: dict[str, Any], scenarios: list[str], seeds: list[int]
             ) -> dict[str, Any]:
    """Mean return, tracking and cross-coupling MSE of a policy over scenarios × seeds.

    Args:
        env_id: Environment id.
        policy_factory: ``factory(env) -> policy`` (called once per environment).
        env_kwargs: Environment options (``scenario`` is set per scenario).
        scenarios: Scenario names of the environment (or ``"random_steps"``).
        seeds: Reset seeds.

    Returns:
        ``{"mean_return", "tracking_mse", "cross_coupling_mse", "terminated", "per_scenario"}``
        (MSE in deg² / m², averaged over channels and runs).
    """
    from tiltbench.eval import metrics

    per: dict[str, Any] = {}
    rets, track, cross, terms = [], [], [], 0
    for sc in scenarios:
        env = gym.make(env_id, **{**env_kwargs, "scenario": sc})
        policy = policy_factory(env)
        for s in seeds:
            log, ret = rollout(env, policy, seed=s)
            tm, cm = metrics.tracking_mse(log), metrics.cross_coupling_mse(log)
            rets.append(ret)
            track.append(float(np.mean(list(tm.values()))) if tm else 0.0)
            cross.append(float(np.mean(list(cm.values()))) if cm else 0.0)
            terms += int(log.terminated)
            per[f"{sc}/{s}"] = {"return": ret, "tracking_mse": tm, "cross_coupling_mse": cm,
                                "terminated": log.terminated}
        env.close()
    return {"mean_return": float(np.mean(rets)), "tracking_mse": float(np.mean(track)),
            "cross_coupling_mse": float(np.mean(cross)), "terminated": terms,
            "per_scenario": per}
