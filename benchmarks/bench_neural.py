"""The distilled allocator against its SQP teacher: accuracy on held-out samples, and speed.

Accuracy: 5000 fresh samples over each vehicle's training ranges (seed 001 Table 5 for the
quad-plane; seed 12345, not a training seed), labelled by the teacher; the seed 001 eq. 9 cost
over the teacher's, median and 95th percentile, of the network alone, of ``neural`` (network +
demand projection, the default) and of ``neural_refined``; whether the bounds were met.

Speed (same run, same machine): one call of the numpy/numba runtime; ``allocate()`` of
``neural`` without and with the projection and of ``sqp`` (validation included), and the
solve time each reports (the three take turns in blocks of :data:`BLOCK` draws, each call
timed); batched inference (numpy, allocations/s).

Usage: ``python benchmarks/bench_neural.py [--vehicles quadplane pvtol tiltrotor]
[--samples 5000] [--jobs 2]``
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np

from tiltbench.allocators import make_allocator
from tiltbench.allocators.neural import load_model, shipped_model_path
from tiltbench.training.dataset import eq9_costs, generate, teacher
from tiltbench.training.distill import TEACHER_OPTIONS
from tiltbench.vehicles import make_vehicle

BLOCK = 50
"""Draws each allocator solves in a row before the next takes its turn (speed section)."""


def _median_us(fn, n: int, block: int = BLOCK) -> float:
    """Median over blocks of ``block`` calls of the time per call [µs] (timer cost amortised)."""
    ts = []
    for start in range(0, n, block):
        t0 = time.perf_counter()
        for i in range(start, start + block):
            fn(i)
        ts.append((time.perf_counter() - t0) / block)
    return float(np.median(ts) * 1e6)


def _ratios(alloc, teach, test, idx: np.ndarray) -> np.ndarray:
    """eq. 9 cost over the teacher's on samples ``idx``."""
    u = np.array([alloc.allocate(test.target[i], u0=test.u0[i], x=test.x[i]).u for i in idx])
    return eq9_costs(teach, test.x[idx], test.u0[idx], test.target[idx], u) / test.cost[idx]


def _row(name: str, samples: int, jobs: int) -> dict:
    """Accuracy and speed of one vehicle's shipped model."""
    veh = make_vehicle(name)
    rt = load_model(shipped_model_path(name), veh)
    with tempfile.TemporaryDirectory() as tmp:
        test = generate(name, samples, seed=12345, workdir=tmp, chunk_size=500, jobs=jobs,
                        teacher_options=TEACHER_OPTIONS)
    ok = np.flatnonzero(test.teacher_ok)
    teach = teacher(veh, **TEACHER_OPTIONS)
    row: dict = {"vehicle": name, "held_out": len(ok)}
    u_net = rt(test.target, test.u0, test.x)
    row["bounds"] = bool(np.all((u_net >= veh.lower) & (u_net <= veh.upper)))
    net = eq9_costs(teach, test.x[ok], test.u0[ok], test.target[ok], u_net[ok]) / test.cost[ok]
    row["network"] = net
    neural = make_allocator("neural", veh, fallback=None)
    row["neural"] = _ratios(neural, teach, test, ok)
    row["refined"] = _ratios(make_allocator("neural_refined", veh, fallback=None), teach,
                                test, ok[:1000])
    k = len(test)
    tg, u0, xs = test.target, test.u0, test.x
    rt.one(tg[0], u0[0], xs[0])
    row["one"] = _median_us(lambda i: rt.one(tg[i % k], u0[i % k], xs[i % k]), 20000)
    raw = make_allocator("neural", veh, project=0)
    sqp = make_allocator("sqp", veh)

    def call(alloc, i: int) -> float:
        if alloc is sqp:
            sqp.reset()  # each draw solved from its u0, as labelled
        return alloc.allocate(tg[i % k], u0=u0[i % k], x=xs[i % k]).solve_time

    # interleaved in blocks of BLOCK draws, so that the machine's load drifts alike over all
    # three, while each allocator runs consecutive calls as in a control loop (one call each
    # in turn had the fast allocators follow 1.5 ms of SQP every time: a cold cache, 43.5
    # instead of 16 µs for the quad-plane's network alone)
    allocs = (raw, neural, sqp)
    for a in allocs:
        call(a, 0)
    walls: list[list[float]] = [[], [], []]
    solves: list[list[float]] = [[], [], []]
    for start in range(0, 2000, BLOCK):
        for j, a in enumerate(allocs):
            for i in range(start, start + BLOCK):
                t0 = time.perf_counter()
                solves[j].append(call(a, i))
                walls[j].append(time.perf_counter() - t0)
    med = [float(np.median(w) * 1e6) for w in walls]
    row["alloc_raw"], row["alloc_neural"], row["alloc_sqp"] = med
    row["solve_neural"], row["solve_sqp"] = (float(np.median(solves[j]) * 1e6) for j in (1, 2))
    big = 100_000
    rep = -(-big // k)
    tb, ub, xb = (np.tile(a, (rep, 1))[:big] for a in (tg, u0, xs))
    for dtype, key in ((np.float64, "batch64"), (np.float32, "batch32")):
        rt(tb[:1000], ub[:1000], xb[:1000], dtype=dtype)
        t0 = time.perf_counter()
        rt(tb, ub, xb, dtype=dtype)
        row[key] = big / (time.perf_counter() - t0)
    return row


def _mp(r: np.ndarray) -> str:
    return f"{np.median(r):.3g} / {np.percentile(r, 95):.3g}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", nargs="+", default=["quadplane", "pvtol", "tiltrotor"])
    ap.add_argument("--samples", type=int, default=5000)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    rows = [_row(name, args.samples, args.jobs) for name in args.vehicles]
    print("eq. 9 cost over the teacher's, median / p95 (refined: the first 1000 samples)\n")
    print("| vehicle | held-out (teacher converged) | network alone | `neural` (network + "
          "projection) | `neural_refined` | network answers in bounds |")
    print("|---|---:|---:|---:|---:|---|")
    for r in rows:
        print(f"| {r['vehicle']} | {r['held_out']} | {_mp(r['network'])} | {_mp(r['neural'])} "
              f"| {_mp(r['refined'])} | {'yes' if r['bounds'] else 'NO'} |")
    print("\nSpeed, medians [µs] (allocate(): the whole call, validation included; solve: the "
          "solver's own time)\n")
    print("| vehicle | runtime one call | `neural` project=0 allocate() | `neural` allocate() | "
          "`sqp` allocate() | sqp / neural, allocate() | `neural` solve | `sqp` solve | "
          "sqp / neural, solve | batched f64 [1/s] | batched f32 [1/s] |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['vehicle']} | {r['one']:.1f} | {r['alloc_raw']:.1f} | "
              f"{r['alloc_neural']:.1f} | {r['alloc_sqp']:.1f} | "
              f"{r['alloc_sqp'] / r['alloc_neural']:.1f} | {r['solve_neural']:.1f} | "
              f"{r['solve_sqp']:.1f} | {r['solve_sqp'] / r['solve_neural']:.1f} | "
              f"{r['batch64']:,.0f} | {r['batch32']:,.0f} |")


if __name__ == "__main__":
    main()
