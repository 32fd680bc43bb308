"""How cost grows: allocators with the number of actuators, envs with the batch, PPO with n_envs.

Three measurements, one run, on the machine it runs on:

1. **Allocators against actuators.** PVTOL benches with 2, 4, 8, 16 and 32 rotors (4…64
   actuators, 2 pseudo-controls) and the seed vehicles (tiltrotor 6, quad-plane 12 actuators),
   each on ``--demands`` demands drawn by the vehicle's sampler
   (``tiltbench/training/sampling.py``, seed 2024): the median time of ``allocate()`` (the whole
   call) for ``piu``, ``wls``, ``qp``, ``sqp`` and ``neural``, and of the bare linear solvers
   on the WLS problem linearised at each draw (seed 001 eq. 8 with the allocator's weights):
   ours (``solve_wls``) and DAQP when installed. ``neural`` runs where a distilled model ships
   (the 2-rotor PVTOL and the seed vehicles): a model per PVTOL size would need a
   distillation each (about 5 minutes on 2 cores), not done here. The fitted growth is the
   log-log slope of time against actuators over the PVTOL sizes.
2. **Env steps against the batch.** The vector env of every vehicle in actuator mode, random
   actions, ``num_envs`` from 1 to 65,536, timed after 200 warm-up steps (the steady state,
   autoresets included): env-steps per second, and the fitted cost per
   env-step (the slope of batch-step time against ``num_envs``) and per batch step (the
   intercept).
3. **PPO against n_envs.** Stable-Baselines3 PPO on ``PVTOL-v0`` (actuator mode) through the
   batched VecEnv, ``n_envs`` from 1 to 256 with 2048 steps per rollout in total: env-steps
   per second of ``learn()`` after a warm-up rollout.

Writes ``--out`` (JSON) and three figures beside it. Usage:
``python benchmarks/scaling.py [--out docs/measurements/scaling.json] [--quick]``
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import tiltbench  # noqa: F401 - registers the environments
from tiltbench.allocators import make_allocator
from tiltbench.allocators.wls import solve_wls
from tiltbench.training.sampling import sample
from tiltbench.vehicles import make_vehicle

ALLOCATORS = ("piu", "wls", "qp", "sqp", "neural")


def _median_us(fn, n: int) -> float:
    ts = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        fn(i)
        ts[i] = time.perf_counter() - t0
    return float(np.median(ts) * 1e6)


def allocator_times(veh, n: int) -> dict:
    """Median µs per call of every allocator and bare solver on ``n`` drawn demands."""
    x, u0, v = sample(veh, np.random.default_rng(2024), n)
    out: dict = {"n_u": veh.n_u, "n_v": veh.n_v}
    for name in ALLOCATORS:
        try:
            alloc = make_allocator(name, veh)
        except ValueError as exc:  # neural: no model for this vehicle
            out[name] = None
            out[f"{name}_why"] = str(exc)
            continue
        for i in range(min(n, 50)):  # warm-up
            alloc.allocate(v[i], u0=u0[i], x=x[i])

        def call(i: int, alloc=alloc) -> None:
            alloc.allocate(v[i], u0=u0[i], x=x[i])

        out[name] = _median_us(call, n)
    wls = make_allocator("wls", veh, hold=())
    probs = []
    for i in range(n):
        uc = np.clip(u0[i], veh.lower, veh.upper)
        f0, jac = wls.model(x[i], uc)
        g = wls.scale
        ud = (wls.u_d if wls.u_d is not None else uc) / g - uc / g
        probs.append((jac * g, v[i] - f0, veh.lower / g - uc / g, veh.upper / g - uc / g, ud))
    wv, wu, gamma = wls.W_v, wls.W_u, wls.gamma

    def ours(i: int) -> None:
        b, dv, lo, hi, ud = probs[i]
        solve_wls(b, dv, lo, hi, wv, wu, ud, gamma)

    ours(0)
    out["solve_wls"] = _median_us(ours, n)
    try:
        import daqp

        mats = []
        for b, dv, lo, hi, ud in probs:
            a = np.vstack([np.sqrt(gamma) * wv[:, None] * b, np.diag(wu)])
            rhs = np.concatenate([np.sqrt(gamma) * wv * dv, wu * ud])
            mats.append((2.0 * a.T @ a, -2.0 * a.T @ rhs, lo, hi))
        empty = np.zeros((0, veh.n_u))

        def dq(i: int) -> None:
            h, f, lo, hi = mats[i]
            daqp.solve(h, f, empty, hi, lo)

        out["daqp"] = _median_us(dq, n)
    except ImportError:
        out["daqp"] = None
    return out


def env_rates(env_id: str, sizes: list[int], steps: int) -> list[dict]:
    """Env-steps per second of the vector env (actuator mode) at each ``num_envs``."""
    rows = []
    for n in sizes:
        env = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point",
                           action_mode="actuator")
        env.reset(seed=0)
        rng = np.random.default_rng(0)
        acts = rng.uniform(-1, 1, (4, *env.action_space.shape)).astype(np.float32)
        for k in range(200):  # warm-up into the steady state: random actions end episodes
            env.step(acts[k % 4])
        k_steps = max(20, min(steps, int(2e6 // n)))
        t0 = time.perf_counter()
        for k in range(k_steps):
            env.step(acts[k % 4])
        dt = (time.perf_counter() - t0) / k_steps
        rows.append({"num_envs": n, "batch_step_us": dt * 1e6, "env_steps_per_s": n / dt})
        env.close()
    return rows


def ppo_rates(sizes: list[int], rollouts: int) -> list[dict]:
    """PPO env-steps per second against ``n_envs`` (PVTOL-v0, actuator mode, batched)."""
    import torch
    from stable_baselines3 import PPO

    from tiltbench.training import make_vec_env

    torch.set_num_threads(1)
    rows = []
    for n in sizes:
        n_steps = max(8, 2048 // n)
        venv = make_vec_env("tiltbench/PVTOL-v0", n, seed=0, action_mode="actuator")
        model = PPO("MlpPolicy", venv, n_steps=n_steps, batch_size=min(256, n * n_steps),
                    n_epochs=10, policy_kwargs={"net_arch": [64, 64]}, seed=0, device="cpu")
        per = n * n_steps
        model.learn(per)
        t0 = time.perf_counter()
        model.learn(rollouts * per, reset_num_timesteps=False)
        rows.append({"n_envs": n, "n_steps": n_steps,
                     "env_steps_per_s": rollouts * per / (time.perf_counter() - t0)})
        venv.close()
    return rows


def loglog_slope(xs: list[float], ys: list[float]) -> float:
    """Least-squares slope of ``log y`` against ``log x``."""
    return float(np.polyfit(np.log(xs), np.log(ys), 1)[0])


def _save(plt, fig, ax, path: Path, xlabel: str, ylabel: str, title: str, legend: int = 8,
          ylog: bool = True) -> Path:
    """Log axes (base 2 in x), labels, grid, legend; written to ``path`` and closed."""
    ax.set_xscale("log", base=2)
    if ylog:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=legend, ncol=2 if len(ax.get_lines()) > 6 else 1)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _figures(doc: dict, folder: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    pv = doc["allocators"]["pvtol"]
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    names = [*ALLOCATORS, "solve_wls", "daqp"]
    colours = dict(zip(names, plt.cm.tab10.colors, strict=False))
    for name in names:
        pts = [(r["n_u"], r[name]) for r in pv if r.get(name)]
        if pts:
            slope = doc["growth"]["allocators"].get(name)
            label = f"{name} (PVTOL slope {slope:.2f})" if slope is not None else name
            ax.plot(*zip(*pts, strict=True), "o-", color=colours[name], label=label)
        seeds = [(r["n_u"], r[name]) for r in doc["allocators"]["seed_vehicles"]
                 if r.get(name)]
        if seeds:
            ax.plot(*zip(*seeds, strict=True), "s", color=colours[name], mfc="none", ms=9)
    paths.append(_save(plt, fig, ax, folder / "scaling_allocators.png",
                       "actuators n_u (PVTOL 2…32 rotors: circles; tiltrotor, quad-plane: "
                       "squares)", "median time per call [µs]",
                       "Allocator time against the number of actuators (allocate(); bare "
                       "solvers)"))
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    for veh, rows in doc["envs"].items():
        g = doc["growth"]["envs"][veh]
        ax.plot([r["num_envs"] for r in rows], [r["env_steps_per_s"] for r in rows], "o-",
                label=f"{veh} ({g['us_per_env_step']:.2f} µs / env-step)")
    paths.append(_save(plt, fig, ax, folder / "scaling_envs.png",
                       "num_envs (vector env, actuator mode, steady state)",
                       "env-steps per second", "Vector-env throughput against the batch"))
    if doc.get("ppo"):
        fig, ax = plt.subplots(figsize=(7.5, 4.5))
        rows = doc["ppo"]
        ax.plot([r["n_envs"] for r in rows], [r["env_steps_per_s"] for r in rows], "o-",
                color="C3", label="PPO learn(), PVTOL-v0 actuator mode, batched VecEnv")
        paths.append(_save(plt, fig, ax, folder / "scaling_ppo.png",
                           "n_envs (2048 env-steps per rollout in total)",
                           "env-steps per second",
                           "Stable-Baselines3 PPO throughput against n_envs", ylog=False))
    return paths


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/measurements/scaling.json")
    ap.add_argument("--demands", type=int, default=400)
    ap.add_argument("--quick", action="store_true", help="small sizes (a smoke test)")
    args = ap.parse_args()
    t0 = time.perf_counter()
    rotors = [2, 4] if args.quick else [2, 4, 8, 16, 32]
    env_sizes = [1, 16, 256] if args.quick else [1, 16, 256, 4096, 65536]
    ppo_sizes = [1, 16] if args.quick else [1, 4, 16, 64, 256]
    n = 50 if args.quick else args.demands
    doc: dict = {"command": "python benchmarks/scaling.py" + (" --quick" if args.quick else ""),
                 "machine": platform.processor() or platform.machine(), "demands": n,
                 "allocators": {"pvtol": [], "seed_vehicles": []}, "envs": {}}
    for k in rotors:
        row = {"vehicle": f"pvtol ({k} rotors)",
               **allocator_times(make_vehicle("pvtol", n_rotors=k), n)}
        doc["allocators"]["pvtol"].append(row)
        print(row)
    for name in ("tiltrotor", "quadplane"):
        row = {"vehicle": name, **allocator_times(make_vehicle(name), n)}
        doc["allocators"]["seed_vehicles"].append(row)
        print(row)
    growth: dict = {"allocators": {}, "envs": {}}
    for name in [*ALLOCATORS, "solve_wls", "daqp"]:
        pts = [(r["n_u"], r[name]) for r in doc["allocators"]["pvtol"] if r.get(name)]
        if len(pts) >= 3:
            growth["allocators"][name] = loglog_slope(*zip(*pts, strict=True))
    for env_id, veh in (("tiltbench/PVTOL-v0", "pvtol"), ("tiltbench/QuadPlane-v0", "quadplane"),
                        ("tiltbench/Tiltrotor-v0", "tiltrotor"),
                        ("tiltbench/Quadrotor-v0", "quadrotor")):
        rows = env_rates(env_id, env_sizes, 200)
        doc["envs"][veh] = rows
        ns = np.array([r["num_envs"] for r in rows], float)
        ts = np.array([r["batch_step_us"] for r in rows])
        slope, icept = np.polyfit(ns, ts, 1)
        growth["envs"][veh] = {"us_per_env_step": float(slope), "us_per_batch_step": float(icept),
                               "peak_env_steps_per_s": max(r["env_steps_per_s"] for r in rows)}
        print(veh, rows[-1])
    doc["ppo"] = ppo_rates(ppo_sizes, 2)
    print(doc["ppo"])
    doc["growth"] = growth
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    doc["figures"] = [p.name for p in _figures(doc, out.parent)]
    doc["wall_s"] = time.perf_counter() - t0
    out.write_text(json.dumps(doc, indent=2) + "\n")
    print(f"wrote {out} and {doc['figures']} ({doc['wall_s']:.0f} s)")


if __name__ == "__main__":
    main()
