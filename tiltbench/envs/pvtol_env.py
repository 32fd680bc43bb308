"""Gymnasium environment of the PVTOL bench (seed 000), single and vectorised.

``tiltbench/PVTOL-v0``: track pitch and yaw references on the n-rotor PVTOL bench.

Action space (``Box(-1, 1)``):

* ``action_mode="pseudo"`` — shape ``(2,)``: the virtual moments ``[M_des, N_des]`` scaled by
  ``moment_range`` [N m]; an allocator from the registry (default ``svd``) turns them into
  actuator commands at every step;
* ``action_mode="actuator"`` — shape ``(2n,)``: ``[T_1, δ_1, …]`` mapped linearly onto the
  actuator ranges.

Actions outside ``[-1, 1]`` act exactly as the bound; NaN or a wrong shape raises ``ValueError``.

Observation (``float32``, shape ``(6 + 2n,)``): pitch and yaw tracking errors
``θ_ref − θ``, ``ψ_ref − ψ`` [rad]; pitch and yaw rates ``q``, ``r`` [rad/s] (angles and rates
with optional Gaussian noise ``observation_noise`` = (angle std [rad], rate std [rad/s])); the
references ``θ_ref``, ``ψ_ref`` [rad]; the actuator positions normalised to ``[-1, 1]``.

Reward: ``r = tracking + cross_coupling + effort``, each term in ``info``:
``tracking = −w_track Σ_commanded (e / 10°)²``, ``cross_coupling = −w_cc Σ_others (e / 10°)²``
(the axes the scenario does not command, seed 000 Table 5), ``effort = −w_effort ·
mean(((u − u_trim) / half-travel)²)``.

Episodes: the scenario (``"random_steps"`` by default; ``"pitch_steps"``/``"yaw_steps"`` of
seed 000 §3.1 or a :class:`~tiltbench.envs.scenarios.Scenario`) sets the references and the
length; ``truncated`` at its end (or ``max_episode_steps``); ``terminated`` when the bench
leaves its envelope (``|θ| > 45°`` or ``|ψ| > 120°`` or a rate above 20 rad/s) or the state is
not finite.

Also: actuator dynamics at the control rate (``actuator_dynamics``), their per-episode
randomisation (``randomise_actuators`` = relative spread), external moments
(``disturbance`` = constant ``(M, N)`` [N m] plus white ``disturbance_std``), an actuator fault
at a time (``fault={"actuator": j, "time": t, "kind": "failed" | "stuck" | "loss",
"value": h}``, told to the allocator when ``fault_known``) and vehicle overrides
(``n_rotors=4``, ``I_yy=…``).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import VectorEnv
from gymnasium.vector.utils import batch_space

from tiltbench.allocators import Allocator, make_allocator
from tiltbench.allocators.fastmodel import FastStepper
from tiltbench.envs.scenarios import PVTOL_SCENARIOS, Scenario, random_steps
from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.actuators import ActuatorModel

FAULT_KINDS = ("failed", "stuck", "loss")


def check_action(action: Any, n: int, batch: int | None = None) -> np.ndarray:
    """Validate an action (``(n,)`` or ``(batch, n)``), clip it to [-1, 1] and return it.

    Raises:
        ValueError: for a wrong shape or a NaN/infinite entry.
    """
    a = np.asarray(action, dtype=np.float64)
    want = (n,) if batch is None else (batch, n)
    if a.shape != want:
        raise ValueError(f"action: expected shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError("action: contains NaN or infinite values")
    return np.clip(a, -1.0, 1.0)


class PVTOLCore:
    """Batched PVTOL simulation behind both the single and the vector environment.

    Every instance has its own random generator, allocator and scenario, so a batch of ``N``
    evolves exactly as ``N`` single environments seeded alike.
    """

    def __init__(self, batch: int, *, action_mode: str = "pseudo",
                 allocator: str | Allocator = "svd", scenario: str | Scenario = "random_steps",
                 control_dt: float | None = None, actuator_dynamics: bool = True,
                 randomise_actuators: float = 0.0, observation_noise: tuple[float, float] =
                 (0.0, 0.0), disturbance: tuple[float, float] = (0.0, 0.0),
                 disturbance_std: float = 0.0, fault: dict | None = None,
                 fault_known: bool = True, max_episode_steps: int | None = None,
                 moment_range: float = 0.1, reward_weights: tuple[float, float, float] =
                 (1.0, 1.0, 0.01), episode_seconds: float = 20.0,
                 **vehicle_overrides: Any) -> None:
        if action_mode not in ("pseudo", "actuator"):
            raise ValueError(f"action_mode: expected 'pseudo' or 'actuator', got {action_mode!r}")
        self.vehicle = make_vehicle("pvtol", **vehicle_overrides)
        veh = self.vehicle
        self.batch = batch
        self.action_mode = action_mode
        self.dt = veh.control_dt if control_dt is None else float(control_dt)
        if not self.dt > 0:
            raise ValueError("control_dt: must be positive")
        if isinstance(scenario, str) and scenario != "random_steps" and \
                scenario not in PVTOL_SCENARIOS:
            raise ValueError(f"scenario: unknown {scenario!r}; use 'random_steps', "
                             f"{sorted(PVTOL_SCENARIOS)} or a Scenario")
        self.scenario_spec = scenario
        self.actuator_dynamics = bool(actuator_dynamics)
        if not 0 <= randomise_actuators < 1:
            raise ValueError("randomise_actuators: spread must lie in [0, 1)")
        self.spread = float(randomise_actuators)
        self.obs_noise = np.asarray(observation_noise, dtype=float)
        self.disturbance = np.asarray(disturbance, dtype=float)
        if self.obs_noise.shape != (2,) or self.disturbance.shape != (2,):
            raise ValueError("observation_noise, disturbance: expected two values each")
        self.disturbance_std = float(disturbance_std)
        if fault is not None:
            unknown = set(fault) - {"actuator", "time", "kind", "value"}
            if unknown or fault.get("kind") not in FAULT_KINDS or \
                    not 0 <= int(fault.get("actuator", -1)) < veh.n_u:
                raise ValueError(f"fault: expected {{'actuator': 0..{veh.n_u - 1}, 'time': s, "
                                 f"'kind': {FAULT_KINDS}, 'value': h}}, got {fault!r}")
        self.fault = fault
        self.fault_known = fault_known
        self.moment_range = float(moment_range)
        self.w_track, self.w_cc, self.w_effort = (float(w) for w in reward_weights)
        if isinstance(scenario, Scenario):
            self.max_steps = int(round(scenario.duration / self.dt))
        elif isinstance(scenario, str) and scenario in PVTOL_SCENARIOS:
            self.max_steps = int(round(PVTOL_SCENARIOS[scenario]().duration / self.dt))
        else:
            self.max_steps = int(round(episode_seconds / self.dt))
        if max_episode_steps is not None:
            self.max_steps = int(max_episode_steps)
        self.x_trim, self.u_trim = veh.trim()
        self.half = 0.5 * (veh.upper - veh.lower)
        self.mid = 0.5 * (veh.upper + veh.lower)
        self.n_action = 2 if action_mode == "pseudo" else veh.n_u
        self.n_obs = 6 + veh.n_u
        if action_mode == "pseudo":
            self.allocators = [allocator if isinstance(allocator, Allocator)
                               else make_allocator(allocator, veh) for _ in range(batch)]
            if batch > 1 and isinstance(allocator, Allocator):
                raise ValueError("allocator: pass a name for a vector env (one allocator each)")
        else:
            self.allocators = []
        self.rngs: list[np.random.Generator] = [np.random.default_rng() for _ in range(batch)]
        self.x = np.tile(self.x_trim, (batch, 1))
        self.u = np.tile(self.u_trim, (batch, 1))
        self.steps = np.zeros(batch, dtype=int)
        self.scenarios: list[Scenario] = [None] * batch  # type: ignore[list-item]
        self.act: ActuatorModel | None = None
        self.stepper = FastStepper(veh)
        # references of every instance as padded step tables (vectorised lookup)
        self._ref_t = np.full((batch, 2, 1), np.inf)
        self._ref_v = np.zeros((batch, 2, 1))
        self._mask = np.zeros((batch, 2), dtype=bool)
        self.stuck = np.full((batch, veh.n_u), np.nan)

    # -- episodes ----------------------------------------------------------------------
    def reset_instance(self, i: int) -> None:
        """Start a new episode for instance ``i`` with its generator."""
        veh, rng = self.vehicle, self.rngs[i]
        spec = self.scenario_spec
        if isinstance(spec, Scenario):
            self.scenarios[i] = spec
        elif spec == "random_steps":
            self.scenarios[i] = random_steps(rng, ("theta", "psi"), np.radians([20.0, 30.0]),
                                             self.max_steps * self.dt)
        else:
            self.scenarios[i] = PVTOL_SCENARIOS[spec]()
        self._store_references(i, self.scenarios[i])
        x = self.x_trim.copy()
        x[:2] = rng.uniform(-1, 1, 2) * np.radians(2.0)
        self.x[i] = x
        self.u[i] = self.u_trim
        self.steps[i] = 0
        self.stuck[i] = np.nan
        scales = None
        if self.spread > 0:
            scales = rng.uniform(1 - self.spread, 1 + self.spread, (3, veh.n_u))
        self._actuators().reset_instance(i, self.u_trim, scales)
        if self.allocators:
            self.allocators[i].reset()

    def _store_references(self, i: int, sc: Scenario) -> None:
        k = max(len(t) for t in sc.times)
        if k > self._ref_t.shape[2]:
            grow = k - self._ref_t.shape[2]
            self._ref_t = np.concatenate([self._ref_t, np.full((self.batch, 2, grow), np.inf)], 2)
            self._ref_v = np.concatenate([self._ref_v, np.zeros((self.batch, 2, grow))], 2)
        self._ref_t[i] = np.inf
        self._ref_v[i] = 0.0
        for c, (ts, vs) in enumerate(zip(sc.times, sc.values, strict=True)):
            self._ref_t[i, c, :len(ts)] = ts
            self._ref_v[i, c, :len(vs)] = vs
        self._mask[i] = sc.commanded_mask

    def _actuators(self) -> ActuatorModel:
        if self.act is None:
            veh = self.vehicle
            self.act = ActuatorModel(veh.actuator_channels(), veh.lower, veh.upper, self.dt,
                                     batch=self.batch)
            self.act.reset(self.u)
        return self.act

    # -- stepping -------------------------------------------------------------------------
    def references(self) -> np.ndarray:
        """Current references, shape ``(batch, 2)``."""
        t = (self.steps * self.dt)[:, None, None]
        idx = np.sum(self._ref_t <= t + 1e-12, axis=2) - 1
        return np.take_along_axis(self._ref_v, idx[..., None], axis=2)[..., 0]

    def observe(self) -> np.ndarray:
        """Observations, shape ``(batch, n_obs)``, float32."""
        ref = self.references()
        ang = self.x[:, :2].copy()
        rate = self.x[:, 2:4].copy()
        if np.any(self.obs_noise > 0):
            for i, rng in enumerate(self.rngs):
                ang[i] += rng.normal(0.0, self.obs_noise[0], 2)
                rate[i] += rng.normal(0.0, self.obs_noise[1], 2)
        act = (self.u - self.mid) / self.half
        return np.concatenate([ref - ang, rate, ref, act], axis=1).astype(np.float32)

    def health(self, i: int) -> np.ndarray | None:
        """Actuator health of instance ``i`` now (None before a fault)."""
        f = self.fault
        if f is None or self.steps[i] * self.dt < float(f["time"]):
            return None
        h = np.ones(self.vehicle.n_u)
        h[int(f["actuator"])] = float(f.get("value", 0.0)) if f["kind"] == "loss" else 0.0
        return h

    def step(self, action: np.ndarray, active: np.ndarray | None = None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """Advance the instances one control period with actions ``(batch, n_action)``.

        Instances not in ``active`` draw no random numbers and call no allocator (their state
        is about to be reset). Returns ``(reward, terminated, truncated, info)``; observe with
        :meth:`observe` afterwards.
        """
        veh = self.vehicle
        a = action
        act_mask = np.ones(self.batch, bool) if active is None else active
        if self.action_mode == "pseudo":
            cmd = self.u.copy()
            for i in np.flatnonzero(act_mask):
                h = self.health(i) if self.fault_known else None
                cmd[i] = self.allocators[i].allocate(a[i] * self.moment_range, u0=self.u[i],
                                                     x=self.x[i], health=h).u
        else:
            cmd = self.mid + a * self.half
        if self.fault is not None:
            j = int(self.fault["actuator"])
            for i in range(self.batch):
                if self.health(i) is None:
                    continue
                kind = self.fault["kind"]
                if kind == "failed" and veh.actuator_units[j] == "N":
                    cmd[i, j] = veh.lower[j]  # a dead motor gives no thrust
                elif kind in ("failed", "stuck"):
                    if np.isnan(self.stuck[i, j]):
                        self.stuck[i, j] = self.u[i, j]
                    cmd[i, j] = self.stuck[i, j]
        if self.actuator_dynamics:
            act = self._actuators()
            new = act.step(cmd)
            rate, accel = act.rate, act.accel
        else:
            new, rate, accel = np.clip(cmd, veh.lower, veh.upper), None, None
        if self.fault is not None and self.fault["kind"] == "loss":
            for i in range(self.batch):
                h = self.health(i)
                if h is not None:
                    new[i] = self.u[i] + h * (new[i] - self.u[i])
                    if self.actuator_dynamics:
                        self._actuators().y1[i] = new[i]  # the servo sits where it got to
        extra = np.zeros_like(self.x)
        moment = np.tile(self.disturbance, (self.batch, 1))
        if self.disturbance_std > 0:
            for i in np.flatnonzero(act_mask):
                moment[i] += self.rngs[i].normal(0.0, self.disturbance_std, 2)
        extra[:, 2] = moment[:, 0] / veh.params.I_yy
        extra[:, 3] = moment[:, 1] / veh.params.I_zz
        self.x = self.stepper.step(self.x, new, rate, accel, extra, self.dt)
        self.u = new
        self.steps += 1
        ref = self.references()
        err_deg = np.degrees(ref - self.x[:, :2])
        mask = self._mask
        sq = (err_deg / 10.0) ** 2
        tracking = -self.w_track * np.sum(np.where(mask, sq, 0.0), axis=1)
        cross = -self.w_cc * np.sum(np.where(mask, 0.0, sq), axis=1)
        effort = -self.w_effort * np.mean(((cmd - self.u_trim) / self.half) ** 2, axis=1)
        finite = np.all(np.isfinite(self.x), axis=1)
        xs = np.where(finite[:, None], self.x, 0.0)
        inside = (np.abs(xs[:, 0]) < np.radians(45)) & (np.abs(xs[:, 1]) < np.radians(120)) & \
            (np.abs(xs[:, 2:4]).max(axis=1) < 20.0)
        terminated = ~(finite & inside)
        truncated = (self.steps >= self.max_steps) & ~terminated
        self.x = xs
        reward = tracking + cross + effort
        info = {"reward_tracking": tracking, "reward_cross_coupling": cross,
                "reward_effort": effort, "u_command": cmd, "u": self.u.copy(),
                "reference": ref, "time": self.steps * self.dt}
        return reward, terminated, truncated, info

    def observation_space(self) -> spaces.Box:
        """The single-instance observation space."""
        high = np.concatenate([[np.pi, np.pi, 50.0, 50.0, np.pi, np.pi],
                               np.ones(self.vehicle.n_u)]).astype(np.float32)
        return spaces.Box(-high, high, dtype=np.float32)

    def action_space(self) -> spaces.Box:
        """The single-instance action space."""
        return spaces.Box(-1.0, 1.0, shape=(self.n_action,), dtype=np.float32)


class PVTOLEnv(gym.Env):
    """PVTOL bench tracking environment (module docstring for spaces, reward and options)."""

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 50}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: expected one of {self.metadata['render_modes']}")
        self.render_mode = render_mode
        self.core = PVTOLCore(1, **kwargs)
        self.observation_space = self.core.observation_space()
        self.action_space = self.core.action_space()
        self._last_info: dict[str, Any] = {}
        self._figure = None

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.core.rngs[0] = self.np_random
        self.core.reset_instance(0)
        obs = self.core.observe()[0]
        self._last_info = {}
        return obs, {"reference": self.core.references()[0]}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.core.scenarios[0] is None:
            raise RuntimeError("reset: call reset() before step()")
        a = check_action(action, self.core.n_action)[None, :]
        rew, term, trunc, info = self.core.step(a)
        obs = self.core.observe()
        out = {k: (v[0] if isinstance(v, np.ndarray) and v.ndim >= 1 else v)
               for k, v in info.items()}
        out = {k: (float(v) if k.startswith("reward_") else v) for k, v in out.items()}
        self._last_info = out
        if self.render_mode == "human":
            self.render()
        return obs[0], float(rew[0]), bool(term[0]), bool(trunc[0]), out

    def render(self) -> np.ndarray | None:
        from tiltbench.envs.render import render_pvtol

        frame, self._figure = render_pvtol(self.core.vehicle, self.core.x[0], self.core.u[0],
                                           self.core.references()[0], self._figure,
                                           human=self.render_mode == "human")
        return frame if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        if self._figure is not None:
            import matplotlib.pyplot as plt

            plt.close(self._figure)
            self._figure = None


class PVTOLVectorEnv(VectorEnv):
    """``num_envs`` PVTOL benches stepped together in numpy (next-step autoreset).

    Equal step for step to ``num_envs`` :class:`PVTOLEnv` seeded ``seed, seed + 1, …``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50,
                "autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, render_mode: str | None = None,
                 **kwargs: Any) -> None:
        if num_envs < 1:
            raise ValueError("num_envs: must be >= 1")
        self.num_envs = num_envs
        self.render_mode = render_mode
        self.core = PVTOLCore(num_envs, **kwargs)
        self.single_observation_space = self.core.observation_space()
        self.single_action_space = self.core.action_space()
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._done = np.zeros(num_envs, dtype=bool)

    def reset(self, *, seed: int | list[int] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        if isinstance(seed, int):
            seeds: list[int | None] = [seed + i for i in range(self.num_envs)]
        elif seed is None:
            seeds = [None] * self.num_envs
        else:
            seeds = list(seed)
        for i, s in enumerate(seeds):
            self.core.rngs[i], _ = seeding.np_random(s)
            self.core.reset_instance(i)
        self._done[:] = False
        return self.core.observe(), {}

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        a = check_action(actions, self.core.n_action, self.num_envs)
        done_before = self._done.copy()
        rew, term, trunc, info = self.core.step(a, active=~done_before)
        for i in np.flatnonzero(done_before):  # next-step autoreset: these start over
            self.core.reset_instance(i)
        obs = self.core.observe()
        rew[done_before] = 0.0
        term[done_before] = False
        trunc[done_before] = False
        self._done = term | trunc
        return obs, rew.astype(np.float64), term, trunc, info
