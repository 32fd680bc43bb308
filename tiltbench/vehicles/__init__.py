"""Vehicle models (physics) and their profiles (everything else vehicle-specific).

Use :func:`make_vehicle` to build one by name::

    from tiltbench.vehicles import make_vehicle
    veh = make_vehicle("quadplane")              # Gen-2 airframe of seed 001
    veh = make_vehicle("quadplane", preset="gen1")
    veh = make_vehicle("pvtol", n_rotors=4, I_yy=0.02)
    veh = make_vehicle("tiltrotor", mass=20.0)
    veh = make_vehicle("quadrotor")

Each vehicle is a model file (``pvtol.py``) and a profile file (``pvtol_profile.py``); the
profile registers itself when imported. :mod:`~tiltbench.vehicles.catalogue` lists the
built-in ones — the one list a new vehicle is added to (``docs/architecture.md``). Importing
this package loads nothing heavy: the profiles load on the registry's first use, the model
classes on first access (``tiltbench.vehicles.PVTOL``).
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from tiltbench.vehicles.base import Vehicle

_LAZY = {"Vehicle": "base", "VehicleProfile": "profile", "get_profile": "profile",
         "registered_profiles": "profile",
         "PVTOL": "pvtol", "PVTOLParams": "pvtol", "QuadPlane": "quadplane",
         "QuadPlaneParams": "quadplane", "Quadrotor": "quadrotor",
         "QuadrotorParams": "quadrotor", "Tiltrotor": "tiltrotor",
         "TiltrotorParams": "tiltrotor"}
"""Names this package exports → the module that defines them, imported on first access."""


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def available_vehicles() -> list[str]:
    """Names accepted by :func:`make_vehicle`."""
    from tiltbench.vehicles.profile import registered_profiles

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
    from tiltbench.vehicles.profile import get_profile, registered_profiles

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
