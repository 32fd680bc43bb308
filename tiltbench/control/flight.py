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
* :meth:`Flight.advance` — faults, actuator dynamics and one RK4 period of the full dynamics.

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
from tiltbench.vehicles.actuators import ActuatorModel, _step_kernel
from tiltbench.vehicles.base import Vehicle
from tiltbench.vehicles.compiled import FastStepper, call_step_batch

FAULT_KINDS = ("failed", "stuck", "stuck_lower", "stuck_upper", "loss")
"""``failed``: a motor stops (no thrust) or a servo freezes where it is; ``stuck``: the
actuator freezes where it is; ``stuck_lower`` / ``stuck_upper``: it jams at that position
limit; ``loss``: only ``value`` of every commanded change is delivered."""


@structref.register
class PlainFlightType(RecordType):
    """Numba type of :data:`PLAIN_FLIGHT`'s records."""


class PlainFlight(structref.StructRefProxy):
    """What :func:`advance_plain` reads and no period replaces (:data:`PLAIN_FLIGHT`)."""


@numba.njit(cache=True)
def _new_plain_flight(lower, upper, has_act, hist, idx, num, den, y1, y2, rate_limits, act_dt,
                      rk4, dt, zeros_u, zeros_x, zeros_w, rates, accels, steps
                      ):  # pragma: no cover
    return PlainFlight(lower, upper, has_act, hist, idx, num, den, y1, y2, rate_limits, act_dt,
                       rk4, dt, zeros_u, zeros_x, zeros_w, rates, accels, steps)


PLAIN_FLIGHT = Record("plain flight", {
    "lower": "f8[:]", "upper": "f8[:]",  # the actuator bounds
    "has_act": "b1",  # an actuator model (else the commands are clipped to the bounds)
    # the actuator model's state and coefficients (vehicles.actuators._step_kernel)
    "hist": "f8[:, :, :]", "idx": "i8[:, :, :]", "num": "f8[:, :, :]", "den": "f8[:, :, :]",
    "y1": "f8[:, :]", "y2": "f8[:, :]", "rate_limits": "f8[:, :]", "act_dt": "f8",
    "rk4": "i8", "dt": "f8",  # the compiled RK4's address and the period [s]
    "zeros_u": "f8[:, :]", "zeros_x": "f8[:, :]", "zeros_w": "f8[:, :]",
    # the flight's rate, acceleration and step-count buffers, written in place
    "rates": "f8[:, :]", "accels": "f8[:, :]", "steps": "i8[:]",
}, PlainFlight, PlainFlightType, _new_plain_flight)
"""The record of a plain flight's constants (:meth:`Flight.plain_record`)."""


@numba.njit(cache=True)
def advance_plain(cmd, f, x, kept, new, rate, accel):  # pragma: no cover
    """:meth:`Flight.advance` of a flight without faults, servos or sensors, compiled.

    ``f`` is the flight's :data:`PLAIN_FLIGHT` record. ``kept`` receives a copy of the
    commands ``cmd`` ``(B, n_u)``; the actuator model
    (:func:`~tiltbench.vehicles.actuators._step_kernel`, its state in place) or, without
    one, the clip to the bounds gives the positions ``new`` (and ``rate``, ``accel``, copied
    into the flight's buffers); the compiled RK4 advances ``x`` ``(B, n_x)`` in place; the
    step counts grow by one.
    """
    nb, nu = cmd.shape
    for b in range(nb):
        for j in range(nu):
            kept[b, j] = cmd[b, j]
    if f.has_act:
        _step_kernel(cmd, f.lower, f.upper, f.hist, f.idx, f.num, f.den, f.y1, f.y2,
                     f.rate_limits, f.act_dt, new, rate, accel)
        for b in range(nb):
            for j in range(nu):
                f.rates[b, j] = rate[b, j]
                f.accels[b, j] = accel[b, j]
        ud, udd = rate, accel
    else:
        for b in range(nb):
            for j in range(nu):
                new[b, j] = min(max(cmd[b, j], f.lower[j]), f.upper[j])
        ud, udd = f.zeros_u, f.zeros_u
    call_step_batch(f.rk4, nb, x.ctypes.data, new.ctypes.data, ud.ctypes.data, udd.ctypes.data,
                    f.zeros_x.ctypes.data, f.dt, f.zeros_w.ctypes.data)
    steps = f.steps
    for b in range(nb):
        steps[b] += 1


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
        self._keep = (np.where(tau > 0, np.exp(-self.dt / np.where(tau > 0, tau, 1.0)), 0.0)
                      if np.any(tau > 0) else None)
        self._fresh = None if self._keep is None else np.sqrt(1.0 - self._keep ** 2)
        self._error = np.zeros((batch, n_x))
        delay = 0 if plant is None else plant.sensor_delay
        self._history = np.zeros((batch, delay + 1, n_x))  # a ring over the last periods
        self._slot = 0  # where the newest state sits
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
        self.steps = np.zeros(batch, dtype=int)
        self.stuck = np.full((batch, n_u), np.nan)
        self._rate = vehicle.rate_limit
        self._motor = np.array([unit != "rad" for unit in vehicle.actuator_units])
        self.act = actuators
        if self.act is None and self.actuator_dynamics:
            self.act = ActuatorModel(vehicle.actuator_channels(), vehicle.lower, vehicle.upper,
                                     self.dt, batch=batch)
        # no fault, servo or sensor model: a period is one compiled call (advance_plain)
        self.plain = (self.fault is None and not self._servos and not self._senses
                      and self.wind is None and self.stepper.compiled)
        self._zeros_u = np.zeros((batch, n_u))
        self._zeros_x = np.zeros((batch, n_x))
        self._zeros_w = np.zeros((batch, 3))
        self._plain: PlainFlight | None = None  # plain_record(), built on first use
        self._plain_key: tuple | None = None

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

    def _measure(self, x: np.ndarray, i: int | None = None) -> np.ndarray:
        """A measurement of true states ``x`` (noise only; the delay is the history's).

        ``x`` is instance ``i``'s ``(n_x,)`` (a reset: a correlated error starts from its
        stationary distribution) or the batch's ``(batch, n_x)`` (a period: the error
        ``e ← a e + √(1 − a²) σ w``, ``a = exp(−dt / τ)``; white where ``τ = 0``).
        """
        draw = self.plant.sensor_noise * self._noise_rng.standard_normal(x.shape)
        if self._keep is None:  # white noise
            return x + draw
        if i is not None:
            self._error[i] = draw
            return x + draw
        self._error = self._keep * self._error + self._fresh * draw
        return x + self._error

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

        Faults act on the commands and the delivered positions; ``extra`` is a constant term
        of the state derivative ``(batch, n_x)`` (external moments over the inertia).

        Returns:
            The actuator positions applied over the period, ``(batch, n_u)``.
        """
        if self.plain and extra is None and np.shape(cmd) == self.u.shape:
            cmd = np.ascontiguousarray(cmd, dtype=float)
            outputs = self.plain_outputs()
            advance_plain(cmd, self.plain_record(), *outputs)
            return self.plain_commit(outputs)
        veh = self.vehicle
        cmd = np.array(cmd, dtype=float)  # a copy: resets write into self.cmd in place
        self.cmd = cmd
        on = None if self.fault is None else self.steps * self.dt >= self.fault.time
        if on is not None and on.any():
            cmd = self._faulty_commands(cmd, on)
        if self.act is not None:
            new = self.act.step(cmd, check=False)
            rate, accel = self.act.rate, self.act.accel
            self.rates[:] = rate
            self.accels[:] = accel
        else:
            new, rate, accel = np.clip(cmd, veh.lower, veh.upper), None, None
        if on is not None and on.any():
            self._faulty_positions(cmd, new, on)
        phys = new
        if self._servos:  # the airframe gets the backlash-lagged, offset positions
            half = 0.5 * self.plant.backlash
            self._play = np.clip(self._play, new - half, new + half)
            phys = self._play + self.plant.servo_offset
        wind = None if self.wind is None else self.wind.advance()  # this period's air
        self.x = self.stepper.step(self.x, phys, rate, accel, extra, self.dt, wind)
        self.u = new
        self.u_physical = phys
        self._sense()
        self.steps += 1
        return new

    def _faulty_commands(self, cmd: np.ndarray, on: np.ndarray) -> np.ndarray:
        """The commands the faulty actuator receives, for the instances where it is on."""
        f, veh = self.fault, self.vehicle
        j = f.actuator
        cmd = cmd.copy()
        for i in np.flatnonzero(on):
            if f.kind == "failed" and self._motor[j]:
                cmd[i, j] = veh.lower[j]  # a dead motor: commanded off (zeroed later)
            elif f.kind in ("failed", "stuck"):
                if np.isnan(self.stuck[i, j]):
                    self.stuck[i, j] = self.u[i, j]
                cmd[i, j] = self.stuck[i, j]
            elif f.kind in ("stuck_lower", "stuck_upper"):
                cmd[i, j] = veh.lower[j] if f.kind == "stuck_lower" else veh.upper[j]
        return cmd

    def _faulty_positions(self, cmd: np.ndarray, new: np.ndarray, on: np.ndarray) -> None:
        """Where the faulty actuator got to (``new`` in place), where the fault is on."""
        f = self.fault
        j = f.actuator
        if f.kind == "failed" and self._motor[j]:
            new[on, j] = 0.0  # no thrust, whatever the speed limit says
        elif f.kind in ("stuck_lower", "stuck_upper"):
            new[on, j] = cmd[on, j]  # jammed at the limit from the onset
            if self.act is not None:
                self.act.y1[on, j] = cmd[on, j]
        elif f.kind == "loss":
            h = f.health(self.vehicle.n_u)
            for i in np.flatnonzero(on):
                new[i] = self.u[i] + h * (new[i] - self.u[i])
                if self.act is not None:
                    self.act.y1[i] = new[i]  # the servo sits where it got to

    def _sense(self) -> None:
        """What the loop measures after a period: the delayed, noisy state (or the true)."""
        if not self._senses:
            self.x_measured = self.x
            return
        n = self._history.shape[1]  # the newest replaces the oldest; the next is now oldest
        self._slot = (self._slot + 1) % n
        self._history[:, self._slot] = self.x
        self.x_measured = self._measure(self._history[:, (self._slot + 1) % n])
        if self._imu is not None:
            self._imu_slot = (self._imu_slot + 1) % self._imu.shape[1]
            self._imu[:, self._imu_slot] = self._indi_now(np.arange(self.batch))

    def __getstate__(self) -> dict[str, Any]:
        """Pickle without the :data:`PLAIN_FLIGHT` record (built again on use)."""
        return {**self.__dict__, "_plain": None, "_plain_key": None}

    def plain_record(self) -> PlainFlight:
        """The :data:`PLAIN_FLIGHT` record :func:`advance_plain` reads.

        Built again whenever the actuator model has replaced one of its arrays (a reset, a
        longer delay), else the same record.
        """
        act = self.act
        key = None if act is None else (act.hist, act.y1, act.y2)
        rec = self._plain
        if rec is not None and (key is None or all(
                a is b for a, b in zip(key, self._plain_key, strict=True))):
            return rec
        if act is None:
            model = dict(lower=self.vehicle.lower, upper=self.vehicle.upper, has_act=False,
                         hist=np.zeros((1, 1, 1)), idx=np.zeros((1, 1, 2), dtype=np.int64),
                         num=np.zeros((1, 1, 3)), den=np.zeros((1, 1, 3)), y1=self._zeros_u,
                         y2=self._zeros_u, rate_limits=self._zeros_u, act_dt=self.dt)
        else:
            model = dict(lower=act.lower, upper=act.upper, has_act=True, hist=act.hist,
                         idx=act._idx, num=act.num, den=act.den, y1=act.y1, y2=act.y2,
                         rate_limits=act.rate_limits, act_dt=float(act.dt))
        self._plain = PLAIN_FLIGHT.make(
            **model, rk4=self.stepper.step_address, dt=self.dt, zeros_u=self._zeros_u,
            zeros_x=self._zeros_x, zeros_w=self._zeros_w, rates=self.rates,
            accels=self.accels, steps=self.steps)
        self._plain_key = key
        return self._plain

    def plain_outputs(self) -> tuple[np.ndarray, ...]:
        """Fresh arrays for :func:`advance_plain` to write, ``(x, kept, new, rate, accel)``.

        ``x`` starts as a copy of the flight's state (advanced in place); after the kernel
        has run, :meth:`plain_commit` makes them the flight's.
        """
        shape = self.u.shape
        return (self.x.copy(), *(np.empty(shape) for _ in range(4)))

    def plain_commit(self, outputs: tuple[np.ndarray, ...]) -> np.ndarray:
        """Make :func:`advance_plain`'s ``outputs`` the flight's state; returns ``u``."""
        x, kept, new, rate, accel = outputs
        self.cmd = kept
        if self.act is not None:  # fresh arrays each period, as ActuatorModel.step's
            self.act.rate, self.act.accel = rate, accel
        self.x = self.x_measured = x
        self.u = self.u_physical = new
        return new
