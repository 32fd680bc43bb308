"""Environment steps per second, against Gymnasium's CartPole-v1 in the same run.

    python benchmarks/bench_envs.py [--steps 5000] [--vector 4096]

CartPole is first run for a few seconds, discarded (the first seconds of a process ran up to
1.5x slow on a shared 2-core machine), then measured three times (at the start, after the
single envs, at the end) and the fastest is the baseline, so that a burst of load on the
machine during one of them does not move every ratio. Single environments step random
actions (resetting at episode ends) after 200 warm-up steps; the vector envs step
``--vector`` instances at once, every vehicle in actuator mode and three in pseudo mode (the
quad-plane with ``wls``, ``neural`` and ``sqp``; one allocator per instance, called in turn
or solved as one compiled batch by :class:`tiltbench.allocators.batch.BatchAllocator`),
timed after warm-up steps (200 in actuator mode) so that the autoresets of a steady state
are counted. Prints a Markdown table. """

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import tiltbench  # noqa: F401  (registers the environments)
from tiltbench.allocators.batch import BatchAllocator


def steps_per_second(env: gym.Env, steps: int) -> float:
    env.reset(seed=0)
    for _ in range(200):  # warm up: JIT compilation and caches stay out of the timing
        *_, term, trunc, _ = env.step(env.action_space.sample())
        if term or trunc:
            env.reset()
    env.reset(seed=0)
    actions = [env.action_space.sample() for _ in range(steps)]
    t0 = time.perf_counter()
    for a in actions:
        *_, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--vector", type=int, default=4096)
    args = ap.parse_args()
    cartpole = gym.make("CartPole-v1")
    steps_per_second(cartpole, 20 * args.steps)  # discarded: the first seconds run slow here
    baselines = [steps_per_second(cartpole, args.steps)]
    rows = [("CartPole-v1 (baseline)", 0.0)]
    for mode, alloc in (("actuator", None), ("pseudo", "svd"), ("pseudo", "wls")):
        kw = {"action_mode": mode} | ({"allocator": alloc} if alloc else {})
        env = gym.make("tiltbench/PVTOL-v0", **kw)
        label = f"PVTOL-v0 {mode}" + (f" ({alloc})" if alloc else "")
        rows.append((label, steps_per_second(env, args.steps)))
    for mode, alloc in (("actuator", None), ("pseudo", "wls"), ("pseudo", "neural"),
                        ("pseudo", "sqp")):
        kw = {"action_mode": mode} | ({"allocator": alloc} if alloc else {})
        env = gym.make("tiltbench/QuadPlane-v0", **kw)
        label = f"QuadPlane-v0 {mode}" + (f" ({alloc})" if alloc else "")
        rows.append((label, steps_per_second(env, args.steps // 3)))
    for env_id in ("tiltbench/Tiltrotor-v0", "tiltbench/Quadrotor-v0"):
        for mode in ("actuator", "pseudo"):
            env = gym.make(env_id, action_mode=mode)
            rows.append((f"{env_id.split('/')[1]} {mode}", steps_per_second(env, args.steps // 3)))
    # sqp's rows are long under random actions: both ways the same 10 warm-up and 10 timed
    # steps, so that they meet the same states
    baselines.append(steps_per_second(cartpole, args.steps))
    pseudo = [(env_id, "pseudo", alloc, batched, 10 if alloc == "sqp" else 40 if batched else 5)
              for env_id, alloc in (("PVTOL-v0", "svd"), ("PVTOL-v0", "wls"),
                                    ("QuadPlane-v0", "wls"), ("QuadPlane-v0", "neural"),
                                    ("QuadPlane-v0", "sqp"), ("Quadrotor-v0", "wls"))
              for batched in (False, True)]
    for env_id, mode, alloc, batched, steps in [
            (e, "actuator", None, False, 100)
            for e in ("PVTOL-v0", "QuadPlane-v0", "Tiltrotor-v0", "Quadrotor-v0")] + pseudo:
        kw = {"allocator": alloc} if alloc else {}
        vec = gym.make_vec(f"tiltbench/{env_id}", num_envs=args.vector,
                           vectorization_mode="vector_entry_point", action_mode=mode, **kw)
        if mode == "pseudo":
            core = vec.unwrapped.core
            core.batch_allocator = BatchAllocator(core.allocators, compiled=batched)
            assert core.batch_allocator.compiled == batched
        vec.reset(seed=0)
        acts = np.random.default_rng(0).uniform(-1, 1, (20, *vec.action_space.shape))
        # steady state: random actions end episodes, so the timed steps include autoresets
        warm = 200 if mode == "actuator" else 10 if alloc == "sqp" else 40 if batched else 3
        for k in range(warm):
            vec.step(acts[k % 20])
        t0 = time.perf_counter()
        for k in range(steps):
            vec.step(acts[k % 20])
        how = "one compiled batch" if batched else "one call per instance"
        label = f"{env_id} vector {mode}" + (f" ({alloc}, {how})" if alloc else "")
        rows.append((f"{label}, {args.vector} envs (env-steps/s)",
                     steps * args.vector / (time.perf_counter() - t0)))
        vec.close()
    baselines.append(steps_per_second(cartpole, args.steps))
    base = max(baselines)  # a load burst during one CartPole run would skew every ratio
    rows[0] = ("CartPole-v1 (baseline)", base)
    print(f"CartPole-v1 at the start, after the single envs, at the end: "
          f"{', '.join(f'{b:,.0f}' for b in baselines)} steps/s; the fastest is the baseline\n")
    print("| environment | steps/s | vs CartPole |\n|---|---:|---:|")
    for label, sps in rows:
        print(f"| {label} | {sps:,.0f} | {sps / base:.3f} |")


if __name__ == "__main__":
    main()
