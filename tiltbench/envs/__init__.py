"""Gymnasium environments, their rewards and their registration.

Importing :mod:`tiltbench` registers one environment id per vehicle profile
(``tiltbench/PVTOL-v0``, ``tiltbench/QuadPlane-v0``, ``tiltbench/Tiltrotor-v0``,
``tiltbench/Quadrotor-v0``), so ``gym.make("tiltbench:tiltbench/PVTOL-v0")`` works from a
program that imports nothing else. Every id is the same :class:`~tiltbench.envs.core.
TiltbenchEnv` (and :class:`~tiltbench.envs.core.TiltbenchVectorEnv` for ``gym.make_vec``) with
the profile's vehicle; its documentation is the profile's ``env.doc``.
"""

from __future__ import annotations

import sys
from importlib.metadata import entry_points

import gymnasium as gym

from tiltbench.vehicles.catalogue import BUILT_IN

ENTRY_POINT = "tiltbench.envs.core:TiltbenchEnv"
VECTOR_ENTRY_POINT = "tiltbench.envs.core:TiltbenchVectorEnv"


def env_ids() -> dict[str, str]:
    """Registered environment ids → vehicle name (the built-in vehicles and the plugins').

    Until the profiles are loaded (and always, where no plugin declares a vehicle) no
    profile can have been added, so the built-in ids come from
    :mod:`~tiltbench.vehicles.catalogue` without loading a model.
    """
    profiles = sys.modules.get("tiltbench.vehicles.profile")
    loaded = profiles is not None and profiles._LOADED
    if not loaded and not entry_points(group="tiltbench.vehicles"):
        return {e.env_id: name for name, e in BUILT_IN.items()}
    from tiltbench.vehicles.profile import registered_profiles

    return {p.env.env_id: name for name, p in registered_profiles().items()}


def register_envs() -> None:
    """Register every profile's environment with Gymnasium (idempotent; ids: :func:`env_ids`)."""
    for env_id, vehicle in env_ids().items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=ENTRY_POINT,
                         vector_entry_point=VECTOR_ENTRY_POINT, kwargs={"vehicle": vehicle})
