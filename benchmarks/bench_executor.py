"""What the Ray backend costs against local processes on the same CPUs, in one run.

    python benchmarks/bench_executor.py [--jobs 2] [--tests 7000] [--starts 300]
                                        [--noop 2000] [--repeat 3] [--out FILE.json]

Measured, each on the local backend (``jobs`` processes) and on a private Ray instance with
``jobs`` CPUs (:mod:`tiltbench.executor`), started and stopped inside the timing where said:

1. **Empty tasks** (``--noop`` tasks returning their argument): tasks/s and the wall time per
   task, the executor's own overhead.
2. **The default benchmark** (``tiltbench bench`` on the shipped defaults, no plots): wall time,
   ``--repeat`` times on each backend, alternating (a shared machine's speed drifts over minutes);
   Ray's start-up is given apart.
3. **The seed 001 §5 local-minimum study** at ``--tests`` × ``--starts`` (the seed's scale by
   default: 7000 × 300, about 2.1 million SQP solves; tasks of 10 tests): wall time, the
   project's task throughput, and the per-task overhead (Ray's wall time minus the local one,
   per task). Both backends must give the same study, which is checked.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time

import numpy as np

from tiltbench.eval.bench import run_bench, without_timings
from tiltbench.eval.local_minima import local_minimum_study
from tiltbench.executor import make_executor


def _noop(x: int) -> int:
    return x


def _timed(fn, *a, **kw):
    t0 = time.perf_counter()
    out = fn(*a, **kw)
    return out, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--tests", type=int, default=7000)
    ap.add_argument("--starts", type=int, default=300)
    ap.add_argument("--noop", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=3, help="default benchmarks per backend")
    ap.add_argument("--out", default=None)
    a = ap.parse_args()
    doc: dict = {"jobs": a.jobs, "machine": {"platform": platform.platform(),
                                             "cpus": os.cpu_count()},
                 "command": "python benchmarks/bench_executor.py " + " ".join(
                     f"--{k} {v}" for k, v in vars(a).items() if v is not None and k != "out")}
    studies = {}
    benches = {}
    executors = {}
    try:
        for backend in ("local", "ray"):
            row: dict = {}
            ex, row["start_s"] = _timed(make_executor, backend, a.jobs)
            executors[backend] = ex
            ex.map(_noop, [(i,) for i in range(2 * a.jobs)])  # workers up
            _, t = _timed(ex.map, _noop, [(i,) for i in range(a.noop)])
            row["noop_tasks_per_s"] = a.noop / t
            row["noop_ms_per_task"] = 1e3 * t / a.noop
            row["default_bench_s"] = []
            doc[backend] = row
            print(f"{backend}: {a.noop} empty tasks in {t:.2f} s", flush=True)
        # the default benchmark alternately on each backend: a shared machine's speed drifts
        for _ in range(a.repeat):
            for backend, ex in executors.items():
                with tempfile.TemporaryDirectory() as tmp:
                    bench, t = _timed(run_bench, "all", out=tmp, executor=ex,
                                      progress=False, plots=False)
                doc[backend]["default_bench_s"].append(t)
                benches[backend] = bench
                print(f"{backend}: default benchmark in {t:.1f} s", flush=True)
        for backend, ex in executors.items():
            row = doc[backend]
            study, t = _timed(local_minimum_study, a.tests, a.starts, seed=0, executor=ex,
                              progress=True)
            n_tasks = -(-a.tests // 10)
            row["study_s"] = t
            row["study_tasks"] = n_tasks
            row["study_tasks_per_s"] = n_tasks / t
            row["study_solves_per_s"] = a.tests * (a.starts + 1) / t
            studies[backend] = study
            print(f"{backend}: §5 study {a.tests} x {a.starts} in {t:.0f} s", flush=True)
    finally:
        for backend, ex in executors.items():
            _, doc[backend]["stop_s"] = _timed(ex.close)
    for backend in executors:
        doc[backend]["default_bench_median_s"] = float(np.median(doc[backend]["default_bench_s"]))
    doc["study_overhead_ms_per_task"] = 1e3 * (doc["ray"]["study_s"] - doc["local"]["study_s"]) \
        / doc["ray"]["study_tasks"]
    doc["same_study"] = all(np.array_equal(getattr(studies["local"], k),
                                           getattr(studies["ray"], k))
                            for k in studies["local"].__dataclass_fields__)
    doc["same_bench"] = [without_timings(r) for r in benches["local"]["runs"]] == \
        [without_timings(r) for r in benches["ray"]["runs"]]
    s = studies["local"]
    doc["study"] = {"n_tests": a.tests, "n_starts": a.starts,
                    "fraction_within_10pct": s.fraction_within(0.10),
                    "n_feasible": int(s.feasible.sum()),
                    "fraction_within_10pct_feasible": s.fraction_within(0.10, s.feasible),
                    "fraction_within_10pct_infeasible": s.fraction_within(0.10, ~s.feasible),
                    "seed_fraction_within_10pct": 0.986}
    text = json.dumps(doc, indent=1)
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()
