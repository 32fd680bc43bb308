"""The compiled kernels of one environment period, and the constants they read.

A period of a plain flight (:attr:`tiltbench.control.flight.Flight.plain`: no fault, servo,
sensor or wind model) is one compiled call, :func:`fly_period`: the actuator-mode commands,
:func:`~tiltbench.control.flight.advance_plain` (actuator model and RK4), the references, the
reward signals, termination and, for a single env, the observation. Numba's dispatcher types
and unboxes every argument of every call (about 0.1 µs an array), and a period reads about
forty arrays and numbers that stay the same between resets, so those travel in one
:class:`PeriodConstants` (a numba structref, built once by :func:`period_constants` and
passed as one argument); only the period's fresh arrays are passed one by one.
"""

from __future__ import annotations

import numba
import numpy as np
from numba.core import types
from numba.experimental import structref

from tiltbench.control.flight import advance_plain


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
def post_step(x, cmd, ref_t, ref_v, linear, steps, dt, max_steps, mask, state_idx, rate_idx,
               err_scale, u_trim, half, env_idx, env_lim, rate_limit, neg_w, ref, signals,
               weighted, reward, terminated, truncated):  # pragma: no cover
    """References, the reward signals, termination and truncation of every instance.

    ``signals[b]`` receives the :data:`~tiltbench.envs.rewards.KERNEL_SIGNALS` columns
    (tracking, cross-coupling, effort, termination), ``weighted[b] = neg_w * signals[b]`` (the
    declared terms on those columns) and ``reward[b]`` their sum. Non-finite states are zeroed
    in place (after being counted as terminated).
    """
    nb, nc, _ = ref_t.shape
    n_u = cmd.shape[1]
    lookup_references(ref_t, ref_v, steps * dt, linear, ref)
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
        for r in rate_idx:
            worst = max(worst, abs(x[b, r]))
        if not worst < rate_limit:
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
        for k in range(signals.shape[1]):
            weighted[b, k] = neg_w[k] * signals[b, k]
            total += weighted[b, k]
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
class PeriodConstantsType(types.StructRef):
    """Numba type of :class:`PeriodConstants` (its fields' types, literals widened)."""

    def preprocess_fields(self, fields):  # noqa: ANN001, ANN201 (numba's hook)
        return tuple((name, types.unliteral(t)) for name, t in fields)


class PeriodConstants(structref.StructRefProxy):
    """What :func:`fly_period` reads and no period replaces (see :func:`period_constants`).

    Fields, in order: the actuator-mode command map (``centre``, ``half``, ``about_trim``,
    ``lower``, ``upper``); :func:`~tiltbench.control.flight.advance_plain`'s constant
    arguments (:meth:`~tiltbench.control.flight.Flight.plain_constants`: the actuator model's
    limits, state and coefficients, the RK4's address, the period ``flight_dt``, zero
    arrays, the rate and acceleration buffers, the step counters); :func:`post_step`'s and
    :func:`observe_rows`' (reference tables, the interpolation and commanded masks, ``dt``,
    ``max_steps``, index arrays, scales, envelope, weights, ``mid``).
    """


FIELDS = ("centre", "half", "about_trim", "lower", "upper", "a_lower", "a_upper", "has_act",
          "hist", "idx", "num", "den", "y1", "y2", "rate_limits", "act_dt", "rk4", "flight_dt",
          "zeros_u", "zeros_x", "zeros_w", "rates", "accels", "steps", "ref_t", "ref_v",
          "linear", "dt", "max_steps", "mask", "state_idx", "rate_idx", "err_scale", "u_trim",
          "env_idx", "env_lim", "rate_limit", "neg_w", "mid")
structref.define_proxy(PeriodConstants, PeriodConstantsType, list(FIELDS))


@numba.njit(cache=True)
def _new_constants(centre, half, about_trim, lower, upper, a_lower, a_upper, has_act, hist,
                    idx, num, den, y1, y2, rate_limits, act_dt, rk4, flight_dt, zeros_u,
                    zeros_x, zeros_w, rates, accels, steps, ref_t, ref_v, linear, dt,
                    max_steps, mask, state_idx, rate_idx, err_scale, u_trim, env_idx, env_lim,
                    rate_limit, neg_w, mid):  # pragma: no cover
    """The structref of these fields (compiled and cached, so a process builds it fast)."""
    return PeriodConstants(centre, half, about_trim, lower, upper, a_lower, a_upper, has_act,
                           hist, idx, num, den, y1, y2, rate_limits, act_dt, rk4, flight_dt,
                           zeros_u, zeros_x, zeros_w, rates, accels, steps, ref_t, ref_v,
                           linear, dt, max_steps, mask, state_idx, rate_idx, err_scale, u_trim,
                           env_idx, env_lim, rate_limit, neg_w, mid)


def period_constants(centre: np.ndarray, half: np.ndarray, about_trim: bool,
                     lower: np.ndarray, upper: np.ndarray, flight: tuple,
                     post: tuple) -> PeriodConstants:
    """Pack a period's constants.

    Args:
        centre: Actuator-mode command at a zero action, ``(n_u,)``.
        half: Half the actuator ranges: the command is ``centre + action · half``, ``(n_u,)``.
        about_trim: Clip the commands to ``[lower, upper]``.
        lower: Lower actuator bounds, ``(n_u,)``.
        upper: Upper actuator bounds, ``(n_u,)``.
        flight: :meth:`~tiltbench.control.flight.Flight.plain_constants`.
        post: :func:`post_step`'s constant arguments, ``(ref_t, ref_v, linear, dt,
            max_steps, mask, state_idx, rate_idx, err_scale, u_trim, env_idx, env_lim,
            rate_limit, neg_w, mid)``.

    The arrays are shared, not copied: the caller builds a new one whenever it replaces
    one of them (an environment does after a reset).
    """
    return _new_constants(centre, half, bool(about_trim), lower, upper, *flight, *post)


@numba.njit(cache=True)
def fly_period(k, action, to_command, observed, cmd, x, kept, new, rate, accel, ref, signals,
               weighted, reward, terminated, truncated, obs):  # pragma: no cover
    """One control period of a plain flight in one compiled call.

    ``k`` is the :class:`PeriodConstants`. Where ``to_command`` (actuator mode) ``cmd``
    ``(B, n_u)`` first receives the commands of ``action`` ``(B, n_u)`` in [-1, 1]; then
    :func:`~tiltbench.control.flight.advance_plain` advances ``x`` ``(B, n_x)`` (a copy of
    the flight's, in place) into the fresh ``kept``, ``new``, ``rate``, ``accel``;
    :func:`post_step` writes ``ref``, ``signals``, ``weighted``, ``reward``, ``terminated``,
    ``truncated``; where ``observed``, :func:`observe_rows` writes ``obs``.
    """
    if to_command:
        for b in range(cmd.shape[0]):
            for j in range(cmd.shape[1]):
                c = k.centre[j] + action[b, j] * k.half[j]
                if k.about_trim:
                    c = min(max(c, k.lower[j]), k.upper[j])
                cmd[b, j] = c
    advance_plain(cmd, k.a_lower, k.a_upper, k.has_act, k.hist, k.idx, k.num, k.den, k.y1,
                  k.y2, k.rate_limits, k.act_dt, k.rk4, k.flight_dt, x, k.zeros_u, k.zeros_x,
                  k.zeros_w, kept, new, rate, accel, k.rates, k.accels, k.steps)
    post_period(k, x, cmd, ref, signals, weighted, reward, terminated, truncated)
    if observed:
        observe_rows(x, new, ref, k.state_idx, k.rate_idx, k.mid, k.half, obs)


@numba.njit(cache=True)
def post_period(k, x, cmd, ref, signals, weighted, reward, terminated, truncated
                ):  # pragma: no cover
    """:func:`post_step` with its constant arguments from ``k`` (:class:`PeriodConstants`).

    What every period runs after the flight has advanced, the plain one inside
    :func:`fly_period` and the general one after ``Flight.advance``.
    """
    post_step(x, cmd, k.ref_t, k.ref_v, k.linear, k.steps, k.dt, k.max_steps, k.mask,
              k.state_idx, k.rate_idx, k.err_scale, k.u_trim, k.half, k.env_idx, k.env_lim,
              k.rate_limit, k.neg_w, ref, signals, weighted, reward, terminated, truncated)


_F64 = np.dtype(np.float64)


class PeriodCall:
    """:func:`fly_period` through the entry point of its compiled version (no dispatch).

    Numba's dispatcher types every argument on every call before it picks the compiled
    version; a structref's type is read through Python, so typing the 17 arguments of a
    period costs about as much as the kernel's work for one instance. The env core passes
    arrays it makes itself, whose types do not change, so this takes the entry point of the
    version for these argument types (``Dispatcher.compile``, as
    :class:`~tiltbench.allocators.fastcall.FusedCall` does) and calls it while the
    constants' type is the same object and the action a C-contiguous 2-D float64 array (the
    only argument a caller of :meth:`~tiltbench.envs.core.VehicleEnvCore.step` hands in); any
    other action goes through the dispatcher.
    """

    __slots__ = ("key", "entry")

    def __init__(self) -> None:
        self.key: object = None
        self.entry: object = None

    def __call__(self, k, action, *rest) -> None:
        if not (type(action) is np.ndarray and action.dtype is _F64 and action.ndim == 2
                and action.flags.c_contiguous):
            fly_period(k, action, *rest)
            return
        if self.key is not k._numba_type_:  # compiled (or loaded) once per constants' type
            self.entry = fly_period.compile(tuple(numba.typeof(a) for a in (k, action, *rest)))
            self.key = k._numba_type_
        self.entry(k, action, *rest)
