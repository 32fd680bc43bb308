"""Controllers and outer loops by name, as the allocators are (``make_allocator``).

A vehicle profile names its classical controller and outer loop (``controller="pvtol_pid"``);
:func:`make_controller` and :func:`make_outer_loop` build them. A controller is
``controller(x (B, n_x), reference (B, n_ref)) -> v (B, n_v)`` with ``reset(batch=1)``; an outer
loop is ``outer(t, x (n_x,), u (n_u,), reference) -> (x, u)`` with ``reset()``, run before the
allocator each period (it writes a scheduled state such as the tiltrotor's rotor tilt, and the
held actuators such as its ``T_m``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from tiltbench.control.indi import QuadPlaneINDI
from tiltbench.control.pid import ChannelPID, PVTOLAttitudeController
from tiltbench.control.tiltrotor import TiltrotorAttitudeController, TransitionOuterLoop
from tiltbench.vehicles.base import Vehicle
from tiltbench.vehicles.profile import get_profile

Factory = Callable[..., Any]

CONTROLLERS: dict[str, Factory] = {
    "pvtol_pid": lambda vehicle, dt, **o: PVTOLAttitudeController(vehicle, dt=dt, **o),
    "quadplane_indi": lambda vehicle, dt, **o: QuadPlaneINDI(**o),
    "tiltrotor_attitude_pid": lambda vehicle, dt, **o: TiltrotorAttitudeController(
        vehicle, dt=dt, **o),
    "channel_pid": lambda vehicle, dt, **o: ChannelPID(vehicle, dt=dt, **o),
}
"""Controller factories ``factory(vehicle, dt, **options)``: seed 000's PID (Tables 3–4),
seed 001's INDI error controller, the tiltrotor's inertia-scaled attitude PID (seed 002) and the
generic per-channel PID."""

OUTER_LOOPS: dict[str, Factory] = {
    "tiltrotor_thrust_vector": lambda vehicle, dt, **o: TransitionOuterLoop(vehicle, dt=dt, **o),
}
"""Outer-loop factories ``factory(vehicle, dt, **options)``."""


def register_controller(name: str, factory: Factory, *, outer: bool = False) -> None:
    """Add a controller (or, with ``outer``, an outer loop) factory under ``name``."""
    (OUTER_LOOPS if outer else CONTROLLERS)[name] = factory


def make_controller(name: str, vehicle: Vehicle, dt: float | None = None,
                    **options: Any) -> Any:
    """Build a registered controller.

    Raises:
        ValueError: for an unknown name.
    """
    return _build(CONTROLLERS, "controller", name, vehicle, dt, options)


def make_outer_loop(name: str, vehicle: Vehicle, dt: float | None = None,
                    **options: Any) -> Any:
    """Build a registered outer loop.

    Raises:
        ValueError: for an unknown name.
    """
    return _build(OUTER_LOOPS, "outer loop", name, vehicle, dt, options)


def _build(table: dict[str, Factory], kind: str, name: str, vehicle: Vehicle,
           dt: float | None, options: dict[str, Any]) -> Any:
    if name not in table:
        raise ValueError(f"name: unknown {kind} {name!r}; choose from {sorted(table)}")
    return table[name](vehicle, vehicle.control_dt if dt is None else dt, **options)


def classical_controller(vehicle: Vehicle, dt: float | None = None) -> Any:
    """The classical controller the vehicle's profile names."""
    fp = get_profile(vehicle).flight
    return make_controller(fp.controller, vehicle, dt, **fp.controller_options)


def classical_outer_loop(vehicle: Vehicle, dt: float | None = None) -> Any:
    """The outer loop the vehicle's profile flies its classical loop with (None if none)."""
    fp = get_profile(vehicle).flight
    if fp.outer_loop is None:
        return None
    return make_outer_loop(fp.outer_loop, vehicle, dt, **fp.outer_loop_options)
