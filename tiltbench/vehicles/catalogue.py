"""The built-in vehicles by name: the module of each profile and its environment id.

The one list a new built-in vehicle is added to (``docs/architecture.md``). It imports nothing,
so that ``import tiltbench`` can register the environments with Gymnasium without loading
the models, numba or scipy; the profiles themselves load on first use
(:func:`tiltbench.vehicles.profile.registered_profiles`), and each profile takes its
environment id from here.
"""

from __future__ import annotations

from typing import NamedTuple


class Entry(NamedTuple):
    """One built-in vehicle: where its profile is and which environment it registers."""

    module: str
    env_id: str


BUILT_IN: dict[str, Entry] = {
    "pvtol": Entry("tiltbench.vehicles.pvtol_profile", "tiltbench/PVTOL-v0"),
    "quadplane": Entry("tiltbench.vehicles.quadplane_profile", "tiltbench/QuadPlane-v0"),
    "quadrotor": Entry("tiltbench.vehicles.quadrotor_profile", "tiltbench/Quadrotor-v0"),
    "tiltrotor": Entry("tiltbench.vehicles.tiltrotor_profile", "tiltbench/Tiltrotor-v0"),
}
"""Vehicle name → :class:`Entry`."""
