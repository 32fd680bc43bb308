"""Stable-Baselines3 training environments: the batched core behind SB3's ``VecEnv`` API.

SB3 algorithms step a ``VecEnv``. :class:`BatchedVecEnv` is one in a single process over the
environment core that already steps a whole batch in numpy (:class:`~tiltbench.envs.core.
VehicleEnvCore`), with SB3's semantics exactly — same-step autoreset, the last observation in
``info["terminal_observation"]``, ``info["TimeLimit.truncated"]``, seeds consumed by the next
``reset()`` (``VecEnv.seed``), ``get_attr``/``set_attr``/``env_method`` — so that it steps
equal to SB3's ``DummyVecEnv`` over as many single environments seeded alike (tested), at a
fraction of the cost per step. :func:`make_vec_env` builds it (or SB3's ``DummyVecEnv`` /
``SubprocVecEnv``) under a ``VecMonitor`` for the episode statistics.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecMonitor

from tiltbench.envs.core import VehicleEnvCore, check_action
from tiltbench.envs.render import close_figure, render_vehicle
from tiltbench.vehicles.profile import env_profile

VEC_ENV_KINDS = ("batched", "dummy", "subproc")
"""``make_vec_env`` backends: the batched core (default), SB3's ``DummyVecEnv`` over single
envs in this process, SB3's ``SubprocVecEnv`` with one worker process per env."""


class _Instance:
    """What ``env_method`` and ``get_attr`` reach for one instance of the batch."""

    def __init__(self, venv: BatchedVecEnv, i: int) -> None:
        self._venv, self._i = venv, i

    @property
    def np_random(self) -> np.random.Generator:
        return self._venv.core.rngs[self._i]

    @property
    def render_mode(self) -> str | None:
        return self._venv.render_mode

    @property
    def spec(self) -> Any:
        return gym.spec(self._venv.env_id)

    @property
    def unwrapped(self) -> _Instance:
        return self

    def get_wrapper_attr(self, name: str) -> Any:
        return getattr(self, name)

    def render(self) -> np.ndarray:
        core, i = self._venv.core, self._i
        frame, self._venv._figures[i] = render_vehicle(core.vehicle, core.x[i], core.u[i],
                                                       core.references()[i],
                                                       self._venv._figures.get(i))
        return frame

    def __getattr__(self, name: str) -> Any:
        # everything else: the batch's shared core (vehicle, spec, dt, action_mode, ...)
        return getattr(self._venv.core, name)


class BatchedVecEnv(VecEnv):
    """``n_envs`` tiltbench environments stepped together, as an SB3 ``VecEnv``.

    Args:
        env_id: A registered tiltbench id (``tiltbench/PVTOL-v0``, …).
        n_envs: Batch size.
        seed: Seeds ``seed, seed + 1, …`` for the first reset (None: fresh entropy), as SB3's
            ``make_vec_env``.
        render_mode: ``"rgb_array"`` or None.
        **env_kwargs: Environment options, as for ``gym.make(env_id, ...)``.
    """

    def __init__(self, env_id: str, n_envs: int, seed: int | None = None,
                 render_mode: str | None = None, **env_kwargs: Any) -> None:
        if not isinstance(n_envs, int) or n_envs < 1:
            raise ValueError(f"n_envs: must be a positive integer, got {n_envs!r}")
        prof = env_profile(env_id)
        self.env_id = env_id
        self.env_kwargs = dict(env_kwargs)
        self.core = VehicleEnvCore(prof.name, n_envs, **env_kwargs)
        self.render_mode = render_mode
        self._instances = [_Instance(self, i) for i in range(n_envs)]
        self._figures: dict[int, Any] = {}
        super().__init__(n_envs, self.core.observation_space(), self.core.action_space())
        self._actions: np.ndarray | None = None
        self._started = False
        self.seed(seed)

    # -- SB3 VecEnv API -----------------------------------------------------------------
    def reset(self) -> np.ndarray:
        """Reset every instance (with the seeds set by :meth:`seed`, used once)."""
        core = self.core
        for i in range(self.num_envs):
            s = self._seeds[i]
            if s is not None or not self._started:
                core.rngs[i], _ = seeding.np_random(s)
            core.reset_instance(i)
        self._started = True
        self._reset_seeds()
        self._reset_options()
        refs = core.references()
        self.reset_infos = [{"reference": refs[i]} for i in range(self.num_envs)]
        return core.observe()

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        if self._actions is None:
            raise RuntimeError("step_async: call step_async() before step_wait()")
        core = self.core
        a = check_action(np.asarray(self._actions).reshape(self.num_envs, -1),
                         core.n_action, self.num_envs)
        self._actions = None
        reward, terminated, truncated, info = core.step(a)
        obs = core.observe()
        done = terminated | truncated
        infos = core.instance_infos(info)
        for d, trunc in zip(infos, (truncated & ~terminated).tolist(), strict=True):
            d["TimeLimit.truncated"] = trunc
        if done.any():
            for i in np.flatnonzero(done):
                infos[i]["terminal_observation"] = obs[i].copy()
                core.reset_instance(i)
                self.reset_infos[i] = {}
            obs = core.observe()
            refs = core.references()
            for i in np.flatnonzero(done):
                self.reset_infos[i] = {"reference": refs[i]}
        return obs, reward.astype(np.float32), done, infos

    def close(self) -> None:
        if self._figures:
            for fig in self._figures.values():
                close_figure(fig)
            self._figures = {}

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        return [getattr(self._instances[i], attr_name) for i in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        """Set a core attribute; the batch shares one core, so every instance must be named."""
        idx = list(self._indices(indices))
        if sorted(idx) != list(range(self.num_envs)):
            raise ValueError("indices: the batch shares one core; set_attr applies to all")
        setattr(self.core, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None,
                   **method_kwargs: Any) -> list[Any]:
        return [getattr(self._instances[i], method_name)(*method_args, **method_kwargs)
                for i in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False for _ in self._indices(indices)]

    def _indices(self, indices: Any) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return list(indices)


def make_vec_env(env_id: str, n_envs: int = 16, seed: int | None = None, *,
                 vec_env: str = "batched", monitor: bool = True,
                 **env_kwargs: Any) -> VecEnv:
    """Training environments for SB3.

    Args:
        env_id: A registered tiltbench id.
        n_envs: Number of environments (the batch).
        seed: First-reset seeds ``seed + i``.
        vec_env: ``"batched"`` (:class:`BatchedVecEnv`, one process), ``"dummy"`` or
            ``"subproc"`` (SB3's, over single environments).
        monitor: Wrap the batched env in ``VecMonitor`` (episode returns and lengths in
            ``info["episode"]``; SB3's backends always carry a ``Monitor`` per env).
        **env_kwargs: Environment options.

    Raises:
        ValueError: for an unknown id or backend.
    """
    env_profile(env_id)  # raises, listing the ids, for an unknown one
    if vec_env not in VEC_ENV_KINDS:
        raise ValueError(f"vec_env: expected one of {VEC_ENV_KINDS}, got {vec_env!r}")
    if vec_env == "batched":
        venv: VecEnv = BatchedVecEnv(env_id, n_envs, seed=seed, **env_kwargs)
    else:
        # SB3's make_vec_env wraps each env in a Monitor itself
        return sb3_make_vec_env(env_id, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs,
                                vec_env_cls=SubprocVecEnv if vec_env == "subproc"
                                else DummyVecEnv)
    return VecMonitor(venv) if monitor else venv
