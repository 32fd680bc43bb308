"""Vehicle models: physics only (parameters, equations of motion, effectiveness, actuators).

Use :func:`make_vehicle` to build one by name::

    from tiltbench.vehicles import make_vehicle
    veh = make_vehicle("quadplane")              # Gen-2 airframe of seed 001
    veh = make_vehicle("quadplane", preset="gen1")
    veh = make_vehicle("pvtol", n_rotors=4, I_yy=0.02)
    veh = make_vehicle("tiltrotor", mass=20.0)
"""

from __future__ import annotations

from typing import Any

from tiltbench.vehicles.base import Vehicle
from tiltbench.vehicles.pvtol import PVTOL, PVTOLParams
from tiltbench.vehicles.quadplane import QuadPlane, QuadPlaneParams
from tiltbench.vehicles.tiltrotor import Tiltrotor, TiltrotorParams

VEHICLES: dict[str, type[Vehicle]] = {"pvtol": PVTOL, "quadplane": QuadPlane,
                                      "tiltrotor": Tiltrotor}


def available_vehicles() -> list[str]:
    """Names accepted by :func:`make_vehicle`."""
    return sorted(VEHICLES)


def make_vehicle(name: str, **overrides: Any) -> Vehicle:
    """Build a vehicle model by name with parameter overrides.

    Args:
        name: ``pvtol``, ``quadplane`` or ``tiltrotor``.
        **overrides: Parameter fields of the vehicle's dataclass. Also ``n_rotors`` for the
            PVTOL (alternating FWD-CCW / aft-CW rotors) and ``preset="gen1"`` for the
            quad-plane.

    Raises:
        ValueError: for an unknown vehicle name or an invalid parameter value.
        TypeError: for an unknown override (the message names it).
    """
    if name not in VEHICLES:
        raise ValueError(f"name: unknown vehicle {name!r}; choose from {available_vehicles()}")
    if name == "pvtol":
        n = overrides.pop("n_rotors", None)
        if n is not None:
            return PVTOL(PVTOLParams.with_rotors(n, **overrides))
        return PVTOL(PVTOLParams(**overrides))
    if name == "quadplane":
        preset = overrides.pop("preset", "gen2")
        if preset == "gen1":
            return QuadPlane(QuadPlaneParams.gen1(**overrides))
        if preset != "gen2":
            raise ValueError(f"preset: unknown quad-plane preset {preset!r}; use 'gen1' or 'gen2'")
        return QuadPlane(QuadPlaneParams(**overrides))
    return Tiltrotor(TiltrotorParams(**overrides))


__all__ = ["Vehicle", "PVTOL", "PVTOLParams", "QuadPlane", "QuadPlaneParams", "Tiltrotor",
           "TiltrotorParams", "available_vehicles", "make_vehicle"]
