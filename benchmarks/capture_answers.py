"""Every allocator's answers, captured to a file, and two captures compared: the bit-for-bit check.

    python benchmarks/capture_answers.py capture OUT.npz [--vehicles pvtol ...] [--calls 60]
    python benchmarks/capture_answers.py compare A.npz B.npz

A change meant to leave the allocators' answers alone (a compile-time or speed change) is
checked by capturing before and after (the old code from a worktree on ``PYTHONPATH``) and
comparing. ``capture`` runs, per vehicle and allocator, ``--calls`` single ``allocate()``
calls from actuators near the trim with demands off what they give (every third call with one
actuator partly failed, every fourth with rate bounds, every fifth with INDI feedback; a
fixed seed, so the same calls before and after; ``qp`` and ``edms`` a third as many), then
one batch of four through :class:`~tiltbench.allocators.batch.BatchAllocator`. It stores the
actuators, achieved pseudo-controls, residuals, iterations and statuses. ``compare`` prints
every array that differs and exits 1 if any does.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

SLOW = ("qp", "edms")
"""Allocators given a third of the calls (hundreds of µs to ms each)."""


def capture(vehicles: list[str], calls: int) -> dict[str, np.ndarray]:
    """The answers of every allocator of ``vehicles``: name → array (module docstring)."""
    from tiltbench.allocators import available_allocators, make_allocator
    from tiltbench.allocators.batch import BatchAllocator
    from tiltbench.vehicles import make_vehicle

    out: dict[str, np.ndarray] = {}
    for vn in vehicles:
        veh = make_vehicle(vn)
        x0, trim = veh.trim()
        span = veh.upper - veh.lower
        for name in available_allocators(vn):
            rng = np.random.default_rng([5, len(name)])
            a = make_allocator(name, veh)
            rows, statuses = [], []
            for i in range(calls // 3 if name in SLOW else calls):
                u0 = np.clip(trim + rng.uniform(-0.1, 0.1, veh.n_u) * span, veh.lower, veh.upper)
                f0 = np.asarray(veh.pseudo_control(x0, u0), float)
                v = f0 + rng.normal(0.0, 0.1, veh.n_v) * (np.abs(f0) + 1.0)
                health = np.ones(veh.n_u)
                if i % 3 == 1:
                    health[rng.integers(veh.n_u)] = rng.uniform(0.0, 1.0)
                kw = {}
                if i % 4 == 2:
                    kw["dt"] = 0.01
                if i % 5 == 3:
                    kw["ydot0"] = f0 + rng.normal(0.0, 0.05, veh.n_v)
                r = a.allocate(v, u0=u0, x=x0, health=health, **kw)
                rows.append(np.concatenate([r.u, r.achieved, r.residual, [r.iterations]]))
                statuses.append(str(r.status))
            out[f"{vn}/{name}"] = np.array(rows)
            out[f"{vn}/{name}/status"] = np.array(statuses)
            batch = BatchAllocator([make_allocator(name, veh) for _ in range(4)])
            u0 = np.clip(trim + rng.uniform(-0.1, 0.1, (4, veh.n_u)) * span, veh.lower, veh.upper)
            f0 = np.array([np.asarray(veh.pseudo_control(x0, u), float) for u in u0])
            v = f0 + rng.normal(0.0, 0.1, f0.shape) * (np.abs(f0) + 1.0)
            r = batch.allocate(np.arange(4), v, u0, np.tile(x0, (4, 1)))
            out[f"{vn}/{name}/batch"] = np.concatenate([r.u, r.achieved, r.residual], axis=1)
            print(f"{vn} {name}", flush=True)
    return out


def compare(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> list[str]:
    """The names whose arrays differ (or exist in only one capture), NaN equal to NaN."""
    bad = sorted(set(a) ^ set(b))
    for k in sorted(set(a) & set(b)):
        x, y = a[k], b[k]
        same = (x.shape == y.shape and (np.array_equal(x, y) if x.dtype.kind in "US"
                                        else np.array_equal(x, y, equal_nan=True)))
        if not same:
            bad.append(k)
    return bad


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("capture", help="capture every allocator's answers")
    c.add_argument("out")
    c.add_argument("--vehicles", nargs="+",
                   default=["pvtol", "quadplane", "tiltrotor", "quadrotor"])
    c.add_argument("--calls", type=int, default=60)
    k = sub.add_parser("compare", help="compare two captures")
    k.add_argument("a")
    k.add_argument("b")
    args = ap.parse_args(argv)
    if args.cmd == "capture":
        np.savez(args.out, **capture(args.vehicles, args.calls))
        return 0
    with np.load(args.a) as fa, np.load(args.b) as fb:
        bad = compare(dict(fa), dict(fb))
        n = len(set(fa.files) | set(fb.files))
    for name in bad:
        print(f"differs: {name}")
    print(f"{n} arrays, {len(bad)} differ")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
