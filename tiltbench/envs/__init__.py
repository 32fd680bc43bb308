"""Gymnasium environments, their rewards and their registration.

Importing :mod:`tiltbench` registers one environment id per vehicle profile
(``tiltbench/PVTOL-v0``, ``tiltbench/QuadPlane-v0``, ``tiltbench/Tiltrotor-v0``,
``tiltbench/Quadrotor-v0``), so ``gym.make("tiltbench:tiltbench/PVTOL-v0")`` works from a
program that imports nothing else. Every id is the same :class:`~tiltbench.envs.core.
TiltbenchEnv` (and :class:`~tiltbench.envs.core.TiltbenchVectorEnv` for ``gym.make_vec``) with
the profile's vehicle; its documentation is the profile's ``env.doc``.
"""

from __future__ import annotations

from importlib.metadata import entry_points

import gymnasium as gym

from tiltbench.vehicles.catalogue import BUILT_IN

ENTRY_POINT = "tiltbench.envs.core:TiltbenchEnv"
VECTOR_ENTRY_POINT = "tiltbench.envs.core:TiltbenchVectorEnv"


def env_ids() -> dict[str, str]:
    """Registered environment ids → vehicle name (the built-in vehicles and the plugins')."""
    from tiltbench.vehicles.profile import registered_profiles

    return {p.env.env_id: name for name, p in registered_profiles().items()}


def register_envs() -> None:
    """Register every profile's environment with Gymnasium (idempotent).

    The built-in ids come from :mod:`~tiltbench.vehicles.catalogue` without loading a model;
    only where a plugin declares a vehicle are the profiles loaded to learn its id.
    """
    ids = {e.env_id: name for name, e in BUILT_IN.items()}
    if entry_points(group="tiltbench.vehicles"):
        ids = env_ids()
    for env_id, vehicle in ids.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=ENTRY_POINT,
                         vector_entry_point=VECTOR_ENTRY_POINT, kwargs={"vehicle": vehicle})
