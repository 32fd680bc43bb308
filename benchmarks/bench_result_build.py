"""Whether the fused call's result build is worth its trick: the packed result against a plain one.

    python benchmarks/bench_result_build.py [--out FILE.json]

The compiled single call (:class:`tiltbench.allocators.fastcall.FusedCall`) returns a
:class:`~tiltbench.allocators.result.PackedResult`: an instance made without the frozen
dataclass's ``__init__`` (``object.__new__`` and its ``__dict__``), whose arrays are views of
the call's one buffer sliced when first read and whose message is worded when read. The plain
alternative is the dataclass's own constructor with the eleven fields sliced and the message
worded at once (what every other path builds). This times, in one process, a whole
``allocate()`` call and the two builds of its result (best of 5 repeats), and reports what
the plain build would add as a share of the call.

The same question for the Python path (allocators with no compiled row solve, ``qp`` and
``edms``, and the compiled batch's result): its :class:`~tiltbench.allocators.problem.Problem`
and :class:`~tiltbench.allocators.result.AllocationResult` are made by
:func:`~tiltbench.allocators.result.frozen_from` (``object.__new__`` and ``__dict__``) rather
than the dataclasses' constructors; the second table times both builds against the call they
sit in. Prints the tables; ``--out`` writes JSON with the command, machine and date.
"""

from __future__ import annotations

import argparse
import json
import sys
import timeit

import numpy as np

from tiltbench.allocators import fastcall, make_allocator
from tiltbench.allocators.batch import BatchAllocator
from tiltbench.allocators.problem import Problem
from tiltbench.allocators.result import AllocationResult, PackedResult, frozen_from, worded
from tiltbench.artefacts import provenance
from tiltbench.vehicles import make_vehicle

CASES = (("pvtol", "piu"), ("pvtol", "wls"), ("quadplane", "wls"), ("quadplane", "sqp"))
PYTHON_CASES = (("pvtol", "qp"), ("tiltrotor", "edms"), ("quadplane", "qp"),
                ("quadplane", "wls/batch64"))
"""Python-path calls: single ``allocate()`` of allocators with no row solve, and a 64-row
compiled batch (one result per call)."""


def _best(fn, number: int) -> float:
    return min(timeit.repeat(fn, number=number, repeat=5)) / number


def measure(vehicle: str, name: str) -> dict[str, float]:
    """Seconds of one ``allocate()``, of the packed build and of the plain build."""
    veh = make_vehicle(vehicle)
    alloc = make_allocator(name, veh)
    x, u = veh.trim()
    v = np.asarray(veh.pseudo_control(x, u), float)
    res = alloc.allocate(v, u0=u, x=x)
    if not isinstance(res, PackedResult):
        raise RuntimeError(f"{vehicle} {name}: allocate() did not take the fused call")
    n_u, n_v = veh.n_u, veh.n_v
    buf = np.empty(4 * n_u + 3 * n_v)
    sat = np.zeros(n_u, bool)
    layout = fastcall._layout(n_u, n_v)
    words = (alloc, 0, 3, 0, 0, 0.0, 0)

    def packed() -> PackedResult:
        out = object.__new__(PackedResult)
        d = out.__dict__
        d["saturated"], d["iterations"], d["status"], d["solve_time"] = sat, 3, "optimal", 0.0
        d["_buf"], d["_layout"], d["_words"] = buf, layout, words
        return out

    def plain() -> AllocationResult:
        span = {k: buf[a:b] for k, (a, b) in layout.items()}
        return AllocationResult(saturated=sat, iterations=3, status="optimal", solve_time=0.0,
                                message=worded(*words, n_u), **span)

    return {"allocate_s": _best(lambda: alloc.allocate(v, u0=u, x=x), 20000),
            "packed_build_s": _best(packed, 50000), "plain_build_s": _best(plain, 50000)}


def measure_python_path(vehicle: str, name: str) -> dict[str, float]:
    """Seconds of one call, and of its result (and problem) built both ways."""
    veh = make_vehicle(vehicle)
    x, u = veh.trim()
    v = np.asarray(veh.pseudo_control(x, u), float)
    if name.endswith("/batch64"):
        batch = BatchAllocator([make_allocator(name.split("/")[0], veh) for _ in range(64)])
        vs, xs, us = np.tile(v, (64, 1)), np.tile(x, (64, 1)), np.tile(u, (64, 1))
        rows = np.arange(64)
        call = lambda: batch.allocate(rows, vs, us, xs)  # noqa: E731
        res, prob = call(), None
    else:
        alloc = make_allocator(name, veh)
        call = lambda: alloc.allocate(v, u0=u, x=x)  # noqa: E731
        res = call()
        if isinstance(res, PackedResult):
            raise RuntimeError(f"{vehicle} {name}: allocate() took the fused call")
        prob = alloc._fast_problem(v, u, x, None, None, None, None)
    fields = {k: getattr(res, k) for k in AllocationResult.__dataclass_fields__}
    builds = [(AllocationResult, fields)]
    if prob is not None:
        builds.append((Problem, {k: getattr(prob, k) for k in Problem.__dataclass_fields__}))
    fast = lambda: [frozen_from(c, f) for c, f in builds]  # noqa: E731
    plain = lambda: [c(**f) for c, f in builds]  # noqa: E731
    return {"call_s": _best(call, 300), "frozen_from_s": _best(fast, 50000),
            "constructor_s": _best(plain, 50000)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", help="write the numbers as JSON")
    a = p.parse_args()
    rows = {}
    print("| vehicle | allocator | allocate() [µs] | packed build [µs] | plain build [µs] | "
          "plain adds [% of the call] |\n|---|---|---:|---:|---:|---:|")
    for vehicle, name in CASES:
        m = measure(vehicle, name)
        m["plain_adds_share"] = (m["plain_build_s"] - m["packed_build_s"]) / m["allocate_s"]
        rows[f"{vehicle}/{name}"] = m
        print(f"| {vehicle} | {name} | {1e6 * m['allocate_s']:.2f} | "
              f"{1e6 * m['packed_build_s']:.2f} | {1e6 * m['plain_build_s']:.2f} | "
              f"{100 * m['plain_adds_share']:.0f} |")
    py = {}
    print("\n| vehicle | call | call [µs] | frozen_from [µs] | constructors [µs] | "
          "constructors add [% of the call] |\n|---|---|---:|---:|---:|---:|")
    for vehicle, name in PYTHON_CASES:
        m = measure_python_path(vehicle, name)
        m["constructor_adds_share"] = (m["constructor_s"] - m["frozen_from_s"]) / m["call_s"]
        py[f"{vehicle}/{name}"] = m
        print(f"| {vehicle} | {name} | {1e6 * m['call_s']:.2f} | {1e6 * m['frozen_from_s']:.2f} "
              f"| {1e6 * m['constructor_s']:.2f} | {100 * m['constructor_adds_share']:.1f} |")
    if a.out:
        doc = {**provenance(f"python benchmarks/bench_result_build.py {' '.join(sys.argv[1:])}"),
               "rows": rows, "python_path": py}
        with open(a.out, "w") as f:
            json.dump(doc, f, indent=1)


if __name__ == "__main__":
    main()
