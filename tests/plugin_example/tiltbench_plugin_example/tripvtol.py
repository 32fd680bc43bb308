"""A plugin vehicle: the PVTOL bench with three tilting rotors, under its own name."""

from __future__ import annotations

import dataclasses
from typing import Any

from tiltbench.vehicles.profile import get_profile, register_profile
from tiltbench.vehicles.pvtol import PVTOL, PVTOLParams


class TriPVTOL(PVTOL):
    """The PVTOL model with three rotors (the physics is tiltbench's)."""

    name = "tripvtol"


def build(**overrides: Any) -> TriPVTOL:
    """A three-rotor bench; the PVTOL's parameter overrides apply."""
    n = overrides.pop("n_rotors", 3)
    return TriPVTOL(PVTOLParams.with_rotors(n, **overrides))


_base = get_profile("pvtol")
PROFILE = register_profile(dataclasses.replace(
    _base, name="tripvtol", build=build,
    env=dataclasses.replace(_base.env, env_id="tiltbench/TriPVTOL-v0"),
    flight=dataclasses.replace(_base.flight, preset=None),
    allocation=dataclasses.replace(_base.allocation, learned=())))
