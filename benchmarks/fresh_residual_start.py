"""Where a fresh residual agent flies: SB3's own initialisation against the zeroed action layer.

    python benchmarks/fresh_residual_start.py [--out docs/measurements/fresh_residual_start.json]

Builds an untrained PPO, SAC and TD3 agent (seed 0, ``net_arch [64, 64]``) on the quadrotor's
residual env (the options of ``docs/measurements/quadrotor_residual_ppo_held6/override.yaml``),
once as SB3 initialises it and once after :func:`tiltbench.training.sb3.zero_action_head`
(what ``tiltbench train`` does in the residual mode, ``train.zero_start``), and flies each
deterministically on two random-step episodes (seeds 1000, 1001). The zeroed agent flies the
classical loop itself.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import gymnasium as gym
import yaml

import tiltbench  # noqa: F401  (registers the environments)
from tiltbench.eval.policies import algo_class, evaluate, sb3_policy
from tiltbench.training.sb3 import algo_kwargs, zero_action_head

ROOT = Path(__file__).resolve().parents[1]
ENV_ID = "tiltbench/Quadrotor-v0"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="JSON file for the rows")
    args = ap.parse_args()
    override = ROOT / "docs/measurements/quadrotor_residual_ppo_held6/override.yaml"
    kw = {**yaml.safe_load(override.read_text())["env_kwargs"], "action_mode": "residual"}
    env = gym.make(ENV_ID, **kw)
    rows = []
    for algo in ("ppo", "sac", "td3"):
        for zero in (False, True):
            model = algo_class(algo)("MlpPolicy", env, seed=0, device="cpu", **algo_kwargs(
                {"policy_kwargs": {"net_arch": [64, 64]}}, env.action_space.shape[0]))
            if zero:
                zero_action_head(model)
            r = evaluate(ENV_ID, lambda e, m=model: sb3_policy(m), kw, ["random_steps"],
                         [1000, 1001])
            rows.append({"algo": algo, "zero_start": zero, "tracking_mse": r["tracking_mse"],
                         "cross_coupling_mse": r["cross_coupling_mse"],
                         "terminated": r["terminated"]})
            print(f"{algo} zero_start={zero}: tracking {r['tracking_mse']:.3f} deg², "
                  f"cross-coupling {r['cross_coupling_mse']:.4f} deg²", flush=True)
    if args.out:
        doc = {"command": "python benchmarks/fresh_residual_start.py --out " + args.out,
               "date": time.strftime("%Y-%m-%d"), "machine": platform.machine(),
               "env_id": ENV_ID, "env_kwargs": kw, "seeds": [1000, 1001], "rows": rows}
        Path(args.out).write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    sys.exit(main())
