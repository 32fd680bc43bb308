"""Vehicle models (physics) and their profiles (everything else vehicle-specific).

Use :func:`make_vehicle` to build one by name::

    from tiltbench.vehicles import make_vehicle
    veh = make_vehicle("quadplane")              # Gen-2 airframe of seed 001
    veh = make_vehicle("quadplane", preset="gen1")
    veh = make_vehicle("pvtol", n_rotors=4, I_yy=0.02)
    veh = make_vehicle("tiltrotor", mass=20.0)
    veh = make_vehicle("quadrotor")

Each vehicle is a model file (``pvtol.py``) and a profile file (``pvtol_profile.py``); the
profile registers itself when imported below — the one list a new vehicle is added to
(``docs/architecture.md``).
"""

from __future__ import annotations

import dataclasses
import inspect
from typing import Any

from tiltbench.plugins import load_group as _load_group
from tiltbench.vehicles import (  # noqa: F401  (importing a profile registers it)
    pvtol_profile,
    quadplane_profile,
    quadrotor_profile,
    tiltrotor_profile,
)
from tiltbench.vehicles.base import Vehicle
from tiltbench.vehicles.profile import VehicleProfile, get_profile, registered_profiles
from tiltbench.vehicles.pvtol import PVTOL, PVTOLParams
from tiltbench.vehicles.quadplane import QuadPlane, QuadPlaneParams
from tiltbench.vehicles.quadrotor import Quadrotor, QuadrotorParams
from tiltbench.vehicles.tiltrotor import Tiltrotor, TiltrotorParams


def available_vehicles() -> list[str]:
    """Names accepted by :func:`make_vehicle`."""
    return sorted(registered_profiles())


def make_vehicle(name: str, **overrides: Any) -> Vehicle:
    """Build a vehicle model by name with parameter overrides.

    Args:
        name: A registered vehicle (:func:`available_vehicles`).
        **overrides: Parameter fields of the vehicle's dataclass, and what its profile's
            ``build`` accepts besides (``n_rotors`` for the PVTOL, ``preset="gen1"`` for the
            quad-plane).

    Raises:
        ValueError: for an unknown vehicle name or an invalid parameter value.
        TypeError: for an unknown override (the message names it).
    """
    if name not in registered_profiles():
        raise ValueError(f"name: unknown vehicle {name!r}; choose from {available_vehicles()}")
    build = get_profile(name).build
    try:
        return build(**overrides)
    except TypeError as exc:
        if "unexpected keyword argument" not in str(exc):
            raise
        fields = [f.name for f in dataclasses.fields(type(build().params))]
        extra = [p for p in inspect.signature(build).parameters
                 if p not in ("overrides", "kwargs")]
        unknown = sorted(set(overrides) - set(fields) - set(extra))
        raise TypeError(f"{name}: unknown parameter(s) {unknown}; the {name} takes "
                        f"{sorted(fields)}" + (f" and {extra}" if extra else "")) from None


__all__ = ["Vehicle", "VehicleProfile", "PVTOL", "PVTOLParams", "QuadPlane", "QuadPlaneParams",
           "Quadrotor", "QuadrotorParams", "Tiltrotor", "TiltrotorParams", "available_vehicles",
           "get_profile", "make_vehicle"]

_load_group("tiltbench.vehicles")  # last: a plugin module may import from this package
