"""The compiled kernels of one environment period, and the constants they read.

A period is one compiled call, :func:`fly_period`: the actuator-mode commands,
:func:`~tiltbench.control.flight.advance_flight` (faults, actuator model, servos, RK4 in the
wind, sensors), the references, the reward signals, termination and, for a single env, the
observation. A period reads about twenty arrays and numbers that stay the same between
resets, besides the flight's own (:data:`~tiltbench.control.flight.FLIGHT`); those travel in
one :data:`PERIOD` record
(:mod:`tiltbench.records`: declared once, built by name after each reset); only the
period's fresh arrays are passed one by one.
"""

from __future__ import annotations

import numba
import numpy as np
from numba.experimental import structref

from tiltbench.control.flight import FLIGHT, advance_flight
from tiltbench.records import Record, RecordType


@numba.njit(cache=True)
def lookup_references(times, values, t, linear, out):  # pragma: no cover
    """Reference lookup, ``out[b, c]`` at ``t[b]``.

    The value of the last switch at or before ``t[b]``, or where ``linear[b]`` the ramp
    between it and the next (as ``Scenario.reference``).
    """
    nb, nc, nk = times.shape
    for b in range(nb):
        for c in range(nc):
            k = 0
            while k + 1 < nk and times[b, c, k + 1] <= t[b] + 1e-12:
                k += 1
            out[b, c] = values[b, c, k]
            if linear[b] and k + 1 < nk and np.isfinite(times[b, c, k + 1]):
                t0, t1 = times[b, c, k], times[b, c, k + 1]
                w = (t[b] - t0) / (t1 - t0)
                if w > 0.0:
                    out[b, c] = values[b, c, k] + w * (values[b, c, k + 1] - values[b, c, k])


@numba.njit(cache=True)
def post_step(k, x, cmd, ref, signals, weighted, reward, terminated, truncated
              ):  # pragma: no cover
    """References, the reward signals, termination and truncation of every instance.

    ``k`` is the :data:`PERIOD` record; ``x`` ``(B, n_x)`` the states after the period,
    ``cmd`` ``(B, n_u)`` its commands. ``ref`` receives the references at the new time,
    ``signals[b]`` the :data:`~tiltbench.envs.rewards.KERNEL_SIGNALS` columns (tracking,
    cross-coupling, effort, termination), ``weighted[b] = neg_w * signals[b]`` (the declared
    terms on those columns) and ``reward[b]`` their sum. Non-finite states are zeroed in
    place (after being counted as terminated). What every period runs after the flight has
    advanced: inside :func:`fly_period`, or after ``Flight.advance`` where the flight has no
    compiled RK4.
    """
    ref_t = k.ref_t
    nb, nc, _ = ref_t.shape
    n_u = cmd.shape[1]
    steps = k.flight.steps
    max_steps = k.max_steps
    state_idx, err_scale, mask = k.state_idx, k.err_scale, k.mask
    u_trim, half, env_idx, env_lim = k.u_trim, k.half, k.env_idx, k.env_lim
    lookup_references(ref_t, k.ref_v, steps * k.dt, k.linear, ref)
    for b in range(nb):
        finite = True
        for j in range(x.shape[1]):
            if not np.isfinite(x[b, j]):
                finite = False
        track = 0.0
        cross = 0.0
        for c in range(nc):
            e = ref[b, c] - x[b, state_idx[c]]
            if not np.isfinite(e):
                e = 1e3
            sq = (e / err_scale[c]) ** 2
            if mask[b, c]:
                track += sq
            else:
                cross += sq
        eff = 0.0
        for j in range(n_u):
            d = (cmd[b, j] - u_trim[j]) / half[j]
            eff += d * d
        if not finite:
            for j in range(x.shape[1]):
                x[b, j] = 0.0
        inside = True
        worst = 0.0
        for r in k.rate_idx:
            worst = max(worst, abs(x[b, r]))
        if not worst < k.rate_limit:
            inside = False
        for m in range(env_idx.shape[0]):
            if not abs(x[b, env_idx[m]]) < env_lim[m]:
                inside = False
        terminated[b] = not (finite and inside)
        truncated[b] = steps[b] >= max_steps and not terminated[b]
        signals[b, 0] = track
        signals[b, 1] = cross
        signals[b, 2] = eff / n_u
        signals[b, 3] = float(max_steps - steps[b]) if terminated[b] else 0.0
        total = 0.0
        for c in range(signals.shape[1]):
            weighted[b, c] = k.neg_w[c] * signals[b, c]
            total += weighted[b, c]
        reward[b] = total


@numba.njit(cache=True)
def observe_rows(x, u, ref, state_idx, rate_idx, mid, half, out):  # pragma: no cover
    """Noise-free observations ``[ref − measured, rates, ref, (u − mid) / half]`` (float32)."""
    nb, nc = ref.shape
    nr = rate_idx.shape[0]
    for b in range(nb):
        for c in range(nc):
            out[b, c] = ref[b, c] - x[b, state_idx[c]]
            out[b, nc + nr + c] = ref[b, c]
        for r in range(nr):
            out[b, nc + r] = x[b, rate_idx[r]]
        for j in range(u.shape[1]):
            out[b, 2 * nc + nr + j] = (u[b, j] - mid[j]) / half[j]


@structref.register
class PeriodType(RecordType):
    """Numba type of :data:`PERIOD`'s records."""


class PeriodConstants(structref.StructRefProxy):
    """What :func:`fly_period` and :func:`post_step` read between resets (:data:`PERIOD`)."""


@numba.njit(cache=True)
def _new_period(centre, half, about_trim, lower, upper, flight, ref_t, ref_v, linear, dt,
                max_steps, mask, state_idx, rate_idx, err_scale, u_trim, env_idx, env_lim,
                rate_limit, neg_w, mid):  # pragma: no cover
    return PeriodConstants(centre, half, about_trim, lower, upper, flight, ref_t, ref_v,
                           linear, dt, max_steps, mask, state_idx, rate_idx, err_scale, u_trim,
                           env_idx, env_lim, rate_limit, neg_w, mid)


PERIOD = Record("period", {
    # the actuator-mode command map: centre + action * half, clipped where about_trim
    "centre": "f8[:]", "half": "f8[:]", "about_trim": "b1", "lower": "f8[:]",
    "upper": "f8[:]",
    "flight": FLIGHT,  # the flight's (Flight.record)
    # the references: switching times and values (batch, channel, switch), ramps or steps
    "ref_t": "f8[:, :, :]", "ref_v": "f8[:, :, :]", "linear": "b1[:]",
    "dt": "f8", "max_steps": "i8",  # the control period [s], the episode's periods
    "mask": "b1[:, :]",  # commanded channels per instance (the rest are held)
    "state_idx": "i8[:]", "rate_idx": "i8[:]",  # state of each channel; the body rates
    "err_scale": "f8[:]", "u_trim": "f8[:]",  # the error and effort scales
    "env_idx": "i8[:]", "env_lim": "f8[:]", "rate_limit": "f8",  # the envelope
    "neg_w": "f8[:]",  # minus the weights of the kernel's reward columns
    "mid": "f8[:]",  # the actuators' mid-range (observations)
}, PeriodConstants, PeriodType, _new_period)
"""The record of an environment period's constants (:meth:`~tiltbench.envs.core.
VehicleEnvCore.step` builds it after each reset)."""


@numba.njit(cache=True)
def fly_period(k, action, to_command, observed, cmd, u, flown, post, obs):  # pragma: no cover
    """One control period in one compiled call.

    ``k`` is the :data:`PERIOD` record. Where ``to_command`` (actuator mode) ``cmd``
    ``(B, n_u)`` first receives the commands of ``action`` ``(B, n_u)`` in [-1, 1]; then
    :func:`~tiltbench.control.flight.advance_flight` flies the period from the positions
    ``u`` and writes ``flown`` = ``(x, kept, new, rate, accel, measured, physical)``
    (``Flight.period_outputs``; ``x`` a copy of the flight's state, advanced in place);
    :func:`post_step` writes ``post`` = ``(ref, signals, weighted, reward, terminated,
    truncated)`` on the true state; where ``observed``, :func:`observe_rows` writes ``obs``
    from the measured one.
    """
    if to_command:
        for b in range(cmd.shape[0]):
            for j in range(cmd.shape[1]):
                c = k.centre[j] + action[b, j] * k.half[j]
                if k.about_trim:
                    c = min(max(c, k.lower[j]), k.upper[j])
                cmd[b, j] = c
    x, kept, new, rate, accel, measured, physical = flown
    advance_flight(cmd, k.flight, u, x, (kept, new, rate, accel, measured, physical))
    ref, signals, weighted, reward, terminated, truncated = post
    post_step(k, x, cmd, ref, signals, weighted, reward, terminated, truncated)
    if observed:
        observe_rows(measured, new, ref, k.state_idx, k.rate_idx, k.mid, k.half, obs)
