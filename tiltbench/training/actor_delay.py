"""Critic burn-in for off-policy residual agents: the actor waits while the critics learn.

A residual agent starts at the classical loop (``train.zero_start``). SAC and TD3 then move
their actor along the critics' action gradient from the first gradient step, when the critics
are still fitting their random initialisation; on the quadrotor every such run left the
classical loop within 25k steps (``docs/agents.md``). Residual policy learning (Silver et al.,
2018, "Residual Policy Learning") trains the critic alone first. ``train.actor_delay: N``
does that: for the first ``N`` environment steps the actor's parameters (its mean, and its
log standard deviation under gSDE) take no gradient, so the agent keeps flying the classical
loop plus its exploration noise while the critics learn that loop's values; from step ``N``
on, the actor learns as usual. A resumed run past ``N`` starts unfrozen.
"""

from __future__ import annotations

from typing import Any

OFF_POLICY = ("sac", "td3")
"""Algorithms with a separate actor to hold."""


def check_actor_delay(value: Any, algo: str) -> int:
    """The validated ``train.actor_delay``: environment steps before the actor learns.

    Raises:
        ValueError: for a negative or non-integer value, or a delay on an algorithm that
            has no separate actor (PPO).
    """
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ValueError(f"actor_delay: need an integer >= 0 (environment steps), got {value!r}")
    if value and algo not in OFF_POLICY:
        raise ValueError(f"actor_delay: only {OFF_POLICY} have a separate actor, not {algo!r}")
    return value


def set_actor_learning(model: Any, on: bool) -> None:
    """Let the actor's parameters take gradients (``on``) or hold them (the critics still do).

    Raises:
        ValueError: for a model without an ``actor``.
    """
    actor = getattr(model, "actor", None)
    if actor is None:
        raise ValueError(f"model: a {type(model).__name__} has no actor to hold")
    for p in actor.parameters():
        p.requires_grad_(on)


def actor_delay_callback(steps: int) -> Any:
    """An SB3 callback that holds the actor until ``steps`` environment steps (see above)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class ActorDelay(BaseCallback):
        """Hold the actor for the first ``steps`` environment steps."""

        def __init__(self) -> None:
            super().__init__()
            self.held = False

        def _on_training_start(self) -> None:
            self.held = self.num_timesteps < steps
            set_actor_learning(self.model, not self.held)

        def _on_step(self) -> bool:
            if self.held and self.num_timesteps >= steps:
                self.held = False
                set_actor_learning(self.model, True)
            return True

        def _on_training_end(self) -> None:
            set_actor_learning(self.model, True)  # a saved model is never left frozen

    return ActorDelay()
