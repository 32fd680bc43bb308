"""The one flight step every loop in the package runs: environments, closed loops, rollouts.

``actuators → dynamics → measured acceleration → controller or agent → allocator → actuators``:
:class:`Flight` holds a batch of independent aircraft (state, actuator positions, the previous
commands, actuator rates and accelerations, the actuator model and the compiled integrator)
and offers the two halves of a control period:

* :meth:`Flight.outer` — the vehicle's outer loop, when it has one (scheduled states, held
  actuators);
* :meth:`Flight.allocate` — the allocator with the control period ``dt`` (so the rate bounds
  of seed 002 eq. 5 apply around the previous command), the fault's health (when known) and,
  for INDI, the measured pseudo-control of the full model (seed 001 eqs. 6–9);
* :meth:`Flight.advance` — faults, actuator dynamics, servos, one RK4 period of the full
  dynamics (in the wind) and the sensors, in one compiled call (:func:`advance_flight`, the
  kernel every environment period runs too).

With a :class:`~tiltbench.control.plant.Plant` the dynamics are the plant's (parameters off
the model's, servo offsets and backlash), and the loop sees the measured state
(:attr:`Flight.x_measured`: noisy, delayed) while :attr:`Flight.x` stays the true one.

:class:`Fault` is the validated description of an actuator fault, shared by all of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numba.experimental import structref

from tiltbench.allocators.base import Allocator
from tiltbench.allocators.batch import BatchAllocator
from tiltbench.allocators.result import AllocationResult
from tiltbench.control.plant import Plant
from tiltbench.control.wind import WindField
from tiltbench.records import Record, RecordType
from tiltbench.vehicles.actuators import ACTUATORS, ActuatorModel, advance_actuators
from tiltbench.vehicles.base import Vehicle
from tiltbench.vehicles.compiled import FastStepper, call_step_batch

FAULT_KINDS = ("failed", "stuck", "stuck_lower", "stuck_upper", "loss")
"""``failed``: a motor stops (no thrust) or a servo freezes where it is; ``stuck``: the
actuator freezes where it is; ``stuck_lower`` / ``stuck_upper``: it jams at that position
limit; ``loss``: only ``value`` of every commanded change is delivered."""


@structref.register
class FlightType(RecordType):
    """Numba type of :data:`FLIGHT`'s records."""


class FlightRecord(structref.StructRefProxy):
    """What :func:`advance_flight` reads and no period replaces (:data:`FLIGHT`)."""


@numba.njit(cache=True)
def _new_flight(lower, upper, has_act, act, rk4, dt, rates, accels, steps, fault_kind,
                fault_actuator, fault_time, fault_health, motor, stuck, servos, play, offset,
                half_play, senses, history, slot, sigma, correlated, keep, fresh, error, draw,
                wind, extra):  # pragma: no cover
    return FlightRecord(lower, upper, has_act, act, rk4, dt, rates, accels, steps, fault_kind,
                        fault_actuator, fault_time, fault_health, motor, stuck, servos, play,
                        offset, half_play, senses, history, slot, sigma, correlated, keep,
                        fresh, error, draw, wind, extra)


FLIGHT = Record("flight", {
    "lower": "f8[:]", "upper": "f8[:]",  # the vehicle's actuator bounds
    # an actuator model (else the commands are clipped to the bounds): its record
    "has_act": "b1", "act": ACTUATORS,
    "rk4": "i8", "dt": "f8",  # the compiled RK4's address (0: none) and the period [s]
    # the flight's rate, acceleration and step-count buffers, written in place
    "rates": "f8[:, :]", "accels": "f8[:, :]", "steps": "i8[:]",
    # the fault (kind: its index in FAULT_KINDS, -1 none), each actuator a motor or not,
    # and where a stuck actuator froze (NaN until it does)
    "fault_kind": "i8", "fault_actuator": "i8", "fault_time": "f8", "fault_health": "f8[:]",
    "motor": "b1[:]", "stuck": "f8[:, :]",
    # the servos: backlash outputs, zero offsets, half the dead bands (Plant)
    "servos": "b1", "play": "f8[:, :]", "offset": "f8[:]", "half_play": "f8[:]",
    # the sensors: the ring of the last states and its newest slot, the noise's standard
    # deviation, its Gauss-Markov factors and error state
    "senses": "b1", "history": "f8[:, :, :]", "slot": "i8[:]", "sigma": "f8[:]",
    "correlated": "b1", "keep": "f8[:]", "fresh": "f8[:]", "error": "f8[:, :]",
    # this period's inputs (Flight.period_inputs): standard normal draws of the sensor
    # noise, the air's velocity, a constant state-derivative term
    "draw": "f8[:, :]", "wind": "f8[:, :]", "extra": "f8[:, :]",
}, FlightRecord, FlightType, _new_flight)
"""The record of a flight's constants and in-place state (:meth:`Flight.record`)."""

_FAILED, _STUCK, _STUCK_LOWER, _STUCK_UPPER, _LOSS = range(5)  # FAULT_KINDS' indices


@numba.njit(cache=True)
def _fault_on(f, b):  # pragma: no cover
    """Whether instance ``b``'s fault has reached its onset (none: never)."""
    return f.fault_kind >= 0 and f.steps[b] * f.dt >= f.fault_time


@numba.njit(cache=True)
def actuate(cmd, f, u, kept, new, rate, accel, physical):  # pragma: no cover
    """Faults, the actuator model and the servos of one period (:func:`advance_flight`).

    ``kept`` receives a copy of the commands ``cmd`` ``(B, n_u)``. Where the fault is on
    (its onset reached), the faulty actuator's command is replaced (a dead motor commanded
    off, a frozen actuator held where it stood in ``u``, the positions before the period, a
    jammed one at its limit); the actuator model (its state in place) or, without one, the
    clip to the bounds gives the positions ``new``, ``rate`` and ``accel`` (copied into the
    flight's buffers); then the fault acts on the positions (a dead motor gives nothing, a
    jammed actuator sits at its limit, a loss delivers ``health`` of every change). With
    servos, ``physical`` receives what the airframe gets: the backlash output (a dead band
    of ``2 half_play`` dragged by ``new``) plus the zero offset.
    """
    nb, nu = cmd.shape
    for b in range(nb):
        for j in range(nu):
            kept[b, j] = cmd[b, j]
    drive = kept
    j = f.fault_actuator
    kind = f.fault_kind
    faulty = False
    for b in range(nb):
        if _fault_on(f, b):
            faulty = True
    if faulty:
        drive = kept.copy()
        for b in range(nb):
            if not _fault_on(f, b):
                continue
            if kind == _FAILED and f.motor[j]:
                drive[b, j] = f.lower[j]  # a dead motor: commanded off (zeroed below)
            elif kind == _FAILED or kind == _STUCK:
                if np.isnan(f.stuck[b, j]):
                    f.stuck[b, j] = u[b, j]
                drive[b, j] = f.stuck[b, j]
            elif kind == _STUCK_LOWER:
                drive[b, j] = f.lower[j]
            elif kind == _STUCK_UPPER:
                drive[b, j] = f.upper[j]
    if f.has_act:
        advance_actuators(drive, f.act, new, rate, accel)
        for b in range(nb):
            for i in range(nu):
                f.rates[b, i] = rate[b, i]
                f.accels[b, i] = accel[b, i]
    else:
        for b in range(nb):
            for i in range(nu):
                new[b, i] = min(max(drive[b, i], f.lower[i]), f.upper[i])
                rate[b, i] = 0.0
                accel[b, i] = 0.0
    if faulty:
        for b in range(nb):
            if not _fault_on(f, b):
                continue
            if kind == _FAILED and f.motor[j]:
                new[b, j] = 0.0  # no thrust, whatever the speed limit says
            elif kind == _STUCK_LOWER or kind == _STUCK_UPPER:
                new[b, j] = drive[b, j]  # jammed at the limit from the onset
                if f.has_act:
                    f.act.y1[b, j] = drive[b, j]
            elif kind == _LOSS:
                for i in range(nu):
                    new[b, i] = u[b, i] + f.fault_health[i] * (new[b, i] - u[b, i])
                    if f.has_act:
                        f.act.y1[b, i] = new[b, i]  # the servo sits where it got to
    if f.servos:
        for b in range(nb):
            for i in range(nu):
                p = f.play[b, i]
                lo, hi = new[b, i] - f.half_play[i], new[b, i] + f.half_play[i]
                p = min(max(p, lo), hi)
                f.play[b, i] = p
                physical[b, i] = p + f.offset[i]


@numba.njit(cache=True)
def sense(f, x, measured):  # pragma: no cover
    """What the loop measures after a period (:func:`advance_flight`), and the step count.

    With sensors, the true states ``x`` ``(B, n_x)`` enter the ring of the last states and
    ``measured`` receives the oldest plus the noise: ``σ w`` (``w`` the period's draws), or
    where ``correlated`` the Gauss-Markov error ``e ← a e + √(1 − a²) σ w``.
    """
    nb, nx = x.shape
    if f.senses:
        n = f.history.shape[1]  # the newest replaces the oldest; the next is now oldest
        s = (f.slot[0] + 1) % n
        f.slot[0] = s
        old = (s + 1) % n
        for b in range(nb):
            for i in range(nx):
                f.history[b, s, i] = x[b, i]
        for b in range(nb):
            for i in range(nx):
                d = f.sigma[i] * f.draw[b, i]
                if f.correlated:
                    f.error[b, i] = f.keep[i] * f.error[b, i] + f.fresh[i] * d
                    measured[b, i] = f.history[b, old, i] + f.error[b, i]
                else:
                    measured[b, i] = f.history[b, old, i] + d
    steps = f.steps
    for b in range(nb):
        steps[b] += 1


@numba.njit(cache=True)
def advance_flight(cmd, f, u, x, out):  # pragma: no cover
    """:meth:`Flight.advance` in one compiled call: :func:`actuate`, RK4, :func:`sense`.

    ``f`` is the flight's :data:`FLIGHT` record (its inputs filled by
    ``Flight.period_inputs``), ``cmd`` ``(B, n_u)`` the commands, ``u`` the positions
    before the period; ``x`` ``(B, n_x)`` (a copy of the flight's) is advanced in place by
    the compiled RK4 at the airframe's positions; ``out`` = ``(kept, new, rate, accel,
    measured, physical)`` (``Flight.period_outputs`` after ``x``).
    """
    kept, new, rate, accel, measured, physical = out
    actuate(cmd, f, u, kept, new, rate, accel, physical)
    phys = physical if f.servos else new
    call_step_batch(f.rk4, x.shape[0], x.ctypes.data, phys.ctypes.data, rate.ctypes.data,
                    accel.ctypes.data, f.extra.ctypes.data, f.dt, f.wind.ctypes.data)
    sense(f, x, measured)


@dataclass(frozen=True)
class Fault:
    """An actuator fault from a time on.

    Attributes:
        actuator: Actuator index.
        time: Onset [s], finite and non-negative.
        kind: One of :data:`FAULT_KINDS`.
        value: Remaining effectiveness in [0, 1] for ``loss`` (ignored otherwise).
    """

    actuator: int
    time: float
    kind: str
    value: float = 0.0

    @classmethod
    def parse(cls, spec: Fault | dict | None, vehicle: Vehicle) -> Fault | None:
        """Validate a fault given as a :class:`Fault` or a dict with the same keys.

        Raises:
            ValueError: naming the key that is missing or wrong.
        """
        if spec is None or isinstance(spec, Fault):
            fault = spec
        else:
            if not isinstance(spec, dict):
                raise ValueError(f"fault: expected a dict or a Fault, got {type(spec).__name__}")
            unknown = sorted(set(spec) - {"actuator", "time", "kind", "value"})
            if unknown:
                raise ValueError(f"fault: unknown key(s) {unknown}; expected actuator, time, "
                                 f"kind and (for loss) value")
            for key in ("actuator", "time", "kind"):
                if key not in spec:
                    raise ValueError(f"fault: missing key {key!r}")
            act = spec["actuator"]
            if isinstance(act, bool) or not isinstance(act, (int, np.integer)):
                raise ValueError(f"fault: 'actuator' must be an integer index, got {act!r}")
            try:
                t, value = float(spec["time"]), float(spec.get("value", 0.0))
            except (TypeError, ValueError):
                raise ValueError("fault: 'time' and 'value' must be numbers") from None
            fault = cls(int(act), t, str(spec["kind"]), value)
        if fault is None:
            return None
        if fault.kind not in FAULT_KINDS:
            raise ValueError(f"fault: 'kind' must be one of {FAULT_KINDS}, got {fault.kind!r}")
        if not 0 <= fault.actuator < vehicle.n_u:
            raise ValueError(f"fault: 'actuator' must lie in 0..{vehicle.n_u - 1}, got "
                             f"{fault.actuator}")
        if not (math.isfinite(fault.time) and fault.time >= 0):
            raise ValueError(f"fault: 'time' must be finite and >= 0, got {fault.time}")
        if fault.kind == "loss" and not 0 <= fault.value <= 1:
            raise ValueError(f"fault: 'value' (remaining effectiveness) must lie in [0, 1], got "
                             f"{fault.value}")
        return fault

    def health(self, n_u: int) -> np.ndarray:
        """Actuator health after the onset, ``(n_u,)``."""
        h = np.ones(n_u)
        h[self.actuator] = self.value if self.kind == "loss" else 0.0
        return h


class Flight:
    """A batch of aircraft stepped through the one flight step.

    Args:
        vehicle: The vehicle.
        batch: Number of independent instances.
        dt: Control period [s] (default the vehicle's).
        actuator_dynamics: Pass commands through the actuator model (else they act at once,
            clipped to the position limits).
        actuators: A prepared actuator model (e.g. randomised), ``batch`` instances; default
            the vehicle's nominal one.
        substeps: RK4 steps per period.
        incremental: Allocate in the INDI form on the measured pseudo-control.
        fault: A :class:`Fault` (or its dict), applied to every instance.
        fault_known: Tell the allocator the fault's health.
        plant: The aircraft flown when it is not ``vehicle`` (the model the loop was built
            on); None flies the model.

    Attributes:
        x: True states, ``(batch, n_x)``.
        x_measured: What the loop measures, ``(batch, n_x)`` (``x`` without a plant's
            sensor effects).
        u: Actuator positions, ``(batch, n_u)``.
        cmd: The last commands, ``(batch, n_u)`` (the centre of the next rate box).
        steps: Periods flown since each instance's reset, ``(batch,)``.
        wind: The air each instance meets (:class:`~tiltbench.control.wind.WindField`), when
            the plant flies in a wind; None otherwise.
        compiled: Whether a period is one compiled call (:func:`advance_flight`, with the
            vehicle's compiled RK4); else the same kernels run around RK4 in numpy (no C
            compiler).
    """

    def __init__(self, vehicle: Vehicle, batch: int = 1, dt: float | None = None, *,
                 actuator_dynamics: bool = True, actuators: ActuatorModel | None = None,
                 substeps: int = 1, incremental: bool = False, fault: Any = None,
                 fault_known: bool = True, plant: Plant | None = None) -> None:
        self.vehicle = vehicle
        if plant is not None and (not isinstance(plant, Plant) or plant.vehicle.name !=
                                  vehicle.name):
            raise ValueError(f"plant: expected a Plant of the {vehicle.name}, got {plant!r}")
        self.plant = plant
        self.batch = int(batch)
        self.dt = vehicle.control_dt if dt is None else float(dt)
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"dt: must be a positive control period, got {dt!r}")
        self.actuator_dynamics = bool(actuator_dynamics)
        self.incremental = bool(incremental)
        self.fault = Fault.parse(fault, vehicle)
        self.fault_known = bool(fault_known)
        self.stepper = FastStepper(vehicle if plant is None else plant.vehicle, substeps)
        n_x, n_u = vehicle.n_x, vehicle.n_u
        self._senses = plant is not None and plant.senses
        self._servos = plant is not None and plant.servos
        self.wind = (WindField(plant.wind, self.dt, self.batch)
                     if plant is not None and plant.wind is not None else None)
        self._noise_rng = np.random.default_rng(0 if plant is None else plant.seed)
        # a correlated measurement error: its state and the Gauss-Markov step's factors
        tau = np.zeros(n_x) if plant is None else plant.noise_correlation
        self._correlated = bool(np.any(tau > 0))
        self._keep = np.where(tau > 0, np.exp(-self.dt / np.where(tau > 0, tau, 1.0)), 0.0)
        self._fresh = np.sqrt(1.0 - self._keep ** 2)
        self._error = np.zeros((batch, n_x))
        delay = 0 if plant is None else plant.sensor_delay
        self._history = np.zeros((batch, delay + 1, n_x))  # a ring over the last periods
        self._slot = np.zeros(1, dtype=np.int64)  # where the newest state sits
        imu = 0 if plant is None else plant.imu_delay
        # INDI's measurements of the last periods (a ring like the state's), when delayed
        self._imu = np.zeros((batch, imu + 1, vehicle.n_v)) if imu and self.incremental else None
        self._imu_slot = 0
        self._play = np.zeros((batch, n_u))  # backlash outputs
        self.x = np.zeros((batch, n_x))
        self.x_measured = np.zeros((batch, n_x)) if self._senses else self.x
        self.u = np.zeros((batch, n_u))
        self.u_physical = np.zeros((batch, n_u)) if self._servos else self.u
        self.cmd = np.zeros((batch, n_u))
        self.rates = np.zeros((batch, n_u))
        self.accels = np.zeros((batch, n_u))
        self.steps = np.zeros(batch, dtype=np.int64)
        self.stuck = np.full((batch, n_u), np.nan)
        self._rate = vehicle.rate_limit
        self._motor = np.array([unit != "rad" for unit in vehicle.actuator_units])
        self.act = actuators
        if self.act is None and self.actuator_dynamics:
            self.act = ActuatorModel(vehicle.actuator_channels(), vehicle.lower, vehicle.upper,
                                     self.dt, batch=batch)
        # the period's inputs (period_inputs fills them) and the record that holds them
        self._draw = np.zeros((batch, n_x))
        self._wind_now = np.zeros((batch, 3))
        self._extra = np.zeros((batch, n_x))
        self._extra_set = False  # _extra holds a term (to be zeroed when none is given)
        self._record: FlightRecord | None = None  # record(), built on first use
        self._record_key: tuple | None = None
        self.compiled = self.stepper.compiled

    def reset_instance(self, i: int, x0: np.ndarray, u0: np.ndarray,
                       scales: np.ndarray | None = None, measure: bool = True) -> None:
        """Start instance ``i`` at ``(x0, u0)`` at rest.

        Args:
            i: The instance.
            x0: States, ``(n_x,)``.
            u0: Actuator positions, ``(n_u,)``.
            scales: Randomised actuators' factors (``ActuatorModel.reset_instance``).
            measure: Draw the first measurement's noise (False: measure the true state and
                draw nothing, for a fill before the first episode, so the noise of that
                episode is the noise a loop built and reset once would see).
        """
        self.x[i] = x0
        self.u[i] = u0
        self.cmd[i] = u0
        if self._servos:
            self._play[i] = u0
            self.u_physical[i] = u0 + self.plant.servo_offset
        if self._senses:
            self._history[i] = x0
            self.x_measured[i] = self._measure(np.asarray(x0, float), i) if measure else x0
        self.rates[i] = 0.0
        self.accels[i] = 0.0
        self.steps[i] = 0
        self.stuck[i] = np.nan
        if self.act is not None:
            self.act.reset_instance(i, u0, scales)
        if self.wind is not None:
            self.wind.reset_instance(i)
        if self._imu is not None:  # at rest before the start
            self._imu[i] = self._indi_now(np.array([i]))[0]

    def _measure(self, x: np.ndarray, i: int) -> np.ndarray:
        """A first measurement of instance ``i``'s true states ``x`` ``(n_x,)`` at a reset.

        A correlated error starts from its stationary distribution (a period's measurement
        is :func:`sense`'s).
        """
        draw = self.plant.sensor_noise * self._noise_rng.standard_normal(x.shape)
        self._error[i] = draw
        return x + draw

    def time(self, i: int) -> float:
        """Time of instance ``i`` since its reset [s]."""
        return float(self.steps[i] * self.dt)

    def health(self, i: int) -> np.ndarray | None:
        """Actuator health of instance ``i`` now (None before a fault)."""
        f = self.fault
        if f is None or self.steps[i] * self.dt < f.time:
            return None
        return f.health(self.vehicle.n_u)

    def outer(self, i: int, outer: Any, reference: np.ndarray) -> np.ndarray:
        """Run an outer loop ``outer(t, x, u, reference) -> (x, u)`` on instance ``i``.

        Its scheduled states (the tiltrotor's rotor tilt) are written into the instance; the
        returned actuators — what the allocator should start from, with the outer loop's
        commands in the held actuators — are limited to the rate box around the previous
        command. Pass them to :meth:`allocate` as ``u0``.
        """
        rows = np.array([i])
        x, u0 = outer(self.time(i), self.x[i], self.u[i], reference)
        return self._outer_commit(rows, self.x[rows], self.u[rows], np.asarray(x)[None],
                                  np.asarray(u0)[None])[0]

    def _outer_commit(self, rows: np.ndarray, x_in: np.ndarray, u_in: np.ndarray,
                      x: np.ndarray, u0: np.ndarray) -> np.ndarray:
        """Write the outer loops' states into ``rows``; their actuators, rate-limited."""
        if self._senses:  # a scheduled state is known exactly: the loop sets it
            self.x_measured[rows] = np.where(x != x_in, x, self.x_measured[rows])
        self.x[rows] = x
        step = self._rate * self.dt
        cmd = self.cmd[rows]
        return np.where(u0 != u_in, np.clip(u0, cmd - step, cmd + step), u0)

    def outer_rows(self, rows: np.ndarray, loops: list[Any],
                   reference: np.ndarray) -> np.ndarray:
        """:meth:`outer` of every row of ``rows`` (its loop ``loops[k]``), ``(k, n_u)``.

        Loops whose class has ``rows(loops, t, x, u, reference)`` (a batched form, e.g.
        :meth:`~tiltbench.control.tiltrotor.TransitionOuterLoop.rows`) run in one call; others
        one by one. Equal to :meth:`outer` row by row.
        """
        kind = type(loops[0]) if len(loops) else None
        batched = getattr(kind, "rows", None)
        if batched is None or any(type(lp) is not kind for lp in loops):
            return np.array([self.outer(i, lp, r)
                             for i, lp, r in zip(rows, loops, reference, strict=True)]
                            ).reshape(len(rows), self.vehicle.n_u)
        x_in, u_in = self.x[rows], self.u[rows]
        x, u0 = batched(loops, self.steps[rows] * self.dt, x_in, u_in, reference)
        return self._outer_commit(rows, x_in, u_in, x, u0)

    def allocate(self, i: int, allocator: Allocator, v: np.ndarray,
                 u0: np.ndarray | None = None) -> AllocationResult:
        """Allocation of instance ``i`` for the demand ``v`` ``(n_v,)``.

        The allocator gets ``dt`` and the previous command (so its answer respects the rate
        limits), the fault's health when it is known, and for INDI the measured
        pseudo-control. ``u0`` (default the actuator positions) is :meth:`outer`'s answer
        when an outer loop runs.
        """
        x = self.x_measured[i]
        h = self.health(i) if self.fault_known else None
        ydot0 = self._indi_measured(np.array([i]))[0] if self.incremental else None
        return allocator.allocate(v, u0=self.u[i] if u0 is None else u0, x=x, dt=self.dt,
                                  health=h, ydot0=ydot0, u_prev=self.cmd[i])

    def allocate_rows(self, rows: np.ndarray, allocators: BatchAllocator, v: np.ndarray,
                      u0: np.ndarray | None = None) -> AllocationResult:
        """:meth:`allocate` for the instances ``rows`` at once (a batched result over them).

        ``v`` ``(k, n_v)``; ``u0`` ``(k, n_u)`` (default the rows' actuator positions).
        Row ``j`` equals ``allocate(rows[j], allocators.allocators[rows[j]], v[j], u0[j])``;
        with a compiled row solve (``allocators.compiled``) all rows are one call.
        """
        n_u = self.vehicle.n_u
        h = None
        f = self.fault
        if self.fault_known and f is not None:
            on = self.steps[rows] * self.dt >= f.time
            if on.any():
                h = np.ones((len(rows), n_u))
                h[on] = f.health(n_u)
        ydot0 = self._indi_measured(rows) if self.incremental else None
        return allocators.allocate(rows, v, self.u[rows] if u0 is None else u0,
                                   self.x_measured[rows], self.dt, h, ydot0, self.cmd[rows])

    def _indi_now(self, rows: np.ndarray) -> np.ndarray:
        """The airframe's pseudo-control now (an IMU's): true state, physical positions."""
        return self.stepper.measured_pseudo_controls(
            self.x[rows], self.u_physical[rows], self.rates[rows], self.accels[rows],
            None if self.wind is None else self.wind.velocity[rows])

    def _indi_measured(self, rows: np.ndarray) -> np.ndarray:
        """INDI's ``ẏ0`` of ``rows``, ``(k, n_v)``: now, or ``plant.imu_delay`` periods ago."""
        if self._imu is None:
            return self._indi_now(rows)
        return self._imu[rows, (self._imu_slot + 1) % self._imu.shape[1]]

    def advance(self, cmd: np.ndarray, extra: np.ndarray | None = None) -> np.ndarray:
        """Fly one control period with the commands ``cmd`` ``(batch, n_u)``.

        Faults act on the commands and the delivered positions, the servos on what the
        airframe gets, the sensors on what the loop measures next (:func:`advance_flight`);
        ``extra`` is a constant term of the state derivative ``(batch, n_x)`` (external
        moments over the inertia).

        Returns:
            The actuator positions applied over the period, ``(batch, n_u)``.
        """
        cmd = np.ascontiguousarray(np.broadcast_to(cmd, self.u.shape), dtype=float)
        rec = self.period_inputs(extra)
        outputs = self.period_outputs()
        x, out = outputs[0], outputs[1:]
        if self.compiled:
            advance_flight(cmd, rec, self.u, x, out)
        else:  # the same kernels around RK4 in numpy
            kept, new, rate, accel, measured, physical = out
            actuate(cmd, rec, self.u, kept, new, rate, accel, physical)
            x[:] = self.stepper.step(x, physical if self._servos else new, rate, accel,
                                     self._extra, self.dt, self._wind_now)
            sense(rec, x, measured)
        return self.commit(outputs)

    def period_inputs(self, extra: np.ndarray | None = None) -> FlightRecord:
        """Fill this period's inputs of :meth:`record` and return it.

        Draws the sensor noise (with sensors) and moves the wind on (in a wind), each from
        its own generator; ``extra`` ``(batch, n_x)`` is a constant term of the state
        derivative (None: none).
        """
        rec = self.record()
        if self._senses:
            self._noise_rng.standard_normal(out=self._draw)
        if self.wind is not None:
            self._wind_now[:] = self.wind.advance()  # this period's air
        if extra is not None:
            self._extra[:] = extra
            self._extra_set = True
        elif self._extra_set:
            self._extra.fill(0.0)
            self._extra_set = False
        return rec

    def period_outputs(self) -> tuple[np.ndarray, ...]:
        """Fresh arrays for a period to write (:func:`advance_flight`'s ``x`` and ``out``).

        ``(x, kept, new, rate, accel, measured, physical)``: ``x`` starts as a copy of the
        flight's state (advanced in place), ``measured`` is ``x`` without sensors and
        ``physical`` is ``new`` without servos. After the period, :meth:`commit` makes them
        the flight's.
        """
        x = self.x.copy()
        kept, new, rate, accel = (np.empty(self.u.shape) for _ in range(4))
        return (x, kept, new, rate, accel, np.empty(x.shape) if self._senses else x,
                np.empty(new.shape) if self._servos else new)

    def commit(self, outputs: tuple[np.ndarray, ...]) -> np.ndarray:
        """Make a period's ``outputs`` (:meth:`period_outputs`) the flight's; returns ``u``."""
        x, kept, new, rate, accel, measured, physical = outputs
        self.cmd = kept
        if self.act is not None:  # fresh arrays each period, as ActuatorModel.step's
            self.act.rate, self.act.accel = rate, accel
        self.x, self.x_measured = x, measured
        self.u, self.u_physical = new, physical
        if self._imu is not None:
            self._imu_slot = (self._imu_slot + 1) % self._imu.shape[1]
            self._imu[:, self._imu_slot] = self._indi_now(np.arange(self.batch))
        return new

    def __getstate__(self) -> dict[str, Any]:
        """Pickle without the :data:`FLIGHT` record (built again on use)."""
        return {**self.__dict__, "_record": None, "_record_key": None}

    def record(self) -> FlightRecord:
        """The :data:`FLIGHT` record a period reads.

        Built again whenever the actuator model has replaced one of its arrays (a reset, a
        longer delay), else the same record.
        """
        act = self.act
        key = None if act is None else act.record()
        rec = self._record
        if rec is not None and key is self._record_key:
            return rec
        veh, n_u = self.vehicle, self.vehicle.n_u
        if key is None:  # no model: a record of its shape that nothing reads
            zeros = np.zeros((self.batch, n_u))
            key = ACTUATORS.make(lower=veh.lower, upper=veh.upper, hist=np.zeros((1, 1, 1)),
                                 idx=np.zeros((1, 1, 2), dtype=np.int64),
                                 num=np.zeros((1, 1, 3)), den=np.zeros((1, 1, 3)), y1=zeros,
                                 y2=zeros, rate_limits=zeros, dt=self.dt)
        f, plant = self.fault, self.plant
        fault = dict(fault_kind=-1, fault_actuator=0, fault_time=math.inf,
                     fault_health=np.ones(n_u)) if f is None else dict(
            fault_kind=FAULT_KINDS.index(f.kind), fault_actuator=f.actuator,
            fault_time=f.time, fault_health=f.health(n_u))
        zeros_u, zeros_x = np.zeros(n_u), np.zeros(veh.n_x)
        self._record = FLIGHT.make(
            lower=veh.lower, upper=veh.upper, has_act=act is not None, act=key,
            rk4=self.stepper.step_address,
            dt=self.dt, rates=self.rates, accels=self.accels, steps=self.steps, **fault,
            motor=self._motor, stuck=self.stuck, servos=self._servos, play=self._play,
            offset=zeros_u if plant is None else plant.servo_offset,
            half_play=zeros_u if plant is None else 0.5 * plant.backlash,
            senses=self._senses, history=self._history, slot=self._slot,
            sigma=zeros_x if plant is None else plant.sensor_noise,
            correlated=self._correlated, keep=self._keep, fresh=self._fresh,
            error=self._error, draw=self._draw, wind=self._wind_now, extra=self._extra)
        self._record_key = None if act is None else key
        return self._record
