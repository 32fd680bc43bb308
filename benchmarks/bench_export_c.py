"""The C exports of ``wls`` and ``neural`` against the Python allocators: accuracy and speed.

For each vehicle: export both allocators (``tiltbench/allocators/export_c.py``,
``tiltbench/allocators/export_c_neural.py``), compile them with the system compiler
(``-O2 -std=c99``), and on 1000 held-out draws (``sample(vehicle, default_rng(12345))``, a
seed no model was trained on; full health, no rate limit, as the teacher's labels):

- the largest and 99th-percentile difference from the Python answer, over each actuator's
  travel;
- for ``neural``: the seed 001 eq. 9 cost over the SQP teacher's, median and 95th percentile,
  of the C and of the Python answer (the deployment keeps the projection's accuracy);
- the time per call, median over blocks of 50: the C function through ``ctypes`` (its call
  overhead included, about a microsecond), and the Python ``allocate()``.

Usage: ``python benchmarks/bench_export_c.py [--out docs/measurements/export_c.json]``
"""

from __future__ import annotations

import argparse
import ctypes
import json
import platform
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from tiltbench.allocators import make_allocator
from tiltbench.allocators.export_c import export_wls_c
from tiltbench.allocators.export_c_neural import export_neural_c
from tiltbench.training.dataset import eq9_costs, teacher
from tiltbench.training.distill import TEACHER_OPTIONS
from tiltbench.training.sampling import sample
from tiltbench.vehicles import make_vehicle

PTR = ctypes.POINTER(ctypes.c_double)


def _median_us(fn, n: int, block: int = 50) -> float:
    ts = []
    for start in range(0, n - block + 1, block):
        t0 = time.perf_counter()
        for i in range(start, start + block):
            fn(i)
        ts.append((time.perf_counter() - t0) / block)
    return float(np.median(ts) * 1e6)


def _compile(cc: str, source: Path, symbol: str, n_args: int, status: bool) -> ctypes._CFuncPtr:
    lib = source.with_suffix(".so")
    subprocess.run([cc, "-O2", "-std=c99", "-shared", "-fPIC", "-o", str(lib), str(source),
                    "-lm"], check=True, capture_output=True)
    fn = getattr(ctypes.CDLL(str(lib)), symbol)
    fn.argtypes = [PTR] * n_args + ([ctypes.POINTER(ctypes.c_int)] if status else [])
    fn.restype = ctypes.c_int
    return fn


def measure(vehicle: str, cc: str, n: int, folder: Path) -> dict:
    """Accuracy and speed of both exports for one vehicle (module docstring)."""
    veh = make_vehicle(vehicle)
    x, u0, v = sample(veh, np.random.default_rng(12345), n)
    travel = veh.upper - veh.lower
    out: dict = {}
    wls = make_allocator("wls", veh, hold=())
    _, src = export_wls_c(wls, folder, f"{vehicle}_wls")
    c_wls = _compile(cc, src, f"{vehicle}_wls", 7, False)
    neural = make_allocator("neural", veh, fallback=None)
    _, src = export_neural_c(neural, folder, f"{vehicle}_neural")
    c_neural = _compile(cc, src, f"{vehicle}_neural", 7, True)
    ones = np.ones(veh.n_u)

    py_wls, py_neural, wls_args, neural_args = [], [], [], []
    for i in range(n):
        wls.reset()
        r = wls.allocate(v[i], u0=u0[i], x=x[i])
        uc = np.clip(u0[i], veh.lower, veh.upper)
        f0, jac = wls.model(x[i], uc)
        py_wls.append(r.u)
        wls_args.append([np.ascontiguousarray(a, dtype=float) for a in
                         (jac.ravel(), r.demand - f0, uc, r.lower, r.upper, ones)])
        r = neural.allocate(v[i], u0=u0[i], x=x[i])
        py_neural.append(r.u)
        neural_args.append([np.ascontiguousarray(a, dtype=float) for a in
                            (x[i], u0[i], r.demand, r.lower, r.upper, ones)])
    wls_ptrs = [[a.ctypes.data_as(PTR) for a in args] for args in wls_args]
    neural_ptrs = [[a.ctypes.data_as(PTR) for a in args] for args in neural_args]
    c_w, c_n = np.zeros((n, veh.n_u)), np.zeros((n, veh.n_u))
    status = ctypes.c_int(0)
    st_ref = ctypes.byref(status)
    for i in range(n):
        c_wls(*wls_ptrs[i], c_w[i].ctypes.data_as(PTR))
        c_neural(*neural_ptrs[i], c_n[i].ctypes.data_as(PTR), st_ref)
    buf = np.zeros(veh.n_u)
    bp = buf.ctypes.data_as(PTR)

    def diff(a: np.ndarray, b: np.ndarray) -> dict:
        d = np.max(np.abs(a - b) / travel, axis=1)
        return {"max": float(d.max()), "p99": float(np.quantile(d, 0.99))}

    out["wls"] = {"difference_over_travel": diff(c_w, np.array(py_wls)),
                  "c_call_us": _median_us(lambda i: c_wls(*wls_ptrs[i], bp), n),
                  "python_allocate_us": _median_us(
                      lambda i: wls.allocate(v[i], u0=u0[i], x=x[i]), n)}
    tch = teacher(veh, **TEACHER_OPTIONS)
    t_u = np.array([(tch.reset(), tch.allocate(v[i], u0=u0[i], x=x[i]).u)[1] for i in range(n)])
    target = np.array([a[2] for a in neural_args])
    ref = eq9_costs(tch, x, u0, target, t_u)
    rc = eq9_costs(tch, x, u0, target, c_n) / ref
    rp = eq9_costs(tch, x, u0, target, np.array(py_neural)) / ref
    out["neural"] = {
        "difference_over_travel": diff(c_n, np.array(py_neural)),
        "eq9_cost_over_teacher": {
            "c": {"median": float(np.median(rc)), "p95": float(np.quantile(rc, 0.95))},
            "python": {"median": float(np.median(rp)), "p95": float(np.quantile(rp, 0.95))}},
        "c_call_us": _median_us(lambda i: c_neural(*neural_ptrs[i], bp, st_ref), n),
        "python_allocate_us": _median_us(lambda i: neural.allocate(v[i], u0=u0[i], x=x[i]), n),
    }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", nargs="+", default=["quadplane", "pvtol", "tiltrotor"])
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--out", default="docs/measurements/export_c.json")
    args = ap.parse_args()
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise SystemExit("no C compiler (cc or gcc) on PATH")
    results = {"command": "python benchmarks/bench_export_c.py", "samples": args.samples,
               "machine": platform.processor() or platform.machine(), "vehicles": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for vehicle in args.vehicles:
            results["vehicles"][vehicle] = r = measure(vehicle, cc, args.samples, Path(tmp))
            w, nn = r["wls"], r["neural"]
            print(f"{vehicle:10s} wls: max diff {w['difference_over_travel']['max']:.1e}, "
                  f"C {w['c_call_us']:.1f} µs vs allocate() {w['python_allocate_us']:.1f} µs | "
                  f"neural: max diff {nn['difference_over_travel']['max']:.1e}, eq.9/teacher "
                  f"C {nn['eq9_cost_over_teacher']['c']['median']:.3f} / "
                  f"{nn['eq9_cost_over_teacher']['c']['p95']:.3f}, Python "
                  f"{nn['eq9_cost_over_teacher']['python']['median']:.3f} / "
                  f"{nn['eq9_cost_over_teacher']['python']['p95']:.3f}; "
                  f"C {nn['c_call_us']:.1f} µs vs allocate() {nn['python_allocate_us']:.1f} µs")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(results, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
