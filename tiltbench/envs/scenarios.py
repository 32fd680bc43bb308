"""Scenarios as data: reference profiles shared by RL episodes and classical closed loops.

A :class:`Scenario` is a set of piecewise-constant step sequences, one per reference channel,
plus its duration. The same scenario drives an environment episode and
:func:`tiltbench.control.closed_loop.run_closed_loop`, so a policy and a classical controller
are measured on identical references.
"""

from __future__ import annotations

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
    """

    name: str
    channels: tuple[str, ...]
    times: tuple[tuple[float, ...], ...]
    values: tuple[tuple[float, ...], ...]
    duration: float
    commanded: tuple[str, ...] = field(default=())
    interpolation: str = "step"

    def __post_init__(self) -> None:
        if self.interpolation not in ("step", "linear"):
            raise ValueError(f"interpolation: expected 'step' or 'linear', got "
                             f"{self.interpolation!r}")
        if len(self.times) != len(self.channels) or len(self.values) != len(self.channels):
            raise ValueError("times, values: need one sequence per channel")
        for t, v in zip(self.times, self.values, strict=True):
            if len(t) != len(v) or not t or t[0] != 0.0 or np.any(np.diff(t) <= 0):
                raise ValueError("times: each channel needs increasing times starting at 0")
        if not self.duration > 0:
            raise ValueError("duration: must be positive")

    def reference(self, t: float | np.ndarray) -> np.ndarray:
        """Reference at time(s) ``t``: shape ``(n_channels,)`` or ``(len(t), n_channels)``."""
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


def pvtol_pitch_steps(amplitude_deg: float = 20.0, hold: float = 20.0) -> Scenario:
    """Seed 000 §3.1 pitch-varying case: θ steps 0 → +A → −A → 0, ψ held at 0."""
    a = np.radians(amplitude_deg)
    return Scenario("pitch_steps", ("theta", "psi"),
                    ((0.0, 2.0, 2.0 + hold, 2.0 + 2 * hold), (0.0,)),
                    ((0.0, a, -a, 0.0), (0.0,)), 2.0 + 3 * hold, commanded=("theta",))


def pvtol_yaw_steps(amplitude_deg: float = 20.0, hold: float = 20.0) -> Scenario:
    """Seed 000 §3.1 yaw-varying case: ψ steps 0 → +A → −A → 0, θ held at 0."""
    a = np.radians(amplitude_deg)
    return Scenario("yaw_steps", ("theta", "psi"),
                    ((0.0,), (0.0, 2.0, 2.0 + hold, 2.0 + 2 * hold)),
                    ((0.0,), (0.0, a, -a, 0.0)), 2.0 + 3 * hold, commanded=("psi",))


def random_steps(rng: np.random.Generator, channels: tuple[str, ...], limits: np.ndarray,
                 duration: float, mean_hold: float = 4.0) -> Scenario:
    """Random step sequences for training: exponential hold times, uniform levels.

    Args:
        rng: Random generator (the env's ``np_random``).
        channels: Channel names.
        limits: Largest reference magnitude per channel (rad).
        duration: Length [s].
        mean_hold: Mean time between steps [s].
    """
    times, values = [], []
    for lim in np.asarray(limits, dtype=float):
        ts = [0.0]
        while True:
            nxt = ts[-1] + rng.exponential(mean_hold) + 0.5
            if nxt >= duration:
                break
            ts.append(float(nxt))
        times.append(tuple(ts))
        values.append(tuple(float(v) for v in rng.uniform(-lim, lim, len(ts))))
    return Scenario("random_steps", tuple(channels), tuple(times), tuple(values), duration,
                    commanded=tuple(channels))


def quadplane_manoeuvre(attitude_deg: float = 20.0, altitude_step: float = 1.0,
                        position_step: float = 1.0) -> Scenario:
    """Seed 001 §4.4: roll and pitch to 20°, then an altitude and a position step.

    Hover 2 s; roll and pitch commanded to ``attitude_deg`` at 2 s and held; at 8 s a climb of
    ``altitude_step`` [m] and a step of ``position_step`` [m] north and east; 18 s in all.
    """
    a = np.radians(attitude_deg)
    return Scenario(
        "quadplane_manoeuvre", ("x", "y", "z", "phi", "theta", "psi"),
        ((0.0, 8.0), (0.0, 8.0), (0.0, 8.0), (0.0, 2.0), (0.0, 2.0), (0.0,)),
        ((0.0, position_step), (0.0, position_step), (0.0, -altitude_step), (0.0, a), (0.0, a),
         (0.0,)),
        18.0, commanded=("x", "y", "z", "phi", "theta"))


def tiltrotor_transition(hover: float = 5.0, transition: float = 35.0, level: float = 10.0,
                         climb: float = 40.0, airspeed: float = 34.0,
                         pitch_max_deg: float = 10.0, pitch_level_deg: float = 2.1) -> Scenario:
    """Seed 002 §V.B: hover, inclined take-off through transitions I–III, level flight.

    Hover ``hover`` s at 0 m; then, over ``transition`` s, climb to ``climb`` m while the
    airspeed ramps to ``airspeed`` m/s; then level flight for ``level`` s (the seed: 5 s,
    35 s, 40 m, 33 m/s; 34 m/s here so that the run ends inside Table 3's "level flight,
    airspeed > 33 m/s"). Pitch goes to ``pitch_max_deg`` at the start of the transition and
    falls back to ``pitch_level_deg`` (the model's level trim at 34 m/s, 2.1°; the seed's
    Fig. 15 shows 10° falling to 2°) as the airspeed grows. Roll and yaw stay 0. The main-rotor
    tilt is not a reference: the outer loop (:class:`~tiltbench.control.tiltrotor.
    TransitionOuterLoop`) turns it with the thrust direction it needs.

    Channels ``("phi", "theta", "psi", "z", "vx")`` (rad, rad, rad, m down, m/s north), linear
    interpolation.
    """
    t1, t2 = hover, hover + transition
    pmax, plev = np.radians(pitch_max_deg), np.radians(pitch_level_deg)
    return Scenario(
        "tiltrotor_transition", ("phi", "theta", "psi", "z", "vx"),
        ((0.0,), (0.0, t1, t1 + 1.0, t1 + 0.6 * transition, t2), (0.0,), (0.0, t1, t2),
         (0.0, t1, t2)),
        ((0.0,), (0.0, 0.0, pmax, plev, plev), (0.0,), (0.0, 0.0, -climb),
         (0.0, 0.0, airspeed)),
        t2 + level, commanded=("theta", "z", "vx"), interpolation="linear")


PVTOL_SCENARIOS = {"pitch_steps": pvtol_pitch_steps, "yaw_steps": pvtol_yaw_steps}
"""Named PVTOL scenarios (seed 000 §3.1)."""
