"""PPO training throughput (env-steps/s of ``model.learn``) per env id and training VecEnv.

    python benchmarks/bench_training.py [--rollouts 3] [--modes actuator pseudo]

For every env id and action mode, in one run: the batched VecEnv with ``tiltbench train``'s
PPO defaults (64 envs, 128-step rollouts, minibatch 1024), SB3's ``DummyVecEnv`` over one env
and the old default, ``SubprocVecEnv`` over two envs (2048-step rollouts, minibatch 256, the
config before the batched env). Each is timed over ``--rollouts`` rollouts and updates after
one warm-up rollout, torch on one thread, under ``VecNormalize``, with the environment options
of ``tiltbench train``'s config (its allocator in pseudo mode), as ``tiltbench train`` runs.
Prints a Markdown table with the ratio to the old default.
"""

from __future__ import annotations

import argparse
import time

import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import VecNormalize

from tiltbench.envs import env_ids
from tiltbench.training import make_vec_env
from tiltbench.training.sb3 import default_config

SETUPS = {
    "batched (64)": {"vec_env": "batched", "n_envs": 64, "n_steps": 128, "batch_size": 1024},
    "DummyVecEnv (1)": {"vec_env": "dummy", "n_envs": 1, "n_steps": 2048, "batch_size": 256},
    "SubprocVecEnv (2), old default": {"vec_env": "subproc", "n_envs": 2, "n_steps": 2048,
                                       "batch_size": 256},
}


def throughput(env_id: str, mode: str, setup: dict, rollouts: int) -> float:
    """Env-steps per second of PPO's learn() (collection and updates) after a warm-up."""
    kw = {**default_config(env_id, "ppo", mode)["env_kwargs"], "action_mode": mode}
    if mode == "actuator":
        kw.pop("allocator", None)
    venv = VecNormalize(make_vec_env(env_id, setup["n_envs"], seed=0, vec_env=setup["vec_env"],
                                     **kw))
    model = PPO("MlpPolicy", venv, n_steps=setup["n_steps"], batch_size=setup["batch_size"],
                n_epochs=10, gamma=0.98, policy_kwargs={"net_arch": [64, 64]}, seed=0,
                device="cpu")
    per_rollout = setup["n_envs"] * setup["n_steps"]
    model.learn(per_rollout)  # warm-up: JIT, compiled models, first rollout
    t0 = time.perf_counter()
    model.learn(rollouts * per_rollout, reset_num_timesteps=False)
    rate = rollouts * per_rollout / (time.perf_counter() - t0)
    venv.close()
    return rate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rollouts", type=int, default=3)
    ap.add_argument("--modes", nargs="+", default=["actuator", "pseudo"])
    ap.add_argument("--envs", nargs="+", default=sorted(env_ids()))
    args = ap.parse_args()
    torch.set_num_threads(1)
    names = list(SETUPS)
    print("| env | mode | " + " | ".join(f"{n} [env-steps/s]" for n in names)
          + " | batched / old default |")
    print("|---|---|" + "---:|" * (len(names) + 1))
    for env_id in args.envs:
        for mode in args.modes:
            rates = [throughput(env_id, mode, SETUPS[n], args.rollouts) for n in names]
            alloc = default_config(env_id, "ppo", mode)["env_kwargs"].get("allocator")
            label = f"{mode} ({alloc})" if mode == "pseudo" and alloc else mode
            print(f"| {env_id} | {label} | " + " | ".join(f"{r:,.0f}" for r in rates)
                  + f" | {rates[0] / rates[-1]:.1f}× |", flush=True)


if __name__ == "__main__":
    main()
