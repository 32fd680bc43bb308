"""``neural`` against ``sqp`` on demands from the whole actuator box, not the training ranges.

    python benchmarks/bench_full_box.py [--vehicle quadplane] [--draws 2000] [--ipopt]
        [--caps 10,20,30] [--out FILE.json]

Each draw takes the hover trim state, actuators ``u0`` uniform in the bounds, and the demand
``v = f(x, u0) + δ`` with ``δ`` uniform within ±20 % of the spread of ``f(x, u0)`` over the
draws per axis, so that some demands are reachable and others not. ``sqp`` and ``neural``
(the default, with its projection) each allocate every draw, warm-started from ``u0``; each
call of ``allocate()`` is timed alone. Reported per group of draws, *met* (``sqp`` reported
``optimal``: the demand is reachable) and *not met* (``infeasible_demand``, or
``max_iterations`` before it could tell): the median and 99th percentile time per call of
each, their ratio, and how often ``neural`` said its input lay outside its training ranges
or fell back (``out_of_range``, ``fallback``), and ``sqp``'s iterations (median, and the
share at its cap; of the draws at the cap, the share with an actuator at a bound). With
``--ipopt`` the same draws are also solved by the reference solver (``sqp`` with
``method="ipopt"``, exact Hessian, tolerance 1e-12) from the same start, to show how many
iterations the problem itself takes: its median iterations, and by how much ``sqp``'s eq. 9
cost lies above IPOPT's (median and 90th percentile, relative).
With ``--caps 10,20,30`` the draws are also allocated by ``sqp`` with each of those iteration
caps (and with the default, 60): the time per call (median, p99) and how far the eq. 9 cost
of the capped answer lies above the converged one (``sqp`` with a 1000-iteration cap from the
same start), per group: what a tighter cap buys in time and costs in optimality.
Beside them, ``sqp`` with the exact Hessian from its first iteration
(``gauss_newton_iterations=0``, no Gauss–Newton phase) allocates the same draws: its time
and iterations, the baseline of the default's Gauss–Newton phase.
Timings are this machine's, all allocators in the same run, alternating draw by draw;
``--block N`` gives each allocator ``N`` consecutive draws in its turn (the caps section runs
each cap over all the draws in a row). Every call is timed alone, and each allocator sees the
same draws in the same order whatever the order of turns. On the 2-core developer machine the
medians move by up to ±20 % between runs and between these orders (2000 draws: ``sqp`` 285 µs
alternating, 311 µs in blocks of 50, 231 and 249 µs at its default cap in the two runs' caps
sections; ``neural`` 30 µs alternating, 24 µs in blocks): compare allocators within one run
and one order.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from collections import Counter

import numpy as np

from tiltbench.allocators import make_allocator
from tiltbench.vehicles import make_vehicle


def full_box_draws(veh, draws: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The hover trim state ``x``, actuators ``u0`` ``(draws, n_u)`` and demands ``v``.

    ``u0`` uniform in the bounds; ``v = f(x, u0) + δ``, ``δ`` uniform within ±20 % of the
    spread of ``f(x, u0)`` over the draws per axis (the module docstring).
    """
    x, _ = veh.trim()
    rng = np.random.default_rng(seed)
    u0 = rng.uniform(veh.lower, veh.upper, (draws, veh.n_u))
    f0 = np.array([np.asarray(veh.pseudo_control(x, u), float) for u in u0])
    v = f0 + rng.uniform(-0.2, 0.2, f0.shape) * f0.std(axis=0)
    return x, u0, v


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicle", default="quadplane")
    ap.add_argument("--draws", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=20261223)
    ap.add_argument("--out", default=None)
    ap.add_argument("--block", type=int, default=1,
                    help="consecutive draws each allocator takes in its turn (1: alternate)")
    ap.add_argument("--ipopt", action="store_true",
                    help="also solve every draw with IPOPT (iterations and cost, not timed)")
    ap.add_argument("--caps", default=None,
                    help="comma-separated sqp iteration caps to time against the converged cost")
    args = ap.parse_args(argv)
    veh = make_vehicle(args.vehicle)
    x, u0, v = full_box_draws(veh, args.draws, args.seed)
    allocs = {name: make_allocator(name, veh) for name in ("sqp", "neural")}
    allocs["sqp_exact"] = make_allocator("sqp", veh, gauss_newton_iterations=0)
    for a in allocs.values():  # compile and warm
        for k in range(min(20, args.draws)):
            a.allocate(v[k], u0=u0[k], x=x)
    times = {name: np.empty(args.draws) for name in allocs}
    results: dict[str, list] = {name: [] for name in allocs}
    for b0 in range(0, args.draws, args.block):
        for name, a in allocs.items():
            for k in range(b0, min(b0 + args.block, args.draws)):
                t0 = time.perf_counter()
                res = a.allocate(v[k], u0=u0[k], x=x)
                times[name][k] = time.perf_counter() - t0
                results[name].append(res)  # read afterwards: nothing else runs between calls
    status = {name: [str(r.status) for r in rs] for name, rs in results.items()}
    iterations = np.array([r.iterations for r in results["sqp"]], dtype=float)
    exact_iterations = np.array([r.iterations for r in results["sqp_exact"]], dtype=float)
    lo, hi = np.asarray(veh.lower), np.asarray(veh.upper)
    at_bound = np.array([np.any((r.u <= lo + 1e-9) | (r.u >= hi - 1e-9))
                         for r in results["sqp"]])
    cap = allocs["sqp"].max_iter
    reference = _ipopt(veh, x, u0, v) if args.ipopt else None
    feasible = np.array([s == "optimal" for s in status["sqp"]])
    groups = {"all": np.ones(args.draws, bool), "met": feasible, "not met": ~feasible}
    out = {"command": "python benchmarks/bench_full_box.py " + " ".join(
               argv if argv is not None else __import__("sys").argv[1:]),
           "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "machine": {"platform": platform.platform(), "python": platform.python_version(),
                       "cpus": os.cpu_count()},
           "vehicle": args.vehicle, "draws": args.draws, "block": args.block, "groups": {}}
    print(f"| {args.vehicle}, draws | n | sqp median / p99 [µs] | neural median / p99 [µs] | "
          "median ratio | neural out of range or fallback | sqp iterations (at cap) | "
          "sqp, exact Hessian throughout: median / p99 [µs], iterations (at cap) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for g, m in groups.items():
        if not m.any():
            continue
        row = {"n": int(m.sum()),
               "sqp_status": dict(Counter(np.array(status["sqp"])[m].tolist())),
               "neural_status": dict(Counter(np.array(status["neural"])[m].tolist()))}
        for name in allocs:
            t = times[name][m] * 1e6
            row[f"{name}_median_us"] = float(np.median(t))
            row[f"{name}_p99_us"] = float(np.percentile(t, 99))
        row["ratio_median"] = row["sqp_median_us"] / row["neural_median_us"]
        other = sum(n for s, n in row["neural_status"].items()
                    if s in ("fallback", "out_of_range"))
        row["neural_fallback_fraction"] = other / row["n"]
        row["sqp_iterations_median"] = float(np.median(iterations[m]))
        row["sqp_at_cap_fraction"] = float(np.mean(iterations[m] >= cap))
        row["sqp_exact_iterations_median"] = float(np.median(exact_iterations[m]))
        row["sqp_exact_at_cap_fraction"] = float(np.mean(exact_iterations[m] >= cap))
        capped = m & (iterations >= cap)
        row["sqp_at_cap_with_bound_fraction"] = (float(np.mean(at_bound[capped]))
                                                 if capped.any() else None)
        if reference is not None:
            it_ref, gap = reference
            row["ipopt_iterations_median"] = float(np.median(it_ref[m]))
            row["sqp_cost_above_ipopt_median"] = float(np.median(gap[m]))
            row["sqp_cost_above_ipopt_p90"] = float(np.percentile(gap[m], 90))
        out["groups"][g] = row
        print(f"| {g} | {row['n']} | {row['sqp_median_us']:.0f} / {row['sqp_p99_us']:.0f} | "
              f"{row['neural_median_us']:.0f} / {row['neural_p99_us']:.0f} | "
              f"{row['ratio_median']:.1f}× | {100 * row['neural_fallback_fraction']:.1f} % | "
              f"{row['sqp_iterations_median']:.0f} ({100 * row['sqp_at_cap_fraction']:.0f} %) | "
              f"{row['sqp_exact_median_us']:.0f} / {row['sqp_exact_p99_us']:.0f}, "
              f"{row['sqp_exact_iterations_median']:.0f} "
              f"({100 * row['sqp_exact_at_cap_fraction']:.0f} %) |")
    if args.caps:
        caps = sorted({int(c) for c in args.caps.split(",")} | {int(cap)})
        out["caps"] = _caps(veh, x, u0, v, caps, groups)
        print("| sqp cap | draws | median / p99 [µs] | cost above converged, median / p90 |")
        print("|---:|---|---:|---:|")
        for c, rows in out["caps"].items():
            for g, r in rows.items():
                print(f"| {c} | {g} | {r['median_us']:.0f} / {r['p99_us']:.0f} | "
                      f"{r['cost_above_converged_median']:.1e} / "
                      f"{r['cost_above_converged_p90']:.1e} |")
    if args.out:
        from tiltbench.artefacts import atomic_write_json
        atomic_write_json(args.out, out)
    print(json.dumps({g: {"sqp": r["sqp_status"], "neural": r["neural_status"]}
                      for g, r in out["groups"].items()}))
    return 0


def _ipopt(veh, x: np.ndarray, u0: np.ndarray, v: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray]:
    """IPOPT's iterations per draw, and ``sqp``'s eq. 9 cost above IPOPT's (relative).

    Both solve each draw alone from ``u0`` (``solve_from``: no warm active set).
    """
    sqp = make_allocator("sqp", veh)
    ipopt = make_allocator("sqp", veh, method="ipopt")
    n = len(u0)
    its, gap = np.empty(n), np.empty(n)
    for k in range(n):
        its[k] = ipopt.allocate(v[k], u0=u0[k], x=x).iterations
        ipopt.reset()
        _, c_ref, _ = ipopt.solve_from(v[k], x, u0[k], u0[k])
        _, c_sqp, _ = sqp.solve_from(v[k], x, u0[k], u0[k])
        gap[k] = (c_sqp - c_ref) / max(abs(c_ref), 1e-300)
    return its, gap


def _caps(veh, x: np.ndarray, u0: np.ndarray, v: np.ndarray, caps: list[int],
          groups: dict[str, np.ndarray]) -> dict[str, dict[str, dict[str, float]]]:
    """Per iteration cap and group: time per ``allocate()`` and the cost above the converged.

    The converged cost is ``sqp``'s with a 1000-iteration cap from the same start; each
    capped answer's eq. 9 cost is evaluated from the same start point (``solve_from``'s
    problem), so a call's own warm active set is the only thing the timed call adds.
    """
    n = len(u0)
    converged = make_allocator("sqp", veh, max_iter=1000)
    ref = np.array([converged.solve_from(v[k], x, u0[k], u0[k])[1] for k in range(n)])
    out: dict[str, dict[str, dict[str, float]]] = {}
    for c in caps:
        a = make_allocator("sqp", veh, max_iter=c)
        for k in range(min(20, n)):  # warm, as the main loop
            a.allocate(v[k], u0=u0[k], x=x)
        t, cost = np.empty(n), np.empty(n)
        for k in range(n):
            t0 = time.perf_counter()
            a.allocate(v[k], u0=u0[k], x=x)
            t[k] = time.perf_counter() - t0
            cost[k] = a.solve_from(v[k], x, u0[k], u0[k])[1]
        gap = (cost - ref) / np.maximum(np.abs(ref), 1e-300)
        out[str(c)] = {g: {"median_us": float(np.median(t[m] * 1e6)),
                           "p99_us": float(np.percentile(t[m] * 1e6, 99)),
                           "cost_above_converged_median": float(np.median(gap[m])),
                           "cost_above_converged_p90": float(np.percentile(gap[m], 90))}
                       for g, m in groups.items() if m.any()}
    return out


if __name__ == "__main__":
    raise SystemExit(main())
