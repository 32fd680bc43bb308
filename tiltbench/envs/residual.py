"""The classical loop as environment actions, and the residual action mode built on it.

:class:`ClassicalLoop` is the vehicle's classical controller (the profile's: PID of seed 000,
INDI of seed 001, the tiltrotor's attitude PID) evaluated on what the flight stack measures
(:attr:`~tiltbench.control.flight.Flight.x_measured`), its pseudo-control demand expressed as
the action of the environment's mode:

* pseudo mode: ``(v − v_trim) / pseudo_scale``, clipped to ``[-1, 1]`` (the environment's
  allocator then allocates it);
* actuator mode: the demand allocated by the loop's own allocator through the environment's
  flight step (``dt``, rate limits, INDI measurement, a known fault), as the action that
  commands it.

It is the one implementation of "the classical loop inside an environment": the baseline
policy of :func:`~tiltbench.eval.policies.classical_policy` and the base of the residual mode
both call it, so a residual agent's zero action flies exactly the baseline.

:class:`ResidualLoop` is ``action_mode="residual"`` (``docs/agents.md``): the classical loop
flies and the agent adds a bounded correction ``s ⊙ a``, where ``s`` is ``residual_scale``
as a fraction of the action range. In pseudo-control units (``residual_space="pseudo"``) the
correction is ``Δv = s ⊙ pseudo_scale ⊙ a`` [N, N m], added to the classical demand as the
controller asked for it (not clipped to the action range: a large manoeuvre asks for more
than ``pseudo_scale``) before the allocator, which enforces bounds, rates and faults; the
zero action is then the benchmark's classical loop in every manoeuvre. In actuator units
(``residual_space="actuator"``) it is ``Δu = s ⊙ half-travel ⊙ a`` [rad/s, rad, N] after the
loop's allocator, ``a_env = clip(a_classical + s ⊙ a, −1, 1)``. The observation ends with the
classical action the agent corrects (clipped to ``[-1, 1]``).

With ``residual_channels="commanded"`` (pseudo space) the correction of each entry is kept
only where the episode commands the channel that entry acts on (the profile's
``EnvProfile.channel_pseudo``) and is zero on the held channels, whose demand stays the
classical loop's: a residual agent then cannot buy tracking with cross-coupling
(``docs/agents.md``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tiltbench.allocators import make_allocator
from tiltbench.control.registry import classical_controller

RESIDUAL_SPACES = ("pseudo", "actuator")
"""Where a residual agent's correction is added: before or after the allocator."""

RESIDUAL_CHANNELS = ("all", "commanded")
"""Which pseudo-control entries a pseudo-space correction may move: all of them, or only
those of the channels the episode commands (the held channels fly the classical loop's
demand)."""

DEFAULT_RESIDUAL_SCALE = 0.1
"""Residual authority: a tenth of the action range (of the pseudo-control scale, or of the
half-travel of each actuator)."""


class ClassicalLoop:
    """The classical controller of every instance of an environment core, as actions.

    Args:
        core: The :class:`~tiltbench.envs.core.VehicleEnvCore` it flies.
        allocator: Allocator of the actuator mode (default the profile's pseudo-mode one).
    """

    def __init__(self, core: Any, allocator: str | None = None) -> None:
        self.mode = core.action_mode
        self.controllers = [classical_controller(core.vehicle, core.dt)
                            for _ in range(core.batch)]
        self.allocators = ([make_allocator(allocator or core.spec.default_allocator,
                                           core.vehicle) for _ in range(core.batch)]
                           if self.mode == "actuator" else [])

    def reset(self, i: int) -> None:
        """Forget instance ``i``'s controller and allocator state (a new episode)."""
        self.controllers[i].reset()
        if self.allocators:
            self.allocators[i].reset()

    def action(self, core: Any, i: int, references: np.ndarray) -> np.ndarray:
        """The classical action of instance ``i`` now, ``(n_action,)`` float32 in ``[-1, 1]``.

        Calls the controller once (its integrators advance): once per agent step.

        Args:
            core: The environment core.
            i: The instance.
            references: Its references now, ``(n_channels,)`` (``core.references()[i]``).
        """
        return np.clip(self.demand(core, i, references), -1.0, 1.0).astype(np.float32)

    def demand(self, core: Any, i: int, references: np.ndarray) -> np.ndarray:
        """:meth:`action` before the clip to the action range, ``(n_action,)`` float32.

        In pseudo mode a large manoeuvre asks the controller for more than ``pseudo_scale``;
        the residual mode flies that demand (the allocator enforces the bounds), so that its
        zero action flies the classical loop of the benchmark even there.
        """
        seen = core.flight.x_measured[i:i + 1]
        v = np.asarray(self.controllers[i](seen, references[None, :]))[0]
        if self.mode == "pseudo":  # rounded as a float32 action is, so that the zero
            offset = 0.0 if core.v_offset is None else core.v_offset  # correction flies
            return ((v - offset) / core.pseudo_scale).astype(np.float32)  # the baseline
        u = core.flight.allocate(i, self.allocators[i], v).u
        return core.actuator_action(u)


class ResidualLoop:
    """The residual action mode of an environment core (module docstring).

    Args:
        core: The core, built in the mode of ``residual_space``.
        scale: ``residual_scale``: a number or one per action entry, in ``(0, 1]``, the
            fraction of the action range the agent may add.
        allocator: Allocator of the classical loop in actuator space.
        channels: ``residual_channels``, one of :data:`RESIDUAL_CHANNELS`.

    Raises:
        ValueError: naming ``residual_scale`` for a scale outside ``(0, 1]`` or of the wrong
            length; naming ``residual_channels`` for ``"commanded"`` in actuator space or on
            a profile without ``channel_pseudo``.
    """

    def __init__(self, core: Any, scale: Any = DEFAULT_RESIDUAL_SCALE,
                 allocator: str | None = None, channels: str = "all") -> None:
        n = core.n_action
        try:
            s = np.broadcast_to(np.asarray(scale, dtype=float), (n,)).copy()
        except (ValueError, TypeError):
            raise ValueError(f"residual_scale: expected a number or {n} numbers, got "
                             f"{scale!r}") from None
        if not np.all(np.isfinite(s) & (s > 0) & (s <= 1)):
            raise ValueError(f"residual_scale: each entry must lie in (0, 1], got {scale!r}")
        self.scale = s
        self.loop = ClassicalLoop(core, allocator)
        self.pseudo = core.action_mode == "pseudo"
        self.gated = _commanded_entries(core, channels, self.pseudo)
        self.base = np.zeros((core.batch, n))  # the classical demands (pseudo: unclipped)
        self.last = np.zeros((core.batch, n))  # the core's action of the last step
        self._fresh = np.zeros(core.batch, dtype=bool)

    def reset(self, i: int) -> None:
        """A new episode for instance ``i``."""
        self.loop.reset(i)
        self._fresh[i] = False

    def classical(self, core: Any) -> np.ndarray:
        """The classical actions of the coming step as observed: ``(batch, n_action)`` in ±1.

        float32, clipped to the action range. Each instance's controller runs once per agent
        step, whichever of the observation or the step asks first.
        """
        return np.clip(self._demands(core), -1.0, 1.0).astype(np.float32)

    def _demands(self, core: Any) -> np.ndarray:
        stale = np.flatnonzero(~self._fresh)
        if len(stale):
            references = core.references()  # every instance's, looked up once
            for i in stale:
                self.base[i] = self.loop.demand(core, int(i), references[i])
            self._fresh[stale] = True
        return self.base

    def command(self, core: Any, action: np.ndarray) -> np.ndarray:
        """The action of the core's mode for agent actions ``(batch, n_action)`` in [-1, 1].

        Pseudo space: the classical demand plus the correction, not clipped (the allocator
        holds the bounds; a pseudo-mode action beyond ±1 is a demand beyond
        ``pseudo_scale``); actuator space: clipped to the actuator range.
        """
        correction = self.scale * action
        if self.gated is not None:  # only the entries of the commanded channels
            gate = np.zeros_like(correction)
            gate[:, self.gated] = core.commanded_channels
            correction = correction * gate
        total = self._demands(core) + correction
        self.last = total if self.pseudo else np.clip(total, -1.0, 1.0)
        self._fresh[:] = False  # the step moves every instance on
        return self.last


def _commanded_entries(core: Any, channels: str, pseudo: bool) -> np.ndarray | None:
    """The pseudo-control entry of each channel where only commanded ones are corrected.

    ``channels`` is one of :data:`RESIDUAL_CHANNELS` (:class:`~tiltbench.envs.config.EnvConfig`
    checks it).
    """
    if channels == "all":
        return None
    if not pseudo:
        raise ValueError("residual_channels: 'commanded' needs residual_space='pseudo' (an "
                         "actuator correction moves every channel)")
    entries = core.spec.channel_pseudo
    if entries is None:
        raise ValueError(f"residual_channels: the {core.vehicle.name} profile does not say "
                         f"which pseudo-control acts on each channel (channel_pseudo)")
    return np.asarray(entries, dtype=np.int64)
