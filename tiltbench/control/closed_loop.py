"""The closed loop shared by the environments and the evaluation suite.

``controller → pseudo-control → allocator → actuator commands → actuator dynamics → vehicle``,
at the control rate, logging everything the metrics need. An RL policy in an environment and a
classical controller here go through the same allocator, actuator model and integrator.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tiltbench.allocators.base import Allocator
from tiltbench.allocators.fastmodel import FastStepper
from tiltbench.envs.scenarios import Scenario
from tiltbench.vehicles.base import Vehicle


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


def run_closed_loop(vehicle: Vehicle, controller: Callable[[np.ndarray, np.ndarray], np.ndarray],
                    allocator: Allocator, scenario: Scenario, *, dt: float | None = None,
                    actuator_dynamics: bool = True, x0: np.ndarray | None = None,
                    u0: np.ndarray | None = None, state_index: tuple[int, ...] | None = None,
                    envelope: Callable[[np.ndarray], bool] | None = None,
                    health: Callable[[float], np.ndarray | None] | None = None,
                    substeps: int = 1, incremental: bool = False,
                    outer_loop: Callable[[float, np.ndarray, np.ndarray, np.ndarray],
                                         tuple[np.ndarray, np.ndarray]] | None = None,
                    rng: np.random.Generator | None = None,
                    actuator_spread: float = 0.0) -> TrajectoryLog:
    """Fly a scenario with a controller and an allocator.

    Args:
        vehicle: The vehicle.
        controller: ``controller(x (1, n_x), reference (1, n_ref)) -> v (1, n_v)``; its
            ``reset()`` is called first when it has one.
        allocator: Any allocator of the registry.
        scenario: Reference profile.
        dt: Control period [s] (default the vehicle's).
        actuator_dynamics: Pass the commands through the vehicle's actuator model.
        x0: Initial state (default the trim).
        u0: Initial actuators (default the trim).
        state_index: State element measured by each reference channel (default: the state
            named like the channel).
        envelope: ``envelope(x) -> True`` while inside; the run stops when it returns False.
        health: ``health(t) -> array | None`` actuator health over time (fault injection).
        substeps: RK4 steps per control period.
        incremental: INDI: pass the measured pseudo-control (the full model's, at the actual
            actuator state, ``vehicle.measured_pseudo_control``) to the allocator as ``ydot0``.
        outer_loop: ``outer_loop(t, x, u, reference) -> (x, u)`` run first each period: sets
            what the allocator does not (a scheduled state such as the tiltrotor's rotor tilt,
            a held actuator such as its ``T_m``, which the allocator then keeps).
        rng: Random generator for a randomised actuator model.
        actuator_spread: Relative spread of the actuator bandwidth, delay and rate limit drawn
            with ``rng`` (domain randomisation; 0 = the nominal model).

    Returns:
        The :class:`TrajectoryLog`.
    """
    dt = vehicle.control_dt if dt is None else float(dt)
    n = int(round(scenario.duration / dt))
    xt, ut = vehicle.trim()
    x = (xt if x0 is None else np.asarray(x0, float)).copy()
    u_pos = (ut if u0 is None else np.asarray(u0, float)).copy()
    if state_index is None:
        state_index = tuple(vehicle.state_names.index(c) for c in scenario.channels)
    act = (vehicle.actuator_model(dt, rng=rng, spread=actuator_spread) if actuator_dynamics
           else None)
    stepper = FastStepper(vehicle, substeps)
    if act is not None:
        act.reset(u_pos)
    for part in (controller, outer_loop):
        if hasattr(part, "reset"):
            part.reset()
    allocator.reset()
    logs: dict[str, list] = {k: [] for k in ("t", "x", "ref", "vd", "va", "vr", "uc", "u", "st",
                                             "it", "status")}
    terminated = False
    rate = np.zeros(vehicle.n_u)
    accel = np.zeros(vehicle.n_u)
    for k in range(n):
        t = k * dt
        ref = scenario.reference(t)
        if outer_loop is not None:
            x, u_pos = outer_loop(t, x, u_pos, ref)
        v = np.asarray(controller(x[None, :], ref[None, :]))[0]
        h = None if health is None else health(t)
        ydot0 = stepper.measured_pseudo_control(x, u_pos, rate, accel) if incremental else None
        res = allocator.allocate(v, u0=u_pos, x=x, health=h, ydot0=ydot0)
        u_cmd = res.u
        if act is not None:
            u_new = act.step(u_cmd)[0]
            rate, accel = act.rate[0], act.accel[0]
        else:
            u_new = u_cmd
        applied = u_new if h is None else u_pos + h * (u_new - u_pos)
        logs["t"].append(t)
        logs["x"].append(x.copy())
        logs["ref"].append(ref)
        logs["vd"].append(v)
        logs["va"].append(res.achieved)
        logs["vr"].append(allocator.model.value(x, applied))  # compiled: same equations
        logs["uc"].append(u_cmd)
        logs["u"].append(applied)
        logs["st"].append(res.solve_time)
        logs["it"].append(res.iterations)
        logs["status"].append(res.status)
        x = stepper.step(x[None, :], applied[None, :], rate[None, :], accel[None, :], None,
                         dt)[0]
        u_pos = applied
        if not np.all(np.isfinite(x)) or (envelope is not None and not envelope(x)):
            terminated = True
            break
    arr = {k: np.array(v) for k, v in logs.items()}
    return TrajectoryLog(
        t=arr["t"], x=arr["x"], reference=arr["ref"], v_demand=arr["vd"], v_allocated=arr["va"],
        v_actual=arr["vr"], u_command=arr["uc"], u=arr["u"], solve_time=arr["st"],
        iterations=arr["it"], status=arr["status"].astype(object), channels=scenario.channels,
        commanded=scenario.commanded_mask,
        meta={"vehicle": vehicle.name, "allocator": allocator.name, "scenario": scenario.name,
              "dt": dt, "state_index": state_index, "actuator_dynamics": actuator_dynamics,
              "incremental": incremental},
        terminated=terminated)
