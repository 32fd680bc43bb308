"""Allocator speed on the quad-plane 6×12 problem, against named baselines in the same run.

A smooth demand sequence (1000 steps at 500 Hz, every axis excited, large enough that actuators
saturate at times) is flown through the ``sqp`` allocator to give a smooth actuator trajectory;
the WLS problem linearised along it is the sequence ``(B, Δv, bounds)`` that every linear solver
then solves, each warm-started where it supports it:

* ``solve_wls`` (ours, numba active set, warm-started working set);
* OSQP (workspace set up once, updated and warm-started; tolerance 1e-12 as our ``qp``);
* scipy ``lsq_linear`` (BVLS);
* DAQP and quadprog when installed.

``piu`` is timed as ``solve_piu`` on the same problems. The nonlinear ``sqp`` allocator (its
default, and with the exact Hessian from the first iteration, ``gauss_newton_iterations=0``)
and its IPOPT reference run the same demand sequence through ``allocate`` (model evaluations
included), each warm-started from its previous solution (``u0`` = the last answer, as in a
closed loop with fast actuators); ``sqp``'s own solve is the ``solve_time`` its fused
``allocate()`` reports, and its ``_solve`` called from Python (the kernel and the Python
around it) is timed as well.
Run:

    python benchmarks/bench_allocators.py [--steps 1000] [--repeat 3]

Prints a Markdown table of per-call times (median and p99, µs).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np
from scipy.optimize import lsq_linear

from tiltbench.allocators import make_allocator, solve_wls
from tiltbench.allocators.pinv import solve_piu
from tiltbench.allocators.qp import OSQPBoxLSQ
from tiltbench.allocators.wls import _stack, wls_cost
from tiltbench.vehicles import make_vehicle


def demand_sequence(veh, steps: int, dt: float = 0.002) -> np.ndarray:
    """Smooth multi-axis demands around hover, occasionally beyond the attainable set."""
    x0, u0 = veh.trim()
    f0 = veh.pseudo_control(x0, u0)
    t = np.arange(steps) * dt
    amp = np.array([4.0, 4.0, 6.0, 8.0, 8.0, 3.0])
    freq = np.array([0.7, 1.1, 0.9, 1.7, 1.3, 0.5])
    phase = np.array([0.0, 1.0, 2.0, 0.5, 1.5, 2.5])
    return f0 + amp * np.sin(2 * np.pi * freq * t[:, None] + phase)


def linear_problems(veh, demands: np.ndarray) -> list[dict]:
    """The WLS problem linearised along a smooth actuator trajectory.

    The trajectory is the ``sqp`` answer to the demands (instant actuators). Flying the demands
    through WLS itself would not give correlated problems: with the seed's weights its answer
    chatters between tilt bounds from one step to the next (the oscillation of seed 001
    §4.5; measured here: 8 working-set changes per step, 16 active-set iterations median).
    """
    wls = make_allocator("wls", veh)
    sqp = make_allocator("sqp", veh)
    x, u = veh.trim()
    out = []
    for v in demands:
        _, jac = wls.model(x, u)
        g = wls.scale
        bn = jac * g[None, :]
        dv = v - veh.pseudo_control(x, u)
        u0n = u / g
        a, b = _stack(bn, dv, wls.W_v, wls.W_u, wls.u_d / g - u0n, wls.gamma)
        out.append({"B": bn, "dv": dv, "lo": veh.lower / g - u0n, "hi": veh.upper / g - u0n,
                    "ud": wls.u_d / g - u0n, "A": a, "b": b, "W_v": wls.W_v, "W_u": wls.W_u,
                    "gamma": wls.gamma})
        u = sqp.allocate(v, u0=u, x=x).u
    return out


def time_calls(fn: Callable[[dict], np.ndarray], problems: list[dict],
               repeat: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """Per-call times [s] (the best of ``repeat`` passes, per call) and the answers."""
    best = np.full(len(problems), np.inf)
    answers: list[np.ndarray] = []
    for _ in range(repeat):
        answers = []
        for i, p in enumerate(problems):
            t0 = time.perf_counter()
            sol = fn(p)
            best[i] = min(best[i], time.perf_counter() - t0)
            answers.append(sol)
    return best, answers


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    veh = make_vehicle("quadplane")
    demands = demand_sequence(veh, args.steps)
    problems = linear_problems(veh, demands)
    rows: list[tuple[str, np.ndarray, str]] = []

    def cost_gap(answers: list[np.ndarray], ref: list[np.ndarray]) -> str:
        gaps = []
        for p, a, r in zip(problems, answers, ref, strict=True):
            ca = wls_cost(p["B"], p["dv"], a, p["W_v"], p["W_u"], p["ud"], p["gamma"])
            cr = wls_cost(p["B"], p["dv"], r, p["W_v"], p["W_u"], p["ud"], p["gamma"])
            gaps.append((ca - cr) / max(cr, 1e-300))
        return f"{np.max(gaps):.1e}"

    state = {"ws": None}
    start = np.zeros(veh.n_u)  # each problem is in increments around its own u0

    def ours(p: dict) -> np.ndarray:
        u, info = solve_wls(p["B"], p["dv"], p["lo"], p["hi"], W_v=p["W_v"], W_u=p["W_u"],
                            u_d=p["ud"], gamma=p["gamma"], u0=start,
                            working_set=state["ws"])
        state["ws"] = info["working_set"]
        return u

    t_ours, ref = time_calls(ours, problems, args.repeat)
    sat = np.mean([np.any(s <= p["lo"] + 1e-9) or np.any(s >= p["hi"] - 1e-9)
                   for s, p in zip(ref, problems, strict=True)])
    rows.append(("solve_wls (ours, active set, warm)", t_ours, "0 (reference)"))

    t, _ = time_calls(lambda p: solve_piu(p["B"], p["dv"], p["ud"]), problems, args.repeat)
    rows.append(("solve_piu (ours, unconstrained)", t, "n/a"))

    qp = OSQPBoxLSQ(veh.n_u)

    def osqp_call(p: dict) -> np.ndarray:
        x, _, _ = qp.solve(p["A"], p["b"], p["lo"], p["hi"], start)
        return np.clip(x, p["lo"], p["hi"])

    t, ans = time_calls(osqp_call, problems, args.repeat)
    rows.append(("OSQP 1.x (warm, eps 1e-12)", t, cost_gap(ans, ref)))

    t, ans = time_calls(lambda p: lsq_linear(p["A"], p["b"], bounds=(p["lo"], p["hi"]),
                                             method="bvls").x, problems, args.repeat)
    rows.append(("scipy lsq_linear (BVLS)", t, cost_gap(ans, ref)))

    try:
        import daqp

        def daqp_call(p: dict) -> np.ndarray:
            h = 2.0 * p["A"].T @ p["A"]
            f = -2.0 * p["A"].T @ p["b"]
            x, *_ = daqp.solve(h, f, np.zeros((0, veh.n_u)), p["hi"], p["lo"])
            return np.asarray(x)

        t, ans = time_calls(daqp_call, problems, args.repeat)
        rows.append(("DAQP (dual active set)", t, cost_gap(ans, ref)))
    except ImportError:
        pass
    try:
        import quadprog

        eye = np.eye(veh.n_u)
        c_mat = np.hstack([eye, -eye])

        def quadprog_call(p: dict) -> np.ndarray:
            g = 2.0 * p["A"].T @ p["A"]
            a = 2.0 * p["A"].T @ p["b"]
            return quadprog.solve_qp(g, a, c_mat, np.concatenate([p["lo"], -p["hi"]]))[0]

        t, ans = time_calls(quadprog_call, problems, args.repeat)
        rows.append(("quadprog (Goldfarb-Idnani)", t, cost_gap(ans, ref)))
    except ImportError:
        pass

    x0, u0 = veh.trim()
    # the bare SQP solve (kernel + its Python call) on the same warm-started sequence
    sqp = make_allocator("sqp", veh)
    from tiltbench.allocators.problem import build_problems

    def bare_sequence() -> tuple[np.ndarray, np.ndarray]:
        times, its = np.empty(len(demands)), np.empty(len(demands))
        u = u0.copy()
        for i, v in enumerate(demands):
            p = build_problems(veh, v, u, x0, None, None, None, veh.lower, veh.upper,
                               held=sqp.held, trim=sqp._trim, rate=sqp._rate,
                               evaluate=sqp._pseudo_control)[0][0]
            t0 = time.perf_counter()
            u, it, _, _ = sqp._solve(p)
            times[i] = time.perf_counter() - t0
            its[i] = it
        return times, its

    bare_sequence()
    t_bare, it_bare = bare_sequence()
    rows.append((f"sqp `_solve` called from Python (ours, warm), median "
                 f"{np.median(it_bare):.0f} it", t_bare, "n/a"))
    for label, name, opts in (("sqp allocate (ours, warm)", "sqp", {}),
                              ("sqp allocate (ours, exact Hessian throughout, warm)", "sqp",
                               {"gauss_newton_iterations": 0}),
                              ("sqp allocate, CasADi IPOPT (warm)", "sqp", {"method": "ipopt"})):
        alloc = make_allocator(name, veh, **opts)
        alloc.allocate(demands[0], u0=u0, x=x0)  # compile / set up outside the timing
        best = np.full(len(demands), np.inf)
        solve = np.full(len(demands), np.inf)
        iters = np.zeros(len(demands))
        for _ in range(min(args.repeat, 2)):
            u = u0.copy()
            for i, v in enumerate(demands):
                t0 = time.perf_counter()
                res = alloc.allocate(v, u0=u, x=x0)
                best[i] = min(best[i], time.perf_counter() - t0)
                solve[i] = min(solve[i], res.solve_time)
                iters[i] = res.iterations
                u = res.u
        if not opts:  # the solve's own time, as allocate() reports it (the fused call's clock)
            rows.append((f"sqp solve (ours, warm; allocate()'s solve_time), median "
                         f"{np.median(iters):.0f} it", solve, "n/a"))
        rows.append((f"{label}, median {np.median(iters):.0f} it", best, "n/a"))

    print(f"quad-plane 6×12, {args.steps} correlated demands, {100 * sat:.0f} % of WLS answers "
          f"with an actuator at a bound\n")
    print("| solver | median [µs] | p99 [µs] | worst relative cost gap to ours |")
    print("|---|---:|---:|---:|")
    for label, t, gap in rows:
        print(f"| {label} | {np.median(t) * 1e6:.1f} | {np.percentile(t, 99) * 1e6:.1f} | {gap} |")


if __name__ == "__main__":
    main()
