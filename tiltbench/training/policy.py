"""A trained policy, loaded for use outside the CLI."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from tiltbench.eval.policies import SHIPPED, load_agent, policy_folder, shipped_policies

__all__ = ["SHIPPED", "LoadedPolicy", "first_evaluation", "load_policy", "shipped_policies"]


@dataclass
class LoadedPolicy:
    """An SB3 model with its observation normalisation and the environment it was trained on.

    Attributes:
        model: The Stable-Baselines3 model.
        normalisation: Its ``VecNormalize`` statistics (frozen), or None.
        env_id: The environment id.
        env_kwargs: The environment options of the training run.
        algo: ``"ppo"``, ``"sac"`` or ``"td3"``.
        path: The folder it was loaded from.
    """

    model: Any
    normalisation: Any
    env_id: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    algo: str = ""
    path: Path | None = None

    def predict(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """Action(s) for observation(s) ``(n_obs,)`` or ``(batch, n_obs)``.

        The observations are normalised as in training.
        """
        o = np.asarray(obs, dtype=np.float32)
        single = o.ndim == 1
        o = o[None, :] if single else o
        if self.normalisation is not None:
            o = self.normalisation.normalize_obs(o)
        action, _ = self.model.predict(o, deterministic=deterministic)
        return action[0] if single else action

    def make_env(self, **overrides: Any) -> gym.Env:
        """``gym.make`` of the training environment (options overridden by ``overrides``)."""
        return gym.make(self.env_id, **{**self.env_kwargs, **overrides})


def load_policy(folder: str | os.PathLike) -> LoadedPolicy:
    """Load a folder ``tiltbench train`` wrote, or a shipped agent by name.

    Args:
        folder: A run folder, or a name of :func:`shipped_policies` (``"pvtol-actuator-ppo"``).

    Raises:
        ValueError: for a folder without a trained model.
    """
    folder = policy_folder(folder)
    model, stats, run = load_agent(folder)
    return LoadedPolicy(model=model, normalisation=stats, env_id=run["env_id"],
                        env_kwargs=dict(run["env_kwargs"]), algo=run["algo"],
                        path=Path(folder))


def first_evaluation(folder: str | os.PathLike) -> tuple[str, int, dict[str, Any]]:
    """The first episode of a trained agent's final evaluation, to fly it again.

    Args:
        folder: A run folder or a shipped agent's name (as :func:`load_policy`).

    Returns:
        ``(scenario, seed, record)``: the first held-out scenario of ``metrics.json`` (or of
        the training distribution, for an agent trained on one scenario), its evaluation
        seed, and the agent's committed record of that episode (``return``,
        ``tracking_mse``, ``cross_coupling_mse``, ``terminated``).
    """
    import json

    from tiltbench.training.sb3 import EVAL_SEED_BASE

    metrics = json.loads((policy_folder(folder) / "metrics.json").read_text())
    ev = metrics["evaluation"]
    scenario = (ev["held_out"] or ev["training_distribution"])[0]
    return scenario, EVAL_SEED_BASE, metrics["per_scenario"]["agent"][
        f"{scenario}/{EVAL_SEED_BASE}"]
