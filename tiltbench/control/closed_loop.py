"""The classical closed loop and the one trajectory log of every run.

``controller → pseudo-control → allocator → actuator commands → actuator dynamics → vehicle``,
at the control rate, through the one flight step (:class:`~tiltbench.control.flight.Flight`)
that the environments and policy rollouts use too, logging everything the metrics need in a
:class:`TrajectoryLog` built by a :class:`LogRecorder`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tiltbench.allocators.base import Allocator
from tiltbench.control.flight import Flight
from tiltbench.control.plant import Plant
from tiltbench.vehicles.base import Vehicle
from tiltbench.vehicles.compiled import fast_model
from tiltbench.vehicles.scenario import Scenario


@dataclass
class TrajectoryLog:
    """One closed-loop run, sampled at the control rate (``N`` samples).

    Attributes:
        t: Time [s], ``(N,)``.
        x: State at each sample, ``(N, n_x)``.
        reference: Reference, ``(N, n_ref)``; channel names in ``channels``.
        v_demand: Pseudo-control asked of the allocator, ``(N, n_v)``.
        v_allocated: Pseudo-control of the allocator's command through the nonlinear model.
        v_actual: Pseudo-control of the actual actuator positions (after their dynamics).
        u_command: Allocator commands, ``(N, n_u)``.
        u: Actuator positions applied over each period, ``(N, n_u)``.
        solve_time: Allocator wall time per call [s], ``(N,)``.
        iterations: Allocator iterations, ``(N,)``.
        status: Allocator statuses, ``(N,)``.
        channels: Reference channel names.
        commanded: Mask of the channels the scenario commands.
        meta: Vehicle, allocator and scenario names, control period and the like.
        terminated: True when the run left the envelope (the log then ends early).
    """

    t: np.ndarray
    x: np.ndarray
    reference: np.ndarray
    v_demand: np.ndarray
    v_allocated: np.ndarray
    v_actual: np.ndarray
    u_command: np.ndarray
    u: np.ndarray
    solve_time: np.ndarray
    iterations: np.ndarray
    status: np.ndarray
    channels: tuple[str, ...]
    commanded: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)
    terminated: bool = False

    def channel(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """``(measured, reference)`` of a reference channel (measured from the state)."""
        i = self.channels.index(name)
        return self.x[:, self.meta["state_index"][i]], self.reference[:, i]


class LogRecorder:
    """Collects one run sample by sample and builds its :class:`TrajectoryLog`.

    Args:
        vehicle: The vehicle (its compiled model gives the pseudo-controls of the commands and
            of the applied positions).
        channels: Reference channel names.
        commanded: Mask of the commanded channels.
        meta: The log's metadata.
    """

    FIELDS = ("t", "x", "ref", "vd", "va", "vr", "uc", "u", "st", "it", "status")

    def __init__(self, vehicle: Vehicle, channels: tuple[str, ...], commanded: np.ndarray,
                 meta: dict[str, Any]) -> None:
        self.model = fast_model(vehicle)
        self.channels, self.commanded, self.meta = tuple(channels), commanded, meta
        self.rows: dict[str, list] = {k: [] for k in self.FIELDS}

    def add(self, t: float, x: np.ndarray, reference: np.ndarray, v_demand: np.ndarray,
            u_command: np.ndarray, applied: np.ndarray, solve_time: float, iterations: int,
            status: str, v_allocated: np.ndarray | None = None) -> None:
        """One sample: the state the decision saw, what was asked and what was applied."""
        r = self.rows
        r["t"].append(t)
        r["x"].append(np.array(x, dtype=float))
        r["ref"].append(np.array(reference, dtype=float))
        r["vd"].append(np.array(v_demand, dtype=float))
        r["va"].append(self.model.value(x, u_command) if v_allocated is None else v_allocated)
        r["vr"].append(self.model.value(x, applied))
        r["uc"].append(np.array(u_command, dtype=float))
        r["u"].append(np.array(applied, dtype=float))
        r["st"].append(solve_time)
        r["it"].append(iterations)
        r["status"].append(status)

    def build(self, terminated: bool) -> TrajectoryLog:
        """The :class:`TrajectoryLog` of the samples so far."""
        a = {k: np.array(v) for k, v in self.rows.items()}
        return TrajectoryLog(
            t=a["t"], x=a["x"], reference=a["ref"], v_demand=a["vd"], v_allocated=a["va"],
            v_actual=a["vr"], u_command=a["uc"], u=a["u"], solve_time=a["st"],
            iterations=a["it"], status=a["status"].astype(object), channels=self.channels,
            commanded=self.commanded, meta=self.meta, terminated=terminated)


def run_closed_loop(vehicle: Vehicle, controller: Callable[[np.ndarray, np.ndarray], np.ndarray],
                    allocator: Allocator, scenario: Scenario, *, dt: float | None = None,
                    actuator_dynamics: bool = True, x0: np.ndarray | None = None,
                    u0: np.ndarray | None = None, state_index: tuple[int, ...] | None = None,
                    envelope: Callable[[np.ndarray], bool] | None = None,
                    fault: Any = None, substeps: int = 1, incremental: bool = False,
                    outer_loop: Callable[[float, np.ndarray, np.ndarray, np.ndarray],
                                         tuple[np.ndarray, np.ndarray]] | None = None,
                    rng: np.random.Generator | None = None,
                    actuator_spread: float = 0.0, plant: Plant | None = None) -> TrajectoryLog:
    """Fly a scenario with a controller and an allocator.

    Args:
        vehicle: The vehicle.
        controller: ``controller(x (1, n_x), reference (1, n_ref)) -> v (1, n_v)``; its
            ``reset()`` is called first when it has one.
        allocator: Any allocator of the registry.
        scenario: Reference profile.
        dt: Control period [s] (default the vehicle's); the allocator gets it, so the rate
            limits bound consecutive commands (seed 002 eq. 5).
        actuator_dynamics: Pass the commands through the vehicle's actuator model.
        x0: Initial state (default the trim).
        u0: Initial actuators (default the trim).
        state_index: State element measured by each reference channel (default: the state
            named like the channel).
        envelope: ``envelope(x) -> True`` while inside; the run stops when it returns False.
        fault: An actuator fault (:class:`~tiltbench.control.flight.Fault` or its dict), told
            to the allocator.
        substeps: RK4 steps per control period.
        incremental: INDI: pass the measured pseudo-control (the full model's, at the actual
            actuator state) to the allocator as ``ydot0``.
        outer_loop: ``outer_loop(t, x, u, reference) -> (x, u)`` run first each period: sets
            what the allocator does not (a scheduled state such as the tiltrotor's rotor tilt,
            a held actuator such as its ``T_m``, which the allocator then keeps).
        rng: Random generator for a randomised actuator model.
        actuator_spread: Relative spread of the actuator bandwidth, delay and rate limit drawn
            with ``rng`` (domain randomisation; 0 = the nominal model).
        plant: Fly this aircraft (:mod:`tiltbench.control.plant`: other parameters, sensor
            noise and delay, servo offsets and backlash) with the loop built on ``vehicle``;
            the log holds the true states, the controller and allocator see the measured.

    Returns:
        The :class:`TrajectoryLog`.
    """
    dt = vehicle.control_dt if dt is None else float(dt)
    n = int(round(scenario.duration / dt))
    xt, ut = vehicle.trim()
    x_start = xt if x0 is None else np.asarray(x0, float)
    u_start = ut if u0 is None else np.asarray(u0, float)
    if state_index is None:
        state_index = tuple(vehicle.state_names.index(c) for c in scenario.channels)
    act = (vehicle.actuator_model(dt, rng=rng, spread=actuator_spread) if actuator_dynamics
           else None)
    flight = Flight(vehicle, 1, dt, actuator_dynamics=actuator_dynamics, actuators=act,
                    substeps=substeps, incremental=incremental, fault=fault, plant=plant)
    flight.reset_instance(0, x_start, u_start)
    for part in (controller, outer_loop):
        if hasattr(part, "reset"):
            part.reset()
    allocator.reset()
    rec = LogRecorder(vehicle, scenario.channels, scenario.commanded_mask,
                      {"vehicle": vehicle.name, "allocator": allocator.name,
                       "scenario": scenario.name, "dt": dt, "state_index": state_index,
                       "actuator_dynamics": actuator_dynamics, "incremental": incremental,
                       "plant": None if plant is None else plant.describe()})
    terminated = False
    for k in range(n):
        t = k * dt
        ref = scenario.reference(t)
        # the outer loop first: the controller sees its scheduled state
        u_start = None if outer_loop is None else flight.outer(0, outer_loop, ref)
        x = flight.x[0].copy()
        seen = flight.x_measured[0].copy() if plant is not None else x
        v = np.asarray(controller(seen[None, :], ref[None, :]))[0]
        res = flight.allocate(0, allocator, v, u_start)
        applied = flight.advance(res.u[None, :])[0]
        rec.add(t, x, ref, v, res.u, applied, res.solve_time, res.iterations, res.status,
                v_allocated=res.achieved)
        x_new = flight.x[0]
        if not np.all(np.isfinite(x_new)) or (envelope is not None and not envelope(x_new)):
            terminated = True
            break
    return rec.build(terminated)
