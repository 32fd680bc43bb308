"""CAPS smoothness regularisation of a policy (Mysore et al. 2021), for PPO and SAC.

CAPS adds to the policy loss a temporal term ``λ_T ‖π(s_t) − π(s_{t+1})‖²`` (consecutive
states should get close actions) and a spatial term ``λ_S ‖π(s) − π(s̃)‖²`` with
``s̃ ~ N(s, σ²)`` (nearby states should get close actions), where ``π`` is the policy's
deterministic action (PPO: the Gaussian's mean; SAC/TD3: the actor's action).

It is installed by wrapping the policy's optimizer (:class:`CAPSOptimizer`): each optimiser
step of the algorithm first adds the gradient of the CAPS terms, evaluated on a batch of
consecutive state pairs drawn from the algorithm's own buffer (PPO's rollout, without pairs
that straddle an episode start; SAC's replay, without terminal transitions), then takes the
step. The algorithm's own loss and training loop are untouched. Observations in the buffers
are the normalised ones (``VecNormalize``), so ``σ`` is in normalised units. The terms'
values are logged as ``train/caps_temporal`` and ``train/caps_spatial``.

``tiltbench train --smoothness λ_T,λ_S`` or the config's ``train: {caps: {temporal: λ_T,
spatial: λ_S, sigma: σ, batch: n}}`` turn it on.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # torch is imported on use: the core install has none
    import torch

DEFAULTS = {"temporal": 0.0, "spatial": 0.0, "sigma": 0.05, "batch": 256}
"""CAPS options: the weights λ_T and λ_S, the spatial noise σ and the pairs per step."""


def caps_options(options: dict[str, Any] | None) -> dict[str, float] | None:
    """Validated CAPS options (defaults filled in), or None when both weights are 0.

    Raises:
        ValueError: naming ``caps`` for an unknown key or a negative or non-finite value.
    """
    if not options:
        return None
    unknown = set(options) - set(DEFAULTS)
    if unknown:
        raise ValueError(f"caps: unknown option(s) {sorted(unknown)}; valid: {sorted(DEFAULTS)}")
    out = {**DEFAULTS, **options}
    for k, v in out.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v < 0:
            raise ValueError(f"caps: {k} must be a non-negative number, got {v!r}")
    if out["batch"] < 1 or out["sigma"] <= 0:
        raise ValueError("caps: batch must be at least 1 and sigma positive")
    return out if out["temporal"] > 0 or out["spatial"] > 0 else None


class CAPSOptimizer:
    """An optimizer that adds the CAPS gradient before each step of the one it wraps.

    Args:
        inner: The policy's (or actor's) optimizer.
        action: ``action(obs) -> (B, n_a)`` the deterministic action, differentiable.
        pairs: ``pairs() -> (s_t, s_{t+1})`` tensors ``(B, n_obs)``, or None when the buffer
            has none yet.
        options: :func:`caps_options`.
        record: ``record(key, value)`` for the logger (optional).
    """

    def __init__(self, inner: torch.optim.Optimizer, action: Callable[[torch.Tensor], Any],
                 pairs: Callable[[], tuple[torch.Tensor, torch.Tensor] | None],
                 options: dict[str, float],
                 record: Callable[[str, float], None] | None = None) -> None:
        self.inner = inner
        self.action = action
        self.pairs = pairs
        self.options = options
        self.record = record
        self.last: dict[str, float] = {}

    # what SB3 reads or sets on an optimizer
    @property
    def param_groups(self) -> list[dict[str, Any]]:
        return self.inner.param_groups

    @property
    def state(self) -> Any:
        return self.inner.state

    def zero_grad(self, set_to_none: bool = True) -> None:
        self.inner.zero_grad(set_to_none=set_to_none)

    def state_dict(self) -> dict[str, Any]:
        return self.inner.state_dict()

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.inner.load_state_dict(state)

    def caps_loss(self) -> torch.Tensor | None:
        """``λ_T · temporal + λ_S · spatial`` on a fresh batch of pairs (None without pairs)."""
        batch = self.pairs()
        if batch is None:
            return None
        s, s_next = batch
        opt = self.options
        a = self.action(s)
        temporal = ((a - self.action(s_next)) ** 2).sum(dim=1).mean()
        import torch

        noisy = s + opt["sigma"] * torch.randn_like(s)
        spatial = ((a - self.action(noisy)) ** 2).sum(dim=1).mean()
        self.last = {"caps_temporal": float(temporal.detach()),
                     "caps_spatial": float(spatial.detach())}
        if self.record is not None:
            for k, v in self.last.items():
                self.record(f"train/{k}", v)
        return opt["temporal"] * temporal + opt["spatial"] * spatial

    def step(self, closure: Any = None) -> Any:
        loss = self.caps_loss()
        if loss is not None:
            loss.backward()  # adds to the gradient the algorithm's loss left
        return self.inner.step(closure)


def _rollout_pairs(model: Any, n: int) -> Callable[[], tuple[torch.Tensor, torch.Tensor] | None]:
    rng = np.random.default_rng(0)

    def pairs() -> tuple[torch.Tensor, torch.Tensor] | None:
        import torch

        buf = model.rollout_buffer
        obs = buf.observations  # (n_steps, n_envs, n_obs) until get() flattens it env-major
        if obs.ndim == 2:
            obs = obs.reshape(buf.n_envs, buf.buffer_size, -1).swapaxes(0, 1)
        if obs.shape[0] < 2:
            return None
        starts = np.asarray(buf.episode_starts)
        t = rng.integers(0, obs.shape[0] - 1, n)
        e = rng.integers(0, obs.shape[1], n)
        keep = starts[t + 1, e] == 0  # s_{t+1} is the same episode's next state
        if not keep.any():
            return None
        t, e = t[keep], e[keep]
        dev = model.device
        return (torch.as_tensor(obs[t, e], dtype=torch.float32, device=dev),
                torch.as_tensor(obs[t + 1, e], dtype=torch.float32, device=dev))

    return pairs


def _replay_pairs(model: Any, n: int) -> Callable[[], tuple[torch.Tensor, torch.Tensor] | None]:
    def pairs() -> tuple[torch.Tensor, torch.Tensor] | None:
        buf = model.replay_buffer
        if buf is None or buf.size() < 2:
            return None
        data = buf.sample(n, env=model._vec_normalize_env)
        keep = data.dones.flatten() == 0
        if not bool(keep.any()):
            return None
        return data.observations[keep].float(), data.next_observations[keep].float()

    return pairs


def install_caps(model: Any, options: dict[str, float]) -> CAPSOptimizer:
    """Wrap ``model``'s policy (PPO) or actor (SAC, TD3) optimizer with CAPS.

    Raises:
        ValueError: for an algorithm without one of those.
    """
    n = int(options["batch"])

    def log(key: str, value: float) -> None:
        if getattr(model, "_logger", None) is not None:  # set once learning starts
            model.logger.record(key, value)

    if hasattr(model, "rollout_buffer") and hasattr(model.policy, "get_distribution"):
        policy = model.policy

        def action(obs: torch.Tensor) -> torch.Tensor:
            return policy.get_distribution(obs).distribution.mean

        wrapped = CAPSOptimizer(policy.optimizer, action, _rollout_pairs(model, n), options,
                                log)
        policy.optimizer = wrapped
        return wrapped
    actor = getattr(model, "actor", None)
    if actor is None or not hasattr(model, "replay_buffer"):
        raise ValueError(f"caps: {type(model).__name__} has no policy or actor optimizer")

    # SAC's actor samples unless told otherwise; TD3's is deterministic and takes no flag
    stochastic = "deterministic" in actor.forward.__code__.co_varnames

    def actor_action(obs: torch.Tensor) -> torch.Tensor:
        return actor(obs, deterministic=True) if stochastic else actor(obs)

    wrapped = CAPSOptimizer(actor.optimizer, actor_action, _replay_pairs(model, n), options,
                            log)
    actor.optimizer = wrapped
    return wrapped
