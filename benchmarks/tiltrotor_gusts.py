"""Seed 002 Figs. 20–22 in turbulence: how `gi` and `nullspace` share the channels in transition II.

The seed's comparison flies the transition in its hardware-in-the-loop simulator, where the
roll and yaw channels carry disturbances; its Fig. 20 shows the energy-optimised allocation
deflecting the aileron ``A_d`` more and using less differential thrust ``T_n``. Without a
disturbance the model's roll and yaw demands are zero through the transition, so this script
flies it in Dryden turbulence (``tiltbench.control.wind``, no mean wind, seeded) and reports,
over transition II, each effector's RMS, the roll error and the allocation energy.

Usage: ``python benchmarks/tiltrotor_gusts.py [--levels light moderate] [--seed 3]
[--out docs/measurements/tiltrotor_gusts.json]``
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from tiltbench.control.closed_loop import run_closed_loop
from tiltbench.control.plant import nominal_plant
from tiltbench.control.registry import classical_controller, classical_outer_loop
from tiltbench.control.wind import Wind
from tiltbench.eval.runs import build_allocator, scenario
from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.profile import get_profile


def fly(level: str, seed: int) -> dict:
    """Both allocators through the transition in one turbulence field; transition II figures.

    The benchmark's closed loop (the profile's controller, outer loop and envelope, the
    ``gi`` and ``nullspace`` of the ``tiltrotor-paper`` preset), in the plant with the wind.
    """
    veh = make_vehicle("tiltrotor")
    fp = get_profile(veh).flight
    plant = nominal_plant(veh).with_wind(Wind(mean=[0.0, 0.0, 0.0], turbulence=level,
                                              seed=seed))
    out = {}
    for name in ("gi", "nullspace"):
        log = run_closed_loop(veh, classical_controller(veh), build_allocator(name, veh),
                              scenario("tiltrotor", "transition"), envelope=fp.inside,
                              incremental=fp.incremental, outer_loop=classical_outer_loop(veh),
                              plant=plant)
        sel = np.array([fp.phase_of(x) == "transition_2" for x in log.x])
        u = log.u[sel]
        rms = np.sqrt(np.mean(u**2, axis=0))
        out[name] = {
            "terminated": bool(log.terminated),
            "seconds_in_transition_2": float(sel.sum() * log.meta["dt"]),
            "rms": {"T_n [N]": float(rms[1]), "T_b [N]": float(rms[2]),
                    "A_b [deg]": float(np.degrees(rms[3])),
                    "A_t [deg]": float(np.degrees(rms[4])),
                    "A_d [deg]": float(np.degrees(rms[5]))},
            "roll_error_rms_deg": float(np.degrees(np.sqrt(np.mean(log.x[sel, 6] ** 2)))),
            "yaw_error_rms_deg": float(np.degrees(np.sqrt(np.mean(log.x[sel, 8] ** 2)))),
            "allocation_energy_j": float(veh.allocation_power(log.x[sel], u).sum()
                                         * log.meta["dt"]),
        }
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", nargs="+", default=["light", "moderate"])
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--out", default="docs/measurements/tiltrotor_gusts.json")
    args = ap.parse_args()
    t0 = time.perf_counter()
    results = {level: fly(level, args.seed) for level in args.levels}
    doc = {"command": "python benchmarks/tiltrotor_gusts.py " + " ".join(
        ["--levels", *args.levels, "--seed", str(args.seed), "--out", args.out]),
        "seconds": time.perf_counter() - t0, "results": results}
    with open(args.out, "w") as fh:
        json.dump(doc, fh, indent=1)
    for level, res in results.items():
        for name, r in res.items():
            print(f"{level:9s} {name:9s} " + ", ".join(f"{k} {v:.3g}" for k, v in r["rms"].items())
                  + f"; roll {r['roll_error_rms_deg']:.2f} deg; E {r['allocation_energy_j']:.0f} J")


if __name__ == "__main__":
    main()
