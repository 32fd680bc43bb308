"""Scenarios as data: reference profiles shared by RL episodes and classical closed loops.

A :class:`Scenario` is a set of piecewise-constant (or piecewise-linear) sequences, one per
reference channel, plus its duration. The same scenario drives an environment episode and
:func:`tiltbench.control.closed_loop.run_closed_loop`, so a policy and a classical controller
are measured on identical references. Each vehicle's named scenarios live in its profile
(``tiltbench/vehicles/*_profile.py``); this module holds the type and the random steps used
for training. It sits in the bottom layer so that every layer can read scenarios.
"""

from __future__ import annotations

import bisect
import functools
from dataclasses import dataclass, field, replace

import numpy as np


@dataclass(frozen=True)
class Scenario:
    """Piecewise-constant (or piecewise-linear) references.

    Attributes:
        name: Identifier.
        channels: Reference channel names (e.g. ``("theta", "psi")``), SI units (rad).
        times: Switching times per channel [s], each starting at 0.
        values: Reference value from each switching time on, per channel.
        duration: Episode length [s].
        commanded: Channels the scenario moves on purpose (the others should stay put: their
            error is cross-coupling, seed 000 Table 5).
        interpolation: ``"step"`` (hold each value until the next time) or ``"linear"``
            (ramp between the values, hold the last).
        vehicle_overrides: Vehicle parameters the scenario is flown with, as ``(name, value)``
            pairs (e.g. the rotors' height above the ground for a landing); every loop that
            flies the scenario builds its vehicle with them.
    """

    name: str
    channels: tuple[str, ...]
    times: tuple[tuple[float, ...], ...]
    values: tuple[tuple[float, ...], ...]
    duration: float
    commanded: tuple[str, ...] = field(default=())
    interpolation: str = "step"
    vehicle_overrides: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        if self.interpolation not in ("step", "linear"):
            raise ValueError(f"interpolation: expected 'step' or 'linear', got "
                             f"{self.interpolation!r}")
        if len(self.times) != len(self.channels) or len(self.values) != len(self.channels):
            raise ValueError("times, values: need one sequence per channel")
        for t, v in zip(self.times, self.values, strict=True):
            # plain Python: a few switching times each, and an env builds one per reset
            if len(t) != len(v) or not t or t[0] != 0.0 or \
                    not all(b > a for a, b in zip(t, t[1:], strict=False)):
                raise ValueError("times: each channel needs increasing times starting at 0")
        if not self.duration > 0:
            raise ValueError("duration: must be positive")

    def reference(self, t: float | np.ndarray) -> np.ndarray:
        """Reference at time(s) ``t``: shape ``(n_channels,)`` or ``(len(t), n_channels)``."""
        if type(t) is float and self.interpolation == "step":
            # one time, the loops' per-period call: a bisection of each channel's times (the
            # same index as searchsorted's), a tenth of the array path's cost
            return np.array([v[bisect.bisect_right(ts, t) - 1]
                             for ts, v in zip(self.times, self.values, strict=True)], float)
        ta = np.asarray(t, dtype=float)
        if self.interpolation == "linear":
            out = [np.interp(ta, ts, v) for ts, v in self._arrays]
        else:
            out = [v[np.searchsorted(ts, ta, side="right") - 1] for ts, v in self._arrays]
        return np.stack(out, axis=-1)

    @functools.cached_property
    def _arrays(self) -> list[tuple[np.ndarray, np.ndarray]]:
        return [(np.asarray(ts, dtype=float), np.asarray(v, dtype=float))
                for ts, v in zip(self.times, self.values, strict=True)]

    def truncated(self, duration: float) -> Scenario:
        """The same references, ending at ``duration`` [s] (a shorter run for quick checks)."""
        if not 0 < duration <= self.duration:
            raise ValueError(f"duration: must lie in (0, {self.duration}]")
        return replace(self, duration=float(duration))

    @property
    def commanded_mask(self) -> np.ndarray:
        """Boolean mask of the commanded channels."""
        return np.array([c in self.commanded for c in self.channels])

    def step_times(self, channel: str) -> list[tuple[float, float, float]]:
        """``(t_start, previous value, new value)`` of every step of a channel."""
        i = self.channels.index(channel)
        ts, vs = self.times[i], self.values[i]
        return [(ts[k], vs[k - 1], vs[k]) for k in range(1, len(ts))]


def random_steps(rng: np.random.Generator, channels: tuple[str, ...], limits: np.ndarray,
                 duration: float, mean_hold: float = 4.0,
                 hold_fraction: float = 0.0) -> Scenario:
    """Random step sequences for training: exponential hold times, uniform levels.

    With ``hold_fraction > 0`` each channel is, with that probability, held at 0 for the whole
    episode and not commanded (at least one channel stays commanded), so that the episode
    measures cross-coupling on it as the seeds' single-axis experiments do (seed 000 §3.1);
    with 0 every channel is commanded and no extra random number is drawn.

    Args:
        rng: Random generator (the env's ``np_random``).
        channels: Channel names.
        limits: Largest reference magnitude per channel (rad).
        duration: Length [s].
        mean_hold: Mean time between steps [s].
        hold_fraction: Probability that a channel is held instead of commanded.
    """
    if not 0.0 <= hold_fraction < 1.0:
        raise ValueError(f"hold_fraction: must lie in [0, 1), got {hold_fraction}")
    held = np.zeros(len(channels), dtype=bool)
    if hold_fraction > 0:
        held = rng.random(len(channels)) < hold_fraction
        if held.all():
            held[rng.integers(len(channels))] = False
    times, values = [], []
    for lim, hold in zip(np.asarray(limits, dtype=float), held, strict=True):
        ts = [0.0]
        if hold:
            times.append((0.0,))
            values.append((0.0,))
            continue
        while True:
            nxt = ts[-1] + rng.exponential(mean_hold) + 0.5
            if nxt >= duration:
                break
            ts.append(float(nxt))
        times.append(tuple(ts))
        values.append(tuple(rng.uniform(-lim, lim, len(ts)).tolist()))
    commanded = tuple(c for c, h in zip(channels, held, strict=True) if not h)
    return Scenario("random_steps", tuple(channels), tuple(times), tuple(values), duration,
                    commanded=commanded)


def sinusoid(name: str, channels: tuple[str, ...], channel: str, amplitude: float,
             frequency: float, duration: float, start: float = 1.0,
             sample: float = 0.05) -> Scenario:
    """One channel follows ``amplitude · sin(2π f (t − start))`` from ``start``; others held at 0.

    Sampled every ``sample`` seconds and interpolated linearly (a piecewise-linear reference),
    so that every loop sees the same curve.

    Args:
        name: Scenario name.
        channels: The environment's reference channels.
        channel: The one that moves (commanded); the others are held (cross-coupling).
        amplitude: Peak reference [rad or m].
        frequency: [Hz].
        duration: Scenario length [s].
        start: Time the motion starts [s].
        sample: Interpolation step [s].
    """
    t = np.arange(start, duration + 1e-9, sample)
    values = amplitude * np.sin(2 * np.pi * frequency * (t - start))
    times, vals = [], []
    for ch in channels:
        if ch == channel:
            times.append((0.0, *map(float, t)))
            vals.append((0.0, *map(float, values)))
        else:
            times.append((0.0,))
            vals.append((0.0,))
    return Scenario(name, tuple(channels), tuple(times), tuple(vals), duration,
                    commanded=(channel,), interpolation="linear")
