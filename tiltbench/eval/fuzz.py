"""Contract checks for fuzzing: one random allocator call or env episode, judged.

Used by the property-based tests (``tests/test_fuzz.py``, hypothesis) and by
``benchmarks/fuzz.py``, which runs them by the million and counts the outcomes. Every
check returns an outcome name: ``"ok"`` or the contract it broke (``"non_finite"``,
``"out_of_bounds"``, ``"dishonest_status"``, ``"crash"``, ``"bad_error"``,
``"outside_space"``, ``"non_finite_reward"``).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from typing import Any

import gymnasium as gym
import numpy as np

from tiltbench.allocators import STATUSES, Allocator, available_allocators, make_allocator
from tiltbench.control.flight import FAULT_KINDS
from tiltbench.envs import env_ids
from tiltbench.vehicles import make_vehicle, registered_profiles

OUTCOMES = ("ok", "non_finite", "out_of_bounds", "dishonest_status", "crash", "bad_error",
            "outside_space", "non_finite_reward")
"""Every outcome a check may report."""


def pairs() -> list[tuple[str, str]]:
    """Every registered (vehicle, allocator) pair."""
    return [(v, a) for v in registered_profiles() for a in available_allocators(v)]


@cache
def allocator(vehicle: str, name: str) -> Allocator:
    """One cached allocator per pair (built once per process)."""
    return make_allocator(name, make_vehicle(vehicle))


def random_problem(alloc: Allocator, rng: np.random.Generator) -> dict[str, Any]:
    """Keyword arguments of a random ``allocate`` call.

    Demands from tiny to absurd, actuators anywhere in their range, random health (failed,
    partial, healthy), with or without ``dt``, ``u_prev`` and the INDI ``ydot0``.
    """
    veh = alloc.vehicle
    x, u_trim = veh.trim()
    lo, hi = veh.lower, veh.upper
    u0 = np.where(rng.random(veh.n_u) < 0.5, u_trim, rng.uniform(lo, hi))
    authority = alloc.authority
    scale = 10.0 ** rng.uniform(-4, 2)
    v = np.asarray(veh.pseudo_control(x, u0)) + rng.normal(size=veh.n_v) * authority * scale
    kw: dict[str, Any] = {"v": v, "u0": u0, "x": x}
    r = rng.random()
    if r < 0.2:
        kw["health"] = np.zeros(veh.n_u)
    elif r < 0.6:
        kw["health"] = rng.choice([0.0, 0.5, 1.0], veh.n_u)
    if rng.random() < 0.5:
        kw["dt"] = float(veh.control_dt)
        if rng.random() < 0.5:
            kw["u_prev"] = np.clip(u0 + rng.normal(size=veh.n_u) * 0.01 * (hi - lo), lo, hi)
    if rng.random() < 0.2:
        kw["ydot0"] = np.asarray(veh.pseudo_control(x, u0)) + rng.normal(size=veh.n_v) * \
            authority * 0.01
    return kw


def check_allocation(alloc: Allocator, kw: dict[str, Any],
                     statuses: dict[str, int] | None = None) -> str:
    """Run one call and judge it against the allocator contract.

    ``statuses``, when given, counts the status each call reported.
    """
    try:
        res = alloc.allocate(**kw)
    except Exception:  # noqa: BLE001 - any exception from a valid call breaks the contract
        return "crash"
    if statuses is not None:
        statuses[res.status] = statuses.get(res.status, 0) + 1
    u = res.u
    if not (np.all(np.isfinite(u)) and np.all(np.isfinite(res.achieved))):
        return "non_finite"
    veh = alloc.vehicle
    tol = 1e-9 * np.maximum(veh.upper - veh.lower, 1.0)
    if np.any(u < res.lower - tol) or np.any(u > res.upper + tol) or \
            np.any(u < veh.lower - tol) or np.any(u > veh.upper + tol):
        return "out_of_bounds"
    if res.status not in STATUSES:
        return "dishonest_status"
    if res.status == "optimal" and np.any(np.abs(res.residual) > alloc.residual_tolerance()):
        free = (res.upper > res.lower) & ~res.saturated
        if not (alloc.NONLINEAR and free.any()):
            return "dishonest_status"
    return "ok"


MALFORMED: tuple[tuple[str, Callable[[int], Any]], ...] = (
    ("v", lambda n: "0.1"), ("v", lambda n: [1j] * n), ("v", lambda n: np.zeros((0, n))),
    ("v", lambda n: [np.nan] * n), ("v", lambda n: np.zeros(n + 1)), ("v", lambda n: None),
    ("u0", lambda n: "abc"), ("u0", lambda n: [np.inf]), ("x", lambda n: ["x"]),
    ("dt", lambda n: "0.01"), ("dt", lambda n: -1.0), ("dt", lambda n: float("nan")),
    ("dt", lambda n: True), ("health", lambda n: 2.0), ("health", lambda n: [np.nan]),
    ("health", lambda n: "1"), ("ydot0", lambda n: [1j]), ("u_prev", lambda n: {"a": 1}),
)
"""A malformed value per argument (a function of the vehicle's ``n_v``)."""


def check_malformed(alloc: Allocator, arg: str, value: Any) -> str:
    """A call with one malformed argument must raise ``ValueError`` naming it."""
    veh = alloc.vehicle
    x, u = veh.trim()
    kw: dict[str, Any] = {"v": veh.pseudo_control(x, u), "u0": u, "x": x, arg: value}
    try:
        alloc.allocate(**kw)
    except ValueError as exc:
        return "ok" if str(exc).startswith(f"{arg}:") else "bad_error"
    except Exception:  # noqa: BLE001 - anything but ValueError breaks the contract
        return "crash"
    return "bad_error"


@cache
def _env(env_id: str, mode: str, fault: tuple | None) -> gym.Env:
    kw: dict[str, Any] = {"action_mode": mode, "episode_seconds": 0.5}
    if mode == "pseudo":
        kw["allocator"] = "wls"
    if fault is not None:
        kw["fault"] = dict(zip(("actuator", "time", "kind", "value"), fault, strict=True))
    return gym.make(env_id, **kw)


def random_fault(env_id: str, rng: np.random.Generator) -> tuple | None:
    """A random fault of any kind on any actuator (or none), as a hashable tuple."""
    if rng.random() < 0.2:
        return None
    n_u = gym.make(env_id, action_mode="actuator").unwrapped.core.vehicle.n_u
    kind = str(rng.choice(FAULT_KINDS))
    return (int(rng.integers(n_u)), float(rng.choice([0.0, 0.1])), kind,
            float(rng.choice([0.0, 0.3, 1.0])) if kind == "loss" else 0.0)


def check_episode(env_id: str, mode: str, fault: tuple | None, seed: int,
                  max_steps: int = 50) -> tuple[str, int]:
    """Fly random actions; every observation inside the space, every reward finite.

    Returns ``(outcome, steps flown)``.
    """
    env = _env(env_id, mode, fault)
    rng = np.random.default_rng(seed)
    try:
        obs, _ = env.reset(seed=seed)
        space = env.observation_space
        for k in range(max_steps):
            if not space.contains(obs):
                return "outside_space", k
            a = rng.uniform(-1.2, 1.2, env.action_space.shape).astype(np.float32)
            obs, r, term, trunc, _ = env.step(a)
            if not np.isfinite(r):
                return "non_finite_reward", k + 1
            if term or trunc:
                if not space.contains(obs):
                    return "outside_space", k + 1
                return "ok", k + 1
    except Exception:  # noqa: BLE001 - any exception during valid use breaks the contract
        return "crash", 0
    return ("ok" if space.contains(obs) else "outside_space"), max_steps


def env_cases() -> list[tuple[str, str]]:
    """Every env id in both action modes."""
    return [(e, m) for e in env_ids() for m in ("pseudo", "actuator")]
