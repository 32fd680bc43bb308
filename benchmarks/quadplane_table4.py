"""Seed 001 Table 4's flight outcomes against the delay of INDI's measurement.

Seed 001 flew its six allocators on the quad-plane (§4.5, Table 4): the nonlinear CA (``sqp``)
and WLS with the local tilting constraint at δc = 10° succeeded, WLS with the seed's ``W_u``
(eq. 19) failed with uncontrolled actuator oscillation, and WLS with ``W_u = I``, WLS at
δc = 5° and the pseudo-inverse were partially successful. On the design model every allocator
flies the manoeuvre, because INDI's feedback — the measured pseudo-control ``ẏ0`` (seed 001
eqs. 4–9) — is the airframe's acceleration of the same period. On the vehicle it is an
accelerometer and actuator feedback, filtered and late; this script delays it by ``k``
control periods (``Plant.imu_delay``, everything else the model) and classifies each flight as
the seed does:

- *successful*: inside the profile's success bounds (position 0.5 m, attitude 6°);
- *partially successful*: inside the envelope but tracking beyond those bounds;
- *failed*: left the envelope.

Usage: ``python benchmarks/quadplane_table4.py [--delays 0 4 8 12 16 20 24]
[--out docs/measurements/quadplane_table4.json]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from tqdm import tqdm

from tiltbench.artefacts import atomic_write_json, provenance
from tiltbench.control.plant import Plant
from tiltbench.eval import runs
from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.base import Vehicle
from tiltbench.vehicles.profile import get_profile

SEED_TABLE4 = {"sqp": "successful", "wls": "failed", "wls_identity": "partially successful",
               "wls_local_10": "successful", "wls_local_5": "partially successful",
               "piu": "partially successful"}
"""Seed 001 Table 4's flight-test outcome of each allocator (the registry's names)."""


def outcome(metrics: dict) -> str:
    """Table 4's words for a run's metrics."""
    if metrics["terminated"]:
        return "failed"
    return "successful" if metrics["success"] else "partially successful"


def fly(veh: Vehicle, allocator: str, delay: int) -> dict:
    """The manoeuvre with ``allocator`` on the model whose INDI measurement is ``delay`` late."""
    spec = runs.RunSpec("quadplane", allocator, "manoeuvre", 0, "full")
    log = runs.fly(spec, plant=Plant(veh, np.zeros(veh.n_x), imu_delay=delay))
    m = runs.log_metrics(spec, log, veh)
    t = m["tracking_mse"]
    return {"outcome": outcome(m), "failure": m["failure"],
            "position_rms_m": float(np.sqrt(np.mean([t[k] for k in ("x", "y", "z")]))),
            "attitude_rms_deg": float(np.sqrt(np.mean([t[k] for k in ("phi", "theta")]))),
            "tilt_variation_rad_s": m["tilt_variation"],
            "saturation_fraction": m["saturation_fraction"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--delays", type=int, nargs="+", default=[0, 4, 8, 12, 16, 20, 24])
    ap.add_argument("--out", default="docs/measurements/quadplane_table4.json")
    args = ap.parse_args()
    veh = make_vehicle("quadplane")
    allocators = list(get_profile(veh).flight.preset[2])
    t0 = time.perf_counter()
    rows = []
    for k in tqdm(args.delays, desc="imu delay"):
        for name in allocators:
            rows.append({"allocator": name, "imu_delay_periods": k, **fly(veh, name, k)})
    dt = veh.control_dt
    agree = {k: sum(r["outcome"] == SEED_TABLE4.get(r["allocator"]) for r in rows
                    if r["imu_delay_periods"] == k) for k in args.delays}
    doc = {**provenance("python benchmarks/quadplane_table4.py --delays "
                        + " ".join(map(str, args.delays)) + f" --out {args.out}"),
           "seconds": time.perf_counter() - t0, "control_dt_s": dt,
           "seed_table4": SEED_TABLE4, "agreement": {str(k): v for k, v in agree.items()},
           "runs": rows}
    atomic_write_json(args.out, doc)
    print(f"{'allocator':14s}" + "".join(f"{k * dt * 1e3:>7.0f}ms" for k in args.delays)
          + "   seed")
    for name in allocators:
        cells = [next(r for r in rows if r["allocator"] == name and r["imu_delay_periods"] == k)
                 for k in args.delays]
        print(f"{name:14s}" + "".join(f"{c['outcome'][:7]:>9s}" for c in cells)
              + f"   {SEED_TABLE4.get(name, '-')}")
    print(f"agreement with the seed (of {len(allocators)}): "
          + ", ".join(f"{k * dt * 1e3:.0f} ms {v}" for k, v in agree.items()))


if __name__ == "__main__":
    main()
