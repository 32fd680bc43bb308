"""The distilled allocator against its SQP teacher: accuracy on held-out samples, and speed.

Accuracy: 5000 fresh samples over each vehicle's training ranges (seed 001 Table 5 for the
quad-plane; seed 12345, not a training seed), labelled by the teacher; the seed 001 eq. 9 cost
of the network's answer (and of ``neural_refined``) over the teacher's, median and 95th
percentile, and whether the bounds were met.

Speed (same run, same machine): one call of the numpy/numba runtime, ``allocate()`` of
``neural`` and ``sqp`` (validation included), and batched inference (numpy, allocations/s).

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


def _median_us(fn, n: int, block: int = 50) -> float:
    """Median over blocks of ``block`` calls of the time per call [µs] (timer cost amortised)."""
    ts = []
    for start in range(0, n, block):
        t0 = time.perf_counter()
        for i in range(start, start + block):
            fn(i)
        ts.append((time.perf_counter() - t0) / block)
    return float(np.median(ts) * 1e6)


def _row(name: str, samples: int, jobs: int) -> tuple:
    """Accuracy and speed of one vehicle's shipped model."""
    veh = make_vehicle(name)
    rt = load_model(shipped_model_path(name), veh)
    with tempfile.TemporaryDirectory() as tmp:
        test = generate(name, samples, seed=12345, workdir=tmp, chunk_size=500, jobs=jobs,
                        teacher_options=TEACHER_OPTIONS)
    ok = test.teacher_ok
    u_net = rt(test.target, test.u0, test.x)
    bounds_ok = bool(np.all((u_net >= veh.lower) & (u_net <= veh.upper)))
    teach = teacher(veh, **TEACHER_OPTIONS)
    ratio = eq9_costs(teach, test.x, test.u0, test.target, u_net)[ok] / test.cost[ok]
    refined = make_allocator("neural_refined", veh, fallback=None)
    idx = np.flatnonzero(ok)[:1000]
    u_ref = np.array([refined.allocate(test.target[i], u0=test.u0[i], x=test.x[i]).u
                      for i in idx])
    ratio_ref = eq9_costs(teach, test.x[idx], test.u0[idx], test.target[idx],
                          u_ref) / test.cost[idx]
    k = len(test)
    tg, u0, xs = test.target, test.u0, test.x
    rt.one(tg[0], u0[0], xs[0])
    one = _median_us(lambda i: rt.one(tg[i % k], u0[i % k], xs[i % k]), 20000)
    neural = make_allocator("neural", veh)
    alloc_nn = _median_us(lambda i: neural.allocate(tg[i % k], u0=u0[i % k], x=xs[i % k]), 2000)
    sqp = make_allocator("sqp", veh)
    sqp_times = []
    for i in range(2000):
        sqp.reset()
        t0 = time.perf_counter()
        sqp.allocate(tg[i % k], u0=u0[i % k], x=xs[i % k])
        sqp_times.append(time.perf_counter() - t0)
    alloc_sqp = float(np.median(sqp_times) * 1e6)
    big = 100_000
    rep = -(-big // k)
    tb, ub, xb = (np.tile(a, (rep, 1))[:big] for a in (tg, u0, xs))
    rates = []
    for dtype in (np.float64, np.float32):
        rt(tb[:1000], ub[:1000], xb[:1000], dtype=dtype)
        t0 = time.perf_counter()
        rt(tb, ub, xb, dtype=dtype)
        rates.append(big / (time.perf_counter() - t0))
    return (name, int(ok.sum()), float(np.median(ratio)), float(np.percentile(ratio, 95)),
            float(np.median(ratio_ref)), float(np.percentile(ratio_ref, 95)), bounds_ok, one,
            alloc_nn, alloc_sqp, alloc_sqp / alloc_nn, rates[0], rates[1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", nargs="+", default=["quadplane", "pvtol", "tiltrotor"])
    ap.add_argument("--samples", type=int, default=5000)
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args()
    rows = [_row(name, args.samples, args.jobs) for name in args.vehicles]
    print("| vehicle | held-out (teacher converged) | cost ratio median | p95 | refined median "
          "| refined p95 | bounds met | runtime one call [µs] | neural allocate() [µs] | "
          "sqp allocate() [µs] | sqp / neural | batched f64 [1/s] | batched f32 [1/s] |")
    print("|---|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]:.3g} | {r[3]:.3g} | {r[4]:.3g} | {r[5]:.3g} | "
              f"{'yes' if r[6] else 'NO'} | {r[7]:.1f} | {r[8]:.1f} | {r[9]:.1f} | {r[10]:.1f} | "
              f"{r[11]:,.0f} | {r[12]:,.0f} |")


if __name__ == "__main__":
    main()
