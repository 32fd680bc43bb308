"""Reward terms as declared data: a name, a default weight, a cost function and its doc.

Every environment's reward is ``r = −Σ_k w_k c_k``, one cost ``c_k ≥ 0`` per declared term
(except ``alive``, a bonus written as the cost −1 per period in the envelope),
each reported in ``info["reward_<name>"]`` as ``−w_k c_k`` (so the reported terms sum to the
reward). A term's cost is a function of the step's :class:`StepSignals`, computed once per step
for the whole batch. Adding a term is one :class:`RewardTerm` in :data:`REWARD_TERMS` plus its
test; the environments' ``reward_weights`` option, ``info`` and the table in
``docs/architecture.md`` follow from the declaration.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass
class StepSignals:
    """What a reward term may read after a step (``B`` instances).

    Attributes:
        tracking: ``Σ_commanded (e / scale)²`` per instance, ``(B,)``; ``e`` = reference −
            measured, ``scale`` the profile's error scale (a non-finite error counts as 1e3).
        cross_coupling: The same over the channels the scenario does not command (seed 000
            Table 5), ``(B,)``.
        effort: ``mean_j ((u_cmd − u_trim) / half-travel)²``, ``(B,)``.
        terminated: Left the envelope or the state is not finite, ``(B,)`` bool.
        steps_left: Control periods left in the episode, ``(B,)``.
        x: States after the step, ``(B, n_x)``.
        command: Actuator commands of the step, ``(B, n_u)``.
        error: ``e / scale`` per channel, ``(B, n_ch)`` (the step kernel has zeroed a
            non-finite state by then: it terminates).
        commanded: The channels each scenario commands, ``(B, n_ch)`` bool.
        command_rate: ``mean_j ((u_cmd − u_cmd,prev) / half-travel)²``, the change of the
            actuator commands since the last period, ``(B,)`` (the previous command of a new
            episode is the trim).
    """

    tracking: np.ndarray
    cross_coupling: np.ndarray
    effort: np.ndarray
    terminated: np.ndarray
    steps_left: np.ndarray
    x: np.ndarray
    command: np.ndarray
    error: np.ndarray | None = None
    commanded: np.ndarray | None = None
    command_rate: np.ndarray | None = None


@dataclass(frozen=True)
class RewardTerm:
    """One declared reward term.

    Attributes:
        name: Identifier (``info["reward_<name>"]``, ``reward_weights[name]``).
        weight: Default weight.
        cost: ``cost(signals) -> (B,)`` non-negative cost.
        doc: One line for the documentation.
        signal: The :data:`KERNEL_SIGNALS` column this cost equals, if any: the environment
            core then takes it from its compiled step kernel instead of calling ``cost``
            (same value, tested), which keeps the single-env step fast.
    """

    name: str
    weight: float
    cost: Callable[[StepSignals], np.ndarray]
    doc: str
    signal: str | None = None


KERNEL_SIGNALS = ("tracking", "cross_coupling", "effort", "termination")
"""Columns the environment core's step kernel computes for every instance: the first three as
in :class:`StepSignals`, ``termination`` = the steps left when terminated, else 0."""


def termination_cost(s: StepSignals) -> np.ndarray:
    """The steps left in the episode where an instance left the envelope, else 0."""
    return np.where(s.terminated, s.steps_left, 0).astype(float)


def alive_cost(s: StepSignals) -> np.ndarray:
    """−1 for each instance still in the envelope (a bonus once weighted), else 0.

    A named function, not a lambda: environments holding it must pickle.
    """
    return -(~np.asarray(s.terminated, bool)).astype(float)


def tracking_log_cost(s: StepSignals) -> np.ndarray:
    """``log(1 + tracking)``: the tracking cost for small errors, a few units over the envelope.

    With an ``alive`` bonus above its largest value inside the envelope, staying in the
    envelope always pays better than leaving it, however far the vehicle has drifted (the
    quadratic ``tracking`` cost of a quad-plane 10 m off its reference is 100 per period, so
    agents paid by it learned to end their episodes early).
    """
    return np.log1p(np.asarray(s.tracking, dtype=float))


def cross_coupling_log_cost(s: StepSignals) -> np.ndarray:
    """``log(1 + cross_coupling)``: :func:`tracking_log_cost` for the held channels."""
    return np.log1p(np.asarray(s.cross_coupling, dtype=float))


def _distance(s: StepSignals, commanded: bool) -> np.ndarray:
    if s.error is None or s.commanded is None:
        raise ValueError("signals: the distance terms need the per-channel error and mask")
    mask = s.commanded if commanded else ~s.commanded
    return np.sum(np.where(mask, np.log1p(np.abs(s.error)), 0.0), axis=1)


def tracking_distance_cost(s: StepSignals) -> np.ndarray:
    """``Σ_commanded log(1 + |e / scale|)``, per channel.

    Linear in each channel's error near the reference, where the quadratic costs (and
    :func:`tracking_log_cost`) flatten out: measured on the quad-plane, agents paid by
    ``log(1 + tracking)`` settled 7–8° of roll or pitch off their references. Logarithmic far
    from it, so bounded like ``tracking_log`` (below 4 per channel over the quad-plane's
    envelope). Per channel, because a norm's gradient on one channel fades while another
    channel's error is large (a yaw off by half a turn).
    """
    return _distance(s, True)


def cross_coupling_distance_cost(s: StepSignals) -> np.ndarray:
    """``Σ_held log(1 + |e / scale|)``: :func:`tracking_distance_cost` for the held channels."""
    return _distance(s, False)


def action_rate_cost(s: StepSignals) -> np.ndarray:
    """``mean_j (Δu_cmd,j / half-travel_j)²``: what the commands moved since the last period.

    The action-rate cost of smooth-policy training (``docs/environments.md``): a policy free
    to saturate learns bang-bang commands; this term makes every change of command cost, in
    every action mode (in the pseudo mode through the allocator's answer).
    """
    if s.command_rate is None:
        raise ValueError("signals: the action_rate term needs the command rate")
    return np.asarray(s.command_rate, dtype=float)


REWARD_TERMS: tuple[RewardTerm, ...] = (
    RewardTerm("tracking", 1.0, lambda s: s.tracking,
               "squared error on the commanded channels, in error scales", "tracking"),
    RewardTerm("cross_coupling", 1.0, lambda s: s.cross_coupling,
               "squared error on the channels the scenario holds (seed 000 Table 5)",
               "cross_coupling"),
    RewardTerm("effort", 0.01, lambda s: s.effort,
               "mean squared actuator command away from the trim, in half-travels", "effort"),
    RewardTerm("termination", 4.0, termination_cost,
               "on leaving the envelope: the steps left in the episode, weighted by at "
               "least the tracking cost of hovering with every channel at its largest random "
               "step (termination_weight), so that crashing never pays better than flying "
               "badly", "termination"),
    RewardTerm("tracking_log", 0.0, tracking_log_cost,
               "log(1 + the tracking cost): the same for small errors, bounded by a few units "
               "over the envelope (off by default; with an alive bonus above its bound, staying "
               "in the envelope always pays)"),
    RewardTerm("cross_coupling_log", 0.0, cross_coupling_log_cost,
               "log(1 + the cross-coupling cost), as tracking_log for the held channels "
               "(off by default)"),
    RewardTerm("tracking_distance", 0.0, tracking_distance_cost,
               "Σ log(1 + |scaled error|) over the commanded channels: linear near the "
               "reference, so the last degree still pays, logarithmic far from it (off by "
               "default)"),
    RewardTerm("cross_coupling_distance", 0.0, cross_coupling_distance_cost,
               "the same on the held channels (off by default)"),
    RewardTerm("alive", 0.0, alive_cost,
               "a bonus per period spent in the envelope (the cost −1; off by default): with "
               "termination 0 it replaces the lump paid on leaving by the bonuses lost, the "
               "healthy reward of Gymnasium's locomotion tasks"),
    RewardTerm("action_rate", 0.0, action_rate_cost,
               "mean squared change of the actuator commands since the last period, in "
               "half-travels: smooth commands (off by default)"),
)
"""The reward terms of every environment, in ``info`` order."""


def termination_weight(random_limits: Any, error_scale: Any) -> float:
    """Default weight of the termination term for an environment.

    The declared 4 (a sustained error of two error scales on one channel), or, where more,
    ``Σ_c (limit_c / scale_c)²``: the tracking cost per step of hovering while every channel
    holds its largest random step. Below that an agent that cannot yet track earns more by
    leaving the envelope than by staying (measured on the quad-plane, whose hover costs 29
    per step against a termination weight of 4: its agents learned to crash).

    Args:
        random_limits: Largest random-step reference per channel, ``(n_ch,)``.
        error_scale: Error per channel that costs 1, ``(n_ch,)``.
    """
    ratio = np.asarray(random_limits, dtype=float) / np.asarray(error_scale, dtype=float)
    declared = next(t.weight for t in REWARD_TERMS if t.name == "termination")
    return max(declared, float(np.sum(ratio ** 2)))


def resolve_weights(weights: Any = None, termination_penalty: float | None = None,
                    defaults: Mapping[str, float] | None = None) -> dict[str, float]:
    """Weights per declared term from the environments' options.

    Args:
        weights: None (the defaults), a mapping ``name → weight`` (others keep their
            default), or a sequence of weights in declaration order (the first ones).
        termination_penalty: Weight of ``termination`` (kept for the option of that name).
        defaults: The environment's defaults where they differ from the declared weights
            (e.g. :func:`termination_weight`).

    Raises:
        ValueError: for an unknown term, too many weights, or a negative or non-finite weight.
    """
    out = {t.name: t.weight for t in REWARD_TERMS}
    out.update(defaults or {})
    if isinstance(weights, Mapping):
        unknown = sorted(set(weights) - set(out))
        if unknown:
            raise ValueError(f"reward_weights: unknown term(s) {unknown}; terms are {list(out)}")
        out.update({k: float(v) for k, v in weights.items()})
    elif weights is not None:
        seq = [float(w) for w in weights]
        if len(seq) > len(out):
            raise ValueError(f"reward_weights: {len(seq)} weights for {len(out)} terms")
        out.update(dict(zip(out, seq, strict=False)))
    if termination_penalty is not None:
        out["termination"] = float(termination_penalty)
    for k, w in out.items():
        if not (np.isfinite(w) and w >= 0):
            name = "termination_penalty" if k == "termination" else "reward_weights"
            raise ValueError(f"{name}: the weight of {k!r} must be finite and non-negative")
    return out
