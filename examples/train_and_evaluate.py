"""Train a PPO agent on PVTOL-v0 (actuator mode), save it, load it and evaluate it.

    python examples/train_and_evaluate.py [--timesteps 200000] [--out runs/example] [--quiet]

Needs the ``[rl]`` extra. The same as ``tiltbench train`` with a short budget; the loaded
policy applies the saved observation normalisation (``tiltbench.training.load_policy``).
"""

from __future__ import annotations

import argparse

import numpy as np

from tiltbench.training import load_policy
from tiltbench.training.sb3 import train


def main() -> None:
    """Run the example (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--timesteps", type=int, default=200_000)
    ap.add_argument("--out", default="runs/example")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    a = ap.parse_args()
    print(f"training PPO for {a.timesteps} steps (the first steps compile the env: a minute)",
          flush=True)
    doc = train("tiltbench/PVTOL-v0", "ppo", "actuator", timesteps=a.timesteps, out=a.out,
                progress=not a.quiet)
    agent, classical = doc["agent"]["tracking_mse"], doc["classical"]["tracking_mse"]
    print(f"trained {doc['timesteps']} steps in {doc['train_seconds']:.0f} s; agent tracking "
          f"MSE {agent:.2f} (PID + svd {classical:.2f})")
    policy = load_policy(a.out)
    env = policy.make_env(scenario="pitch_steps")
    obs, _ = env.reset(seed=0)
    err = []
    for _ in range(2000):
        action = policy.predict(obs, deterministic=True)
        obs, _, term, trunc, info = env.step(action)
        err.append(obs[0])
        if term or trunc:
            break
    rms = np.degrees(np.sqrt(np.mean(np.square(err))))
    print(f"loaded policy on pitch_steps: pitch error RMS {rms:.2f} deg")


if __name__ == "__main__":
    main()
