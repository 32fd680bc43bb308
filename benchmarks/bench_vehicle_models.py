"""Time pseudo_control and effectiveness: numpy (dual numbers) vs compiled CasADi Functions.

Per call (one state/actuator pair, from Python) and for a batch of 100 000 pairs. Run:

    python benchmarks/bench_vehicle_models.py [--batch 100000] [--repeat 5]

Prints a Markdown table (µs per call, ms per batch; the best of ``--repeat`` runs).
"""

from __future__ import annotations

import argparse
import sys
import timeit
from functools import partial
from pathlib import Path

import casadi as ca
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from conftest import random_actuators, random_states  # noqa: E402

from tiltbench.vehicles import available_vehicles, make_vehicle  # noqa: E402


def best(fn, number: int, repeat: int) -> float:
    """Best time per call [s] over ``repeat`` runs of ``number`` calls."""
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    print(f"| vehicle | function | numpy per call [µs] | CasADi per call [µs] | "
          f"numpy batch {args.batch} [ms] | CasADi batch {args.batch} [ms] |")
    print("|---|---|---:|---:|---:|---:|")
    for name in available_vehicles():
        veh = make_vehicle(name)
        x1, u1 = veh.trim()
        xb = random_states(name, rng, args.batch)
        ub = random_actuators(veh, rng, args.batch)
        xb_dm, ub_dm = ca.DM(xb.T), ca.DM(ub.T)
        for fname in ("pseudo_control", "effectiveness"):
            np_fn = getattr(veh, fname)
            ca_fn = veh.casadi_function(fname)
            ca_map = ca_fn.map(args.batch)
            t_np1 = best(partial(np_fn, x1, u1), 300, args.repeat) * 1e6
            t_ca1 = best(partial(ca_fn, x1, u1), 300, args.repeat) * 1e6
            t_npb = best(partial(np_fn, xb, ub), 1, args.repeat) * 1e3
            t_cab = best(partial(ca_map, xb_dm, ub_dm), 1, args.repeat) * 1e3
            print(f"| {name} | {fname} | {t_np1:.1f} | {t_ca1:.1f} | {t_npb:.1f} "
                  f"| {t_cab:.1f} |")


if __name__ == "__main__":
    main()
