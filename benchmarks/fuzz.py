"""Fuzz the allocator and environment contracts by the million; print counts by outcome.

    python benchmarks/fuzz.py --calls 1000000 [--steps N] [--jobs K] [--seed S]
                              [--backend local|ray] [--address HOST:PORT] [--out FILE.json]

``--calls`` random ``allocate`` calls spread evenly over every registered (vehicle,
allocator) pair (:func:`tiltbench.eval.fuzz.random_problem`: demands from 1e-4 to 100 times a
channel's authority, actuators anywhere in range, random failed/partial health, rate boxes,
INDI measurements), plus one malformed-argument call per 10 valid ones; ``--steps`` env steps
(default = ``--calls``) of random actions under random faults over every env id and both
action modes. The goal: 0 non-finite outputs, 0 bound violations, 0 dishonest statuses, 0
crashes. Outcomes are defined in :mod:`tiltbench.eval.fuzz`.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter

import numpy as np

from tiltbench.artefacts import provenance
from tiltbench.eval import fuzz
from tiltbench.executor import make_executor


def _alloc_chunk(args: tuple[int, int, int]) -> dict:
    seed, start, count = args
    pairs = fuzz.pairs()
    counts: Counter = Counter()
    statuses: Counter = Counter()
    examples: dict[str, list] = {}
    for k in range(start, start + count):
        pair = pairs[k % len(pairs)]
        alloc = fuzz.allocator(*pair)
        rng = np.random.default_rng([seed, k])
        if k % 10 == 9:
            arg, make = fuzz.MALFORMED[(k // 10) % len(fuzz.MALFORMED)]
            n = alloc.vehicle.n_v if arg == "v" else alloc.vehicle.n_u
            out = fuzz.check_malformed(alloc, arg, make(n))
            counts[f"malformed:{out}"] += 1
        else:
            kw = fuzz.random_problem(alloc, rng)
            out = fuzz.check_allocation(alloc, kw, statuses)
            counts[out] += 1
        if out != "ok":
            examples.setdefault(out, []).append([*pair, k])
    return {"counts": counts, "statuses": statuses, "examples": examples}


def _env_chunk(args: tuple[int, int, int]) -> dict:
    seed, start, steps = args
    cases = fuzz.env_cases()
    counts: Counter = Counter()
    flown, k = 0, start
    examples: dict[str, list] = {}
    while flown < steps:
        env_id, mode = cases[k % len(cases)]
        fault = fuzz.random_fault(env_id, np.random.default_rng([seed, k]))
        out, n = fuzz.check_episode(env_id, mode, fault, seed * 1_000_003 + k, max_steps=100)
        counts[out] += 1
        if out != "ok":
            examples.setdefault(out, []).append([env_id, mode, fault, k])
        flown += max(n, 1)
        k += 1
    return {"counts": counts, "steps": flown, "examples": examples}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--calls", type=int, default=100_000, help="allocator calls")
    ap.add_argument("--steps", type=int, default=None, help="env steps (default: --calls)")
    ap.add_argument("--jobs", type=int, default=2,
                    help="worker processes (or CPUs of a private Ray instance)")
    ap.add_argument("--backend", default="local", choices=["local", "ray"])
    ap.add_argument("--address", default=None, help="Ray cluster to join")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None, help="write the counts as JSON here")
    a = ap.parse_args()
    steps = a.calls if a.steps is None else a.steps
    chunk = 2000
    t0 = time.perf_counter()
    alloc_counts: Counter = Counter()
    status_counts: Counter = Counter()
    env_counts: Counter = Counter()
    examples: dict[str, list] = {}
    flown = 0
    with make_executor(a.backend, a.jobs, a.address) as ex:
        jobs = [(a.seed, s, min(chunk, a.calls - s)) for s in range(0, a.calls, chunk)]

        def add_calls(_: int, r: dict) -> None:
            alloc_counts.update(r["counts"])
            status_counts.update(r["statuses"])
            for key, e in r["examples"].items():
                examples.setdefault(f"allocate:{key}", []).extend(e[:5])

        ex.map(_alloc_chunk, [(j,) for j in jobs], desc="allocate calls", progress=True,
               unit="chunk", on_result=add_calls, keep=False)
        t_alloc = time.perf_counter() - t0
        env_chunk = 5000
        jobs = [(a.seed, 10_000_000 * i, min(env_chunk, steps - s))
                for i, s in enumerate(range(0, steps, env_chunk))]

        def add_steps(_: int, r: dict) -> None:
            nonlocal flown
            env_counts.update(r["counts"])
            flown += r["steps"]
            for key, e in r["examples"].items():
                examples.setdefault(f"env:{key}", []).extend(e[:5])

        ex.map(_env_chunk, [(j,) for j in jobs], desc="env steps", progress=True, unit="chunk",
               on_result=add_steps, keep=False)
    doc = {**provenance("python benchmarks/fuzz.py " + " ".join(sys.argv[1:])),
           "calls": a.calls, "env_steps": flown, "seed": a.seed,
           "allocate": dict(sorted(alloc_counts.items())),
           "statuses": dict(sorted(status_counts.items())),
           "episodes": dict(sorted(env_counts.items())),
           "examples": examples, "seconds": {"allocate": t_alloc,
                                             "total": time.perf_counter() - t0}}
    print(f"{a.calls} allocate calls over {len(fuzz.pairs())} vehicle x allocator pairs "
          f"({t_alloc:.0f} s):")
    for k, v in doc["allocate"].items():
        print(f"  {k:24s} {v}")
    print("  statuses reported: " + ", ".join(f"{k} {v}" for k, v in doc["statuses"].items()))
    print(f"{flown} env steps in {sum(env_counts.values())} episodes over "
          f"{len(fuzz.env_cases())} env x mode cases, random faults:")
    for k, v in doc["episodes"].items():
        print(f"  {k:24s} {v}")
    if a.out:
        with open(a.out, "w") as f:
            json.dump(doc, f, indent=1, default=str)


if __name__ == "__main__":
    main()
