"""Gymnasium environments, scenarios and their registration.

Importing :mod:`tiltbench` registers the ids, so ``gym.make("tiltbench:tiltbench/PVTOL-v0")``
works from a program that imports nothing else.
"""

from __future__ import annotations

ENV_IDS = {
    "tiltbench/PVTOL-v0": ("tiltbench.envs.pvtol_env:PVTOLEnv",
                           "tiltbench.envs.pvtol_env:PVTOLVectorEnv"),
    "tiltbench/QuadPlane-v0": ("tiltbench.envs.quadplane_env:QuadPlaneEnv",
                               "tiltbench.envs.quadplane_env:QuadPlaneVectorEnv"),
    "tiltbench/Tiltrotor-v0": ("tiltbench.envs.tiltrotor_env:TiltrotorEnv",
                               "tiltbench.envs.tiltrotor_env:TiltrotorVectorEnv"),
}
"""Registered environment ids → (entry point, vector entry point)."""


def register_envs() -> None:
    """Register the environments with Gymnasium (idempotent)."""
    import gymnasium as gym

    for env_id, (entry, vector_entry) in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry, vector_entry_point=vector_entry)
