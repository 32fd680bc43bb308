"""What ``allocate()`` costs around the solver, per vehicle and allocator.

A control loop's call sequence per vehicle: ``--steps`` demands on a random walk around the
trim's pseudo-control (steps of ``--spread`` of each channel's authority), each call with the
control period ``dt``, the previous answer as ``u0`` and ``u_prev``. Every registered
allocator of the vehicle flies the same sequence; per call the wall time of ``allocate()``
and the ``solve_time`` it reports, so the *overhead* is ``allocate() − solve``: the checks,
the problem and the result. Allocators with a compiled row solve
(``Allocator.row_solver``: ``wls``, ``wls_local``, ``sqp``, ``rpi``, ``piu``, ``wpi``, ``svd``,
the linear ``mixer``, ``neural``) take the fused single call
(:class:`tiltbench.allocators.fastcall.FusedCall`);
the same allocator forced onto the Python path (prepare kernel, ``_solve``, finish kernel)
flies the sequence beside it, in alternating blocks of 50 calls, as the baseline. Medians
in µs.

Usage: ``python benchmarks/bench_overhead.py [--steps 2000] [--vehicles …] [--out FILE]``
(``--out`` writes the rows as JSON).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

from tiltbench.allocators import available_allocators, make_allocator
from tiltbench.vehicles import make_vehicle

SKIP = {"neural_refined"}  # a network + SQP iterations: its cost is sqp's, measured beside it


def _sequence(alloc, steps: int, spread: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Demands ``(steps, n_v)`` of a random walk around the trim, and the trim state."""
    x0, u0 = alloc._trim
    base = alloc.model.value(x0, u0)
    rng = np.random.default_rng(seed)
    walk = np.cumsum(spread * alloc.authority * rng.uniform(-1, 1, (steps, len(base))), axis=0)
    walk -= np.linspace(0, 1, steps)[:, None] * walk[-1]  # ends where it started
    return base + walk, x0


def _fly(allocs: list, demands: np.ndarray, x0: np.ndarray, dt: float,
         block: int = 50) -> list[np.ndarray]:
    """Fly the allocators in alternating blocks of ``block`` calls (so that both see the
    machine's load alike, each in its own loop); per allocator ``(steps, 2)`` of
    (allocate, solve) [s]."""
    u = [a._trim[1].copy() for a in allocs]
    times = [np.empty((len(demands), 2)) for _ in allocs]
    for start in range(0, len(demands), block):
        for j, a in enumerate(allocs):
            uj, tj = u[j], times[j]
            for k in range(start, min(start + block, len(demands))):
                t0 = time.perf_counter()
                r = a.allocate(demands[k], uj, x0, dt, u_prev=uj)
                tj[k] = time.perf_counter() - t0, r.solve_time
                uj = r.u
            u[j] = uj
    return times


def _stats(t: np.ndarray) -> dict:
    us = 1e6 * t
    return {"allocate_us": float(np.median(us[:, 0])), "solve_us": float(np.median(us[:, 1])),
            "overhead_us": float(np.median(us[:, 0] - us[:, 1])),
            "overhead_p90_us": float(np.percentile(us[:, 0] - us[:, 1], 90))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--spread", type=float, default=0.02)
    ap.add_argument("--vehicles", nargs="+", default=["pvtol", "quadplane", "tiltrotor",
                                                       "quadrotor"])
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    rows = []
    for name in args.vehicles:
        veh = make_vehicle(name)
        for alg in available_allocators(veh):
            if alg in SKIP:
                continue
            alloc = make_allocator(alg, veh)
            fused = alloc.row_solver() is not None and alloc._load_fused()
            allocs = [alloc]
            if fused:
                python = make_allocator(alg, veh)
                python.__dict__["_fused"] = False
                allocs.append(python)
            demands, x0 = _sequence(alloc, args.steps, args.spread, seed=0)
            warm = _sequence(alloc, 200, args.spread, seed=1)[0]
            _fly(allocs, warm, x0, veh.control_dt)  # compile and warm the caches
            for a in allocs:
                a.reset()
            times = _fly(allocs, demands, x0, veh.control_dt)
            row = {"vehicle": name, "allocator": alg, "fused": bool(fused), **_stats(times[0])}
            if fused:
                row["python_path"] = _stats(times[1])
            rows.append(row)
            print(f"{name:10s} {alg:10s} " + " ".join(
                f"{k}={v:.2f}" for k, v in row.items() if k.endswith("_us")), file=sys.stderr)
    print("| vehicle | allocator | `allocate()` [µs] | solve [µs] | overhead [µs] | "
          "Python path: `allocate()` / overhead [µs] |\n|---|---|---:|---:|---:|---:|")
    for r in rows:
        py = r.get("python_path")
        extra = f"{py['allocate_us']:.1f} / {py['overhead_us']:.1f}" if py else "—"
        print(f"| {r['vehicle']} | `{r['allocator']}` | {r['allocate_us']:.1f} | "
              f"{r['solve_us']:.1f} | {r['overhead_us']:.1f} | {extra} |")
    if args.out is not None:
        doc = {"command": "python benchmarks/bench_overhead.py " + " ".join(sys.argv[1:]),
               "date": time.strftime("%Y-%m-%d"), "machine": platform.processor() or
               platform.machine(), "steps": args.steps, "spread": args.spread, "rows": rows}
        args.out.write_text(json.dumps(doc, indent=1) + "\n")


if __name__ == "__main__":
    main()
