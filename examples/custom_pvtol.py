"""Fly a custom PVTOL with n tilting rotors: trim, allocate, and step its environment.

python examples/custom_pvtol.py [--rotors 6]
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import tiltbench  # noqa: F401  (registers the environments)
from tiltbench.allocators import make_allocator
from tiltbench.vehicles import make_vehicle


def main() -> None:
    """Run the example (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rotors", type=int, default=6)
    a = ap.parse_args()
    veh = make_vehicle("pvtol", n_rotors=a.rotors)
    x0, u0 = veh.trim()
    print(f"{a.rotors} rotors: actuators {veh.actuator_names}")
    res = make_allocator("svd", veh).allocate(np.array([0.05, 0.02]), u0=u0, x=x0)
    print(f"svd on [0.05, 0.02] N m: status {res.status}, u {np.round(res.u, 3)}")
    env = gym.make("tiltbench/PVTOL-v0", n_rotors=a.rotors, action_mode="actuator")
    obs, _ = env.reset(seed=0)
    total = 0.0
    for _ in range(200):
        obs, r, term, trunc, _ = env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        total += r
        if term or trunc:
            break
    print(f"200 steps at the trim command: return {total:.1f}, observation {obs.shape}")


if __name__ == "__main__":
    main()
