"""Where ``sqp``'s iterations go on demands from the whole actuator box.

    python benchmarks/sqp_path.py [--vehicle quadplane] [--draws 500] [--probes 5,10,20,40]
        [--out FILE.json]

The draws of ``benchmarks/bench_full_box.py`` (same seed: the same demands). Each draw is
solved from ``u0`` to convergence (``sqp`` with a 1000-iteration cap), and again stopped after
each probe's number of iterations. At every probe, over the draws still iterating there:
how far the eq. 9 cost lies above the converged one (relative), how much of the distance
from ``u0`` to the converged actuators is still to go (normalised units, Euclidean), and
whether the exact eq. 9 Hessian at that iterate (:meth:`SQPAllocator.hessian_at`) has a
negative eigenvalue, with the most negative one against ``2 min(γ_u W_u²)``, the curvature
of the actuator term alone. An indefinite Hessian is where the exact-Hessian iteration
replaces eigenvalues by their magnitudes, and where its steps stop being Newton steps. The
same for the converged points. Both ways of iterating are probed on the same draws: the
exact Hessian from the first iteration (``gauss_newton_iterations=0``) and the default,
Gauss–Newton iterations first.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_full_box import full_box_draws  # noqa: E402

from tiltbench.allocators import make_allocator  # noqa: E402
from tiltbench.vehicles import make_vehicle  # noqa: E402


def _curvature(alloc, v: np.ndarray, x: np.ndarray, u0: np.ndarray, u: np.ndarray,
               ref: float) -> tuple[bool, float]:
    """Whether the eq. 9 Hessian at ``u`` is indefinite, and its lowest eigenvalue / ``ref``."""
    w = np.linalg.eigvalsh(alloc.hessian_at(v, x, u0, u))
    return bool(w[0] < -1e-12 * np.max(np.abs(w))), float(w[0] / ref)


METHODS = {"exact Hessian throughout": {"gauss_newton_iterations": 0},
           "Gauss–Newton first (the default)": {}}


def _summary(r: dict[str, list]) -> dict[str, float | int | None]:
    ind = np.array(r["indefinite"], bool)
    low = np.array(r["lowest"])
    out = {"n": int(ind.size), "indefinite_fraction": float(ind.mean()) if ind.size else None,
           "lowest_over_actuator_curvature_median":
               float(np.median(low[ind])) if ind.any() else None}
    if "gap" in r:
        out["cost_above_converged_median"] = float(np.median(r["gap"])) if ind.size else None
        out["distance_left_median"] = float(np.median(r["left"])) if ind.size else None
    return out


def _probe(veh, x: np.ndarray, u0: np.ndarray, v: np.ndarray, probes: list[int],
           options: dict) -> dict:
    """One method's solves, converged and stopped at each probe (the module docstring)."""
    conv = make_allocator("sqp", veh, max_iter=1000, **options)
    stopped = {k: make_allocator("sqp", veh, max_iter=k, **options) for k in probes}
    g = conv.scale
    ref = 2.0 * float(np.min(conv.wus ** 2))
    n = len(u0)
    iterations = np.empty(n)
    end: dict[str, list] = {"indefinite": [], "lowest": []}
    rows: dict[int, dict[str, list]] = {k: {"gap": [], "left": [], "indefinite": [],
                                            "lowest": []} for k in probes}
    for d in range(n):
        u_c, c_c, _ = conv.solve_from(v[d], x, u0[d], u0[d])
        conv.reset()
        iterations[d] = conv.allocate(v[d], u0=u0[d], x=x).iterations
        conv.reset()
        ind, low = _curvature(conv, v[d], x, u0[d], u_c, ref)
        end["indefinite"].append(ind)
        end["lowest"].append(low)
        dist0 = np.linalg.norm((u0[d] - u_c) / g)
        for k in probes:
            if iterations[d] <= k:
                continue
            u_k, c_k, _ = stopped[k].solve_from(v[d], x, u0[d], u0[d])
            r = rows[k]
            r["gap"].append((c_k - c_c) / max(abs(c_c), 1e-300))
            r["left"].append(np.linalg.norm((u_k - u_c) / g) / max(dist0, 1e-300))
            ind, low = _curvature(conv, v[d], x, u0[d], u_k, ref)
            r["indefinite"].append(ind)
            r["lowest"].append(low)
    return {"options": options, "actuator_curvature": ref,
            "iterations_median": float(np.median(iterations)),
            "iterations_p90": float(np.percentile(iterations, 90)),
            "probes": {str(k): _summary(r) for k, r in rows.items()},
            "converged": _summary(end)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="quadplane")
    ap.add_argument("--draws", type=int, default=500)
    ap.add_argument("--seed", type=int, default=20261223)
    ap.add_argument("--probes", default="5,10,20,40",
                    help="comma-separated iteration counts to stop at")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    probes = sorted({int(p) for p in args.probes.split(",")})
    if not probes or probes[0] < 1:
        raise ValueError(f"probes: expected positive iteration counts, got {args.probes!r}")
    veh = make_vehicle(args.vehicle)
    x, u0, v = full_box_draws(veh, args.draws, args.seed)
    doc = {"command": "python benchmarks/sqp_path.py " + " ".join(
               argv if argv is not None else sys.argv[1:]),
           "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "machine": {"platform": platform.platform(), "python": platform.python_version(),
                       "cpus": os.cpu_count()},
           "vehicle": args.vehicle, "draws": args.draws, "methods": {}}
    for method, options in METHODS.items():
        doc["methods"][method] = _probe(veh, x, u0, v, probes, options)
        doc["actuator_curvature"] = doc["methods"][method].pop("actuator_curvature")
    for method, m in doc["methods"].items():
        print(f"{args.vehicle}, {args.draws} draws, {method}: sqp converges in a median "
              f"{m['iterations_median']:.0f} iterations (90th percentile "
              f"{m['iterations_p90']:.0f})")
        print("| after | draws still iterating | cost above converged | distance left | "
              "Hessian indefinite | lowest eigenvalue / actuator curvature |")
        print("|---:|---:|---:|---:|---:|---:|")
        for k, r in m["probes"].items():
            if not r["n"]:
                continue
            low = r["lowest_over_actuator_curvature_median"]
            print(f"| {k} | {r['n']} | {r['cost_above_converged_median']:.1e} | "
                  f"{100 * r['distance_left_median']:.0f} % | "
                  f"{100 * r['indefinite_fraction']:.0f} % | "
                  f"{'–' if low is None else f'{low:.0f}'} |")
        print(f"converged: Hessian indefinite at "
              f"{100 * m['converged']['indefinite_fraction']:.0f} % of the draws")
    if args.out:
        from tiltbench.artefacts import atomic_write_json
        atomic_write_json(args.out, doc)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
