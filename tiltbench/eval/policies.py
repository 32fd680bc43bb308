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
* :func:`sb3_policy` — a Stable-Baselines3 model, with its ``VecNormalize`` statistics
  (:func:`load_agent` reads a folder ``tiltbench train`` wrote).

Stable-Baselines3 (and with it torch) is imported only by the functions that load or run an
SB3 model, so the benchmark of classical loops does not pay for it.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from tiltbench.control.closed_loop import LogRecorder, TrajectoryLog
from tiltbench.envs.residual import ClassicalLoop
from tiltbench.eval import metrics

ALGOS = ("ppo", "sac", "td3")
"""Stable-Baselines3 algorithms ``tiltbench train`` offers."""

Policy = Callable[[np.ndarray, Any], np.ndarray]


def random_policy(seed: int = 0) -> Policy:
    """Uniform random actions (its own generator, so evaluation is reproducible)."""
    rng = np.random.default_rng(seed)
    return lambda obs, env: rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32)


def classical_policy(env: Any, allocator: str | None = None) -> Policy:
    """The classical baseline of an environment, as a policy.

    The environment's :class:`~tiltbench.envs.residual.ClassicalLoop`: the vehicle's
    classical controller on the measured state, its output scaled to the action space (pseudo
    mode), or allocated through the environment's flight step and normalised (actuator mode).
    In the residual mode the classical loop is inside the environment: the baseline is the
    zero correction.

    Args:
        env: The (unwrapped) environment; its core gives the vehicle, scales and allocator.
        allocator: Allocator for the actuator mode (default the environment's default).
    """
    core = env.unwrapped.core
    if core.residual is not None:
        zero = np.zeros(env.action_space.shape, dtype=np.float32)
        return lambda obs, env_: zero.copy()
    loop = ClassicalLoop(core, allocator)

    def policy(obs: np.ndarray, env_: Any) -> np.ndarray:
        c = env_.unwrapped.core
        if c.steps[0] == 0:
            loop.reset(0)
        return loop.action(c, 0, c.references()[0])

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
            max_steps: int | None = None, start: str = "jittered", decide_every: int = 1
            ) -> tuple[TrajectoryLog, float]:
    """One episode; the log (the classical loop's :class:`LogRecorder`) and the return.

    Args:
        env: A single tiltbench environment (wrapped or not).
        policy: ``policy(obs, env) -> action``.
        seed: Reset seed.
        max_steps: Stop after this many steps (default: the episode's end).
        start: The reset's ``start`` option: ``"jittered"`` (as in training) or ``"trim"``
            (as the benchmark's classical loops start).
        decide_every: Ask the policy every this many env steps and hold its action in
            between. In an env built with ``action_repeat=1`` this flies a policy trained
            with ``action_repeat=N`` as that env did (the observation does not depend on it;
            the residual mode's classical loop runs every period either way) and logs every
            control period, the classical loop's grid. A held row's decision time is that of
            the decision it holds.
    """
    if not isinstance(decide_every, int) or decide_every < 1:
        raise ValueError(f"decide_every: must be an integer >= 1, got {decide_every!r}")
    core = env.unwrapped.core
    veh = core.vehicle
    obs, _ = env.reset(seed=seed, options={"start": start})
    sc = core.scenarios[0]
    spec = core.spec
    outer = tuple(spec.outer_channels) if core.n_outer else ()  # followed by the outer loop
    rec = LogRecorder(veh, tuple(spec.channels) + outer, sc.commanded_mask,
                      {"vehicle": veh.name, "allocator": "policy", "scenario": sc.name,
                       "dt": core.dt * core.action_repeat,
                       "state_index": tuple(spec.state_index) +
                       tuple(spec.outer_channels[c] for c in outer),
                       "actuator_dynamics": core.flight.actuator_dynamics,
                       "incremental": core.spec.incremental,
                       "plant": None if core.plant is None else core.plant.describe()})
    total, terminated, k = 0.0, False, 0
    while True:
        t_state, x, ref = core.steps[0] * core.dt, core.x[0].copy(), core.references()[0]
        if outer:
            ref = np.concatenate([ref, core.outer_references()[0]])
        if k % decide_every == 0:
            t0 = time.perf_counter()
            action = policy(obs, env)
            decide = time.perf_counter() - t0
        obs, r, term, trunc, info = env.step(action)
        total += float(r)
        # the action the core flew: the classical loop's plus the correction (residual mode)
        a = core.residual.last[0] if core.residual is not None else np.clip(action, -1, 1)
        cmd = np.asarray(info["u_command"], float)
        vd = core.pseudo_demand(a) if core.action_mode == "pseudo" else \
            rec.model.value(x, core.actuator_command(a))
        rec.add(t_state, x, ref, vd, cmd, np.asarray(info["u"], float), decide, 1,
                str(info.get("allocator_status", "")) or "policy")
        k += 1
        if term or trunc or (max_steps is not None and k >= max_steps):
            terminated = bool(term)
            break
    return rec.build(terminated), total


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


def algo_class(algo: str) -> Any:
    """The Stable-Baselines3 class of an algorithm name.

    Raises:
        ValueError: for a name not in :data:`ALGOS`.
    """
    if algo not in ALGOS:
        raise ValueError(f"algo: expected one of {ALGOS}, got {algo!r}")
    import stable_baselines3 as sb3  # heavy (torch): only when a model is loaded or trained

    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]


SHIPPED = Path(__file__).resolve().parent.parent / "data" / "policies"
"""Folder of the shipped agents (``<vehicle>-<mode>-<algo>``), inside the installed package."""


def shipped_policies() -> list[str]:
    """Names of the shipped agents, usable wherever a policy folder is asked for."""
    return sorted(p.name for p in SHIPPED.iterdir() if (p / "model.zip").exists()) \
        if SHIPPED.exists() else []


def policy_folder(folder: str | os.PathLike) -> Path:
    """The run folder of a policy given as a folder or as a shipped agent's name.

    A path that exists wins over a shipped name (a user's ``runs/pvtol-actuator-ppo``).

    Raises:
        ValueError: naming ``policy`` when it is neither a folder with ``run.json`` nor a
            shipped name.
    """
    path = Path(folder)
    if not path.exists() and str(folder) in shipped_policies():
        path = SHIPPED / str(folder)
    if not (path / "run.json").exists():
        raise ValueError(
            f"policy: {str(folder)!r} is neither a `tiltbench train` folder (with run.json) "
            f"nor a shipped agent ({', '.join(shipped_policies()) or 'none shipped'})")
    return path


def load_agent(folder: str | os.PathLike) -> tuple[Any, Any, dict[str, Any]]:
    """``(model, vecnormalize statistics, run info)`` of a trained policy.

    Args:
        folder: A folder ``tiltbench train`` wrote, or a shipped agent's name
            (:func:`shipped_policies`).

    Raises:
        ValueError: for anything else (:func:`policy_folder`).
    """
    folder = policy_folder(folder)
    if not (folder / "model.zip").exists():
        raise ValueError(f"policy: {folder} has no model.zip")
    run = json.loads((folder / "run.json").read_text())
    model = algo_class(run["algo"]).load(str(folder / "model.zip"), device="cpu")
    stats = None
    if (folder / "vecnormalize.pkl").exists():
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

        dummy = DummyVecEnv([lambda: gym.make(run["env_id"], **run["env_kwargs"])])
        stats = VecNormalize.load(str(folder / "vecnormalize.pkl"), dummy)
        stats.training = False
    return model, stats, run
