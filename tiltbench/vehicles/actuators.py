"""Discrete actuator models: lag, second-order servo, pure delay, rate and position limits.

Every channel is a strictly proper difference equation of at most second order run at the
control rate. ``step(c[k])`` holds the command over the next period (zero-order hold) and
returns the position at its end::

    y_raw[k+1] = b1 c[k-d] + b2 c[k-d-1] - a1 y[k] - a2 y[k-1]
    y[k+1]     = clip(clip(y_raw[k+1], y[k] ± R·dt), lower, upper)

with ``c`` the command (first clipped to the position limits), ``d`` a pure delay in samples
and ``R`` the rate limit. This is seed 001's ``z⁻¹`` read as the hold: a motor command moves
the motor at the next sample, a servo command after ``d`` more samples. The recursion uses
the limited outputs, as a slew-limited servo does.
The quad-plane presets are exactly seed 001 eqs. 22–24 at 500 Hz; at any other rate the
identified discrete model is converted to its zero-order-hold continuous equivalent and
re-discretised, so the dynamics stay the identified ones (see :func:`rediscretise`).

Models are batched: ``ActuatorModel.step`` takes commands of shape ``(batch, n_u)`` and each
instance may carry its own randomised bandwidth, delay and rate-limit factors (domain
randomisation, :meth:`ActuatorModel.randomised`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numba
import numpy as np
from numba.experimental import structref
from scipy import linalg

from tiltbench.records import Record, RecordType


@dataclass(frozen=True, kw_only=True)
class ChannelSpec:
    """One actuator channel.

    Attributes:
        num: Numerator ``(b0, b1, b2)`` in powers of ``z⁻¹``.
        den: Denominator ``(1, a1, a2)`` in powers of ``z⁻¹``.
        dt: Sample time the coefficients are for [s].
        delay: Pure delay [s] (rounded to whole samples at the model's rate).
        rate_limit: Output rate limit [unit/s]; ``inf`` for none.
    """

    num: tuple[float, float, float]
    den: tuple[float, float, float]
    dt: float
    delay: float = 0.0
    rate_limit: float = float("inf")

    def __post_init__(self) -> None:
        if self.num[0] != 0.0:
            raise ValueError("num: the channel must be strictly proper (b0 = 0)")
        if self.den[0] != 1.0:
            raise ValueError("den: must be normalised with a0 = 1")
        if self.dt <= 0 or self.delay < 0 or not self.rate_limit > 0:
            raise ValueError("dt, delay, rate_limit: must be positive (delay >= 0)")

    @property
    def dc_gain(self) -> float:
        """Steady-state gain ``Σb / Σa``."""
        return float(sum(self.num) / sum(self.den))


def _tf2ss(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, ...]:
    """Controllable canonical ``(A, B, C, D)`` of ``num/den`` (same orders, ``den[0] != 0``)."""
    num, den = np.asarray(num, float) / den[0], np.asarray(den, float) / den[0]
    n = den.size - 1
    a = np.zeros((n, n))
    a[0, :] = -den[1:]
    a[1:, :-1] = np.eye(n - 1)
    b = np.zeros((n, 1))
    b[0, 0] = 1.0
    c = (num[1:] - num[0] * den[1:]).reshape(1, n)
    return a, b, c, np.array([[num[0]]])


def _ss2tf(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, ...]:
    """``(num, den)`` of a single-input single-output ``(A, B, C, D)``.

    ``C adj(zI − A) B = det(zI − A + BC) − det(zI − A)`` (the matrix determinant lemma).
    """
    den = np.poly(a)
    num = np.poly(a - b @ c) - den + float(d[0, 0]) * den
    return num, den


def _augmented(a: np.ndarray, b: np.ndarray, corner: float) -> np.ndarray:
    """``[[A, B], [0, corner I]]``: ``expm([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, I]]`` (ZOH)."""
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = a, b
    big[n:, n:] = corner * np.eye(m)
    return big


def _zoh(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation ``(Ad, Bd)`` of ``(A, B)`` (:func:`_augmented`)."""
    n = a.shape[0]
    e = linalg.expm(_augmented(a, b, 0.0) * dt)
    return e[:n, :n], e[:n, n:]


def _pad3(a: np.ndarray, *, numerator: bool = False) -> tuple[float, float, float]:
    a = np.atleast_1d(np.asarray(a, dtype=float)).ravel()
    out = np.zeros(3)
    out[: min(3, a.size)] = a[:3]
    if numerator and abs(out[0]) < 1e-13:
        out[0] = 0.0  # ZOH of a strictly proper system: b0 is round-off
    return (float(out[0]), float(out[1]), float(out[2]))


def first_order(tau: float, dt: float, *, delay: float = 0.0,
                rate_limit: float = float("inf")) -> ChannelSpec:
    """Unit-gain first-order lag ``1/(τs+1)`` discretised with a zero-order hold.

    Args:
        tau: Time constant [s].
        dt: Sample time [s].
        delay: Pure delay [s].
        rate_limit: Rate limit [unit/s].
    """
    if tau <= 0 or dt <= 0:
        raise ValueError(f"tau, dt: must be positive, got tau={tau}, dt={dt}")
    a = float(np.exp(-dt / tau))
    return ChannelSpec(num=(0.0, 1.0 - a, 0.0), den=(1.0, -a, 0.0), dt=dt, delay=delay,
                       rate_limit=rate_limit)


def second_order(wn: float, zeta: float, dt: float, *, delay: float = 0.0,
                 rate_limit: float = float("inf")) -> ChannelSpec:
    """Unit-gain second-order system ``ωn²/(s² + 2ζωn s + ωn²)`` with a zero-order hold.

    Args:
        wn: Natural frequency [rad/s].
        zeta: Damping ratio [-].
        dt: Sample time [s].
        delay: Pure delay [s].
        rate_limit: Rate limit [unit/s].
    """
    if wn <= 0 or zeta <= 0 or dt <= 0:
        raise ValueError(f"wn, zeta, dt: must be positive, got {wn}, {zeta}, {dt}")
    a, b, c, d = _tf2ss(np.array([0.0, 0.0, wn**2]), np.array([1.0, 2 * zeta * wn, wn**2]))
    ad, bd = _zoh(a, b, dt)
    num, den = _ss2tf(ad, bd, c, d)
    return ChannelSpec(num=_pad3(np.ravel(num), numerator=True), den=_pad3(den), dt=dt,
                       delay=delay, rate_limit=rate_limit)


def _continuous_equivalent(spec: ChannelSpec) -> tuple[np.ndarray, ...]:
    """ZOH continuous equivalent ``(A, B, C, D)`` of a strictly proper discrete channel."""
    order = 2 if abs(spec.den[2]) > 0 or abs(spec.num[2]) > 0 else 1
    num = np.array(spec.num[: order + 1])
    den = np.array(spec.den[: order + 1])
    ad, bd, cd, dd = _tf2ss(num, den)
    n = ad.shape[0]
    log = np.real(linalg.logm(_augmented(ad, bd, 1.0))) / spec.dt  # the inverse of _zoh
    return log[:n, :n], log[:n, n:], cd, dd


def rediscretise(spec: ChannelSpec, dt: float) -> ChannelSpec:
    """The same channel at another sample time, through its ZOH continuous equivalent.

    At ``dt == spec.dt`` the coefficients are returned unchanged (bit for bit).
    """
    if abs(dt - spec.dt) <= 1e-12 * spec.dt:
        return spec
    a, b, c, d = _continuous_equivalent(spec)
    ad, bd = _zoh(a, b, dt)
    num, den = _ss2tf(ad, bd, c, d)
    return replace(spec, num=_pad3(np.ravel(num), numerator=True), den=_pad3(den), dt=dt)


@structref.register
class ActuatorsType(RecordType):
    """Numba type of :data:`ACTUATORS`' records."""


class ActuatorsRecord(structref.StructRefProxy):
    """What :func:`advance_actuators` reads and writes (:data:`ACTUATORS`)."""


@numba.njit(cache=True)
def _new_actuators(lower, upper, hist, idx, num, den, y1, y2, rate_limits, dt
                   ):  # pragma: no cover
    return ActuatorsRecord(lower, upper, hist, idx, num, den, y1, y2, rate_limits, dt)


ACTUATORS = Record("actuator model", {
    "lower": "f8[:]", "upper": "f8[:]",  # position limits
    # the last commands (batch, channel, sample: newest first) and the delayed two's indices
    "hist": "f8[:, :, :]", "idx": "i8[:, :, :]",
    "num": "f8[:, :, :]", "den": "f8[:, :, :]",  # each channel's (b0, b1, b2), (1, a1, a2)
    "y1": "f8[:, :]", "y2": "f8[:, :]",  # the positions one and two periods ago
    "rate_limits": "f8[:, :]", "dt": "f8",  # each instance's rate limits; the period [s]
}, ActuatorsRecord, ActuatorsType, _new_actuators)
"""The record of an actuator model's coefficients and state (:meth:`ActuatorModel.record`)."""


@numba.njit(cache=True)
def advance_actuators(cmd, m, y, rate, accel):  # pragma: no cover
    """One period of every channel of every instance (the module's difference equation).

    ``m`` is the model's :data:`ACTUATORS` record (its state advanced in place); ``cmd``
    ``(B, n_u)`` the commands; ``y``, ``rate`` and ``accel`` receive the new positions,
    their backward-difference rates [unit/s] and accelerations [unit/s²].
    """
    lower, upper, hist, idx, num, den = m.lower, m.upper, m.hist, m.idx, m.num, m.den
    y1, y2, rate_limits, dt = m.y1, m.y2, m.rate_limits, m.dt
    nb, nu = y1.shape
    nh = hist.shape[2]
    for b in range(nb):
        for j in range(nu):
            c = min(max(cmd[b, j], lower[j]), upper[j])
            for k in range(nh - 1, 0, -1):
                hist[b, j, k] = hist[b, j, k - 1]
            hist[b, j, 0] = c
            v = (num[b, j, 1] * hist[b, j, idx[b, j, 0]] + num[b, j, 2] * hist[b, j, idx[b, j, 1]]
                 - den[b, j, 1] * y1[b, j] - den[b, j, 2] * y2[b, j])
            step = rate_limits[b, j] * dt
            v = min(max(v, y1[b, j] - step), y1[b, j] + step)
            v = min(max(v, lower[j]), upper[j])
            rate[b, j] = (v - y1[b, j]) / dt
            accel[b, j] = (v - 2.0 * y1[b, j] + y2[b, j]) / (dt * dt)
            y2[b, j] = y1[b, j]
            y1[b, j] = v
            y[b, j] = v


class ActuatorModel:
    """Batched discrete actuator dynamics for one vehicle's actuator vector.

    Args:
        channels: One :class:`ChannelSpec` per actuator (any sample time; re-discretised).
        lower: Position lower limits, shape ``(n_u,)``.
        upper: Position upper limits, shape ``(n_u,)``.
        dt: Control period [s].
        batch: Number of independent instances.
        bandwidth_scale: Per-instance bandwidth factors, shape ``(batch, n_u)`` (1 = nominal).
        delay_scale: Per-instance delay factors, shape ``(batch, n_u)``.
        rate_scale: Per-instance rate-limit factors, shape ``(batch, n_u)``.
    """

    def __init__(
        self,
        channels: list[ChannelSpec],
        lower: np.ndarray,
        upper: np.ndarray,
        dt: float,
        *,
        batch: int = 1,
        bandwidth_scale: np.ndarray | None = None,
        delay_scale: np.ndarray | None = None,
        rate_scale: np.ndarray | None = None,
    ) -> None:
        if dt <= 0 or not np.isfinite(dt):
            raise ValueError(f"dt: must be a positive finite period, got {dt}")
        if batch < 1:
            raise ValueError(f"batch: must be >= 1, got {batch}")
        self.channels = list(channels)
        self.n_u = len(self.channels)
        self.lower = np.asarray(lower, dtype=float).copy()
        self.upper = np.asarray(upper, dtype=float).copy()
        if self.lower.shape != (self.n_u,) or self.upper.shape != (self.n_u,):
            raise ValueError(f"lower, upper: expected shape ({self.n_u},)")
        if np.any(self.lower > self.upper):
            raise ValueError("lower, upper: lower exceeds upper")
        self.dt = float(dt)
        self.batch = int(batch)
        ones = np.ones((self.batch, self.n_u))
        self.bandwidth_scale = (ones if bandwidth_scale is None
                                else np.array(bandwidth_scale, dtype=float))
        self.delay_scale = ones.copy() if delay_scale is None else np.array(delay_scale, float)
        self.rate_scale = ones.copy() if rate_scale is None else np.array(rate_scale, float)
        for nm in ("bandwidth_scale", "delay_scale", "rate_scale"):
            arr = getattr(self, nm)
            if arr.shape != (self.batch, self.n_u) or np.any(~np.isfinite(arr)) or np.any(arr <= 0):
                raise ValueError(f"{nm}: expected positive finite shape ({self.batch}, {self.n_u})")
        self._record: ActuatorsRecord | None = None  # record(), built on first use
        self._record_key: tuple | None = None
        self._build()
        self.reset(0.5 * (self.lower + self.upper))

    def _build(self) -> None:
        self.num = np.empty((self.batch, self.n_u, 3))
        self.den = np.empty((self.batch, self.n_u, 3))
        self.delay_samples = np.empty((self.batch, self.n_u), dtype=int)
        self.rate_limits = np.empty((self.batch, self.n_u))
        self._cache: dict[tuple[int, float], ChannelSpec] = {}
        for b in range(self.batch):
            self._coefficients(b)
        self._dc = self.num.sum(-1) / self.den.sum(-1)
        self._dc_safe = np.where(self._dc != 0, self._dc, 1.0)  # a pure delay: no gain
        self._hist_len = int(self.delay_samples.max()) + 2
        self._idx = self.delay_samples[..., None] + np.arange(2)  # c[k-d], c[k-d-1]

    def _coefficients(self, b: int) -> None:
        """Discretise instance ``b``'s channels with its scale factors."""
        for j, ch in enumerate(self.channels):
            # Scaling the bandwidth by s is discretising the same model at dt·s.
            key = (j, float(self.bandwidth_scale[b, j]))
            if key not in self._cache:
                self._cache[key] = rediscretise(ch, self.dt * key[1])
            d = self._cache[key]
            self.num[b, j], self.den[b, j] = d.num, d.den
            self.delay_samples[b, j] = int(round(ch.delay * self.delay_scale[b, j] / self.dt))
            self.rate_limits[b, j] = ch.rate_limit * self.rate_scale[b, j]

    def reset_instance(self, b: int, position: np.ndarray,
                       scales: np.ndarray | None = None) -> None:
        """Restart instance ``b`` at rest at ``position``, optionally with new scale factors.

        Args:
            b: Instance index.
            position: Actuator positions, shape ``(n_u,)``.
            scales: ``(3, n_u)`` bandwidth, delay and rate-limit factors (None: keep).
        """
        if scales is not None:
            sc = np.asarray(scales, dtype=float)
            if sc.shape != (3, self.n_u) or np.any(~np.isfinite(sc)) or np.any(sc <= 0):
                raise ValueError(f"scales: expected positive finite shape (3, {self.n_u})")
            self.bandwidth_scale[b], self.delay_scale[b], self.rate_scale[b] = sc
            self._coefficients(b)
            self._dc[b] = self.num[b].sum(-1) / self.den[b].sum(-1)
            self._dc_safe[b] = np.where(self._dc[b] != 0, self._dc[b], 1.0)
            need = int(self.delay_samples[b].max()) + 2
            if need > self._hist_len:  # a longer delay: grow the history, holding its tail
                pad = np.repeat(self.hist[..., -1:], need - self._hist_len, axis=-1)
                self.hist = np.concatenate([self.hist, pad], axis=-1)
                self._hist_len = need
            self._idx[b] = self.delay_samples[b][:, None] + np.arange(2)
        pos = np.minimum(np.maximum(np.asarray(position, dtype=float), self.lower), self.upper)
        self.y1[b] = pos
        self.y2[b] = pos
        self.hist[b] = (pos / self._dc_safe[b])[:, None]  # the command that holds pos
        self.rate[b] = 0.0
        self.accel[b] = 0.0

    @classmethod
    def randomised(
        cls,
        channels: list[ChannelSpec],
        lower: np.ndarray,
        upper: np.ndarray,
        dt: float,
        rng: np.random.Generator,
        *,
        batch: int = 1,
        spread: float = 0.2,
    ) -> ActuatorModel:
        """A model whose bandwidth, delay and rate limit are drawn per instance.

        Each factor is uniform in ``[1 - spread, 1 + spread]``, drawn from ``rng``.
        """
        if not 0 <= spread < 1:
            raise ValueError(f"spread: must be in [0, 1), got {spread}")
        n_u = len(channels)

        def draw() -> np.ndarray:
            return rng.uniform(1 - spread, 1 + spread, size=(batch, n_u))

        return cls(channels, lower, upper, dt, batch=batch, bandwidth_scale=draw(),
                   delay_scale=draw(), rate_scale=draw())

    def reset(self, position: np.ndarray) -> np.ndarray:
        """Put every instance at rest at ``position`` (shape ``(n_u,)`` or ``(batch, n_u)``)."""
        pos = np.broadcast_to(np.clip(np.asarray(position, dtype=float), self.lower, self.upper),
                              (self.batch, self.n_u)).copy()
        self.y1 = pos.copy()
        self.y2 = pos.copy()
        with np.errstate(divide="ignore", invalid="ignore"):
            cmd = np.where(self._dc != 0, pos / self._dc, pos)
        self.hist = np.repeat(cmd[..., None], self._hist_len, axis=-1)
        self.rate = np.zeros_like(pos)
        self.accel = np.zeros_like(pos)
        return pos

    @property
    def position(self) -> np.ndarray:
        """Current actuator positions, shape ``(batch, n_u)``."""
        return self.y1

    def step(self, command: np.ndarray, check: bool = True) -> np.ndarray:
        """Advance one control period.

        Args:
            command: Commanded positions, shape ``(n_u,)`` or ``(batch, n_u)``.
            check: Validate the shape and finiteness (a caller that has, e.g. an environment
                on its clipped actions, may skip it; the command must then be a finite
                ``(batch, n_u)`` float array).

        Returns:
            New positions, shape ``(batch, n_u)``; ``self.rate`` and ``self.accel`` hold the
            backward-difference rate [unit/s] and acceleration [unit/s²].
        """
        cmd = np.asarray(command, dtype=float)
        if check:
            if cmd.shape not in ((self.n_u,), (self.batch, self.n_u)):
                raise ValueError(f"command: expected shape ({self.batch}, {self.n_u}), "
                                 f"got {cmd.shape}")
            if not np.isfinite(cmd).all():
                raise ValueError("command: contains NaN or infinite values")
            cmd = np.broadcast_to(cmd, (self.batch, self.n_u))
        y = np.empty((self.batch, self.n_u))
        # rate and accel are fresh arrays each period: callers may keep the previous ones
        self.rate = np.empty((self.batch, self.n_u))
        self.accel = np.empty((self.batch, self.n_u))
        advance_actuators(cmd, self.record(), y, self.rate, self.accel)
        return y

    def record(self) -> ActuatorsRecord:
        """The :data:`ACTUATORS` record :func:`advance_actuators` reads.

        The same record until a reset replaces the state arrays (:meth:`reset`, a longer
        delay in :meth:`reset_instance`); then a new one.
        """
        key = (self.hist, self.y1, self.y2)
        if self._record is None or not all(
                a is b for a, b in zip(key, self._record_key, strict=True)):
            self._record = ACTUATORS.make(
                lower=self.lower, upper=self.upper, hist=self.hist, idx=self._idx, num=self.num,
                den=self.den, y1=self.y1, y2=self.y2, rate_limits=self.rate_limits,
                dt=self.dt)
            self._record_key = key
        return self._record

    def __getstate__(self) -> dict:
        """Pickle without the :data:`ACTUATORS` record (built again on use)."""
        return {**self.__dict__, "_record": None, "_record_key": None}
