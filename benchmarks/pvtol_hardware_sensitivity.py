"""Seed 000 Table 5 on hardware: which unmodelled effect of a real bench moves `svd`'s advantage?

The seed's hardware measured `svd` against the mixer at −20.5 % of the pitch-varying
experiment's yaw cross-coupling and −70.5 % of the yaw-varying experiment's pitch
cross-coupling (Table 5); on the design model the same comparison gives −98.9 / −68.5 %, on
the calibrated bench of ``benchmarks/calibrate_pvtol_bench.py`` +3.7 / +0.2 %. This script
flies both experiments with the seed's experiment gains (Table 4) on the design model with
the bench's calibrated viscous friction (without it those gains do not hold the bench) plus
**one** effect at a time, at three to six sizes each:

* tilt-servo backlash (dead band) and trim offset [deg] (``Plant.backlash``/``servo_offset``);
* a torque-ratio spread between the two rotors (``torque_ratio`` ``k (1 ± κ)``, the propellers
  not identical) and an arm misalignment (``arm`` ``l ± δ/2``: the pivot off the rotors'
  midpoint) — the rotor-to-rotor spread the PVTOL's parameters express; its actuators are
  thrusts, so a thrust-coefficient spread is the same as a thrust offset the PIDs integrate
  away and is not flown;
* more tilt-axis friction (``friction_pitch``/``friction_yaw`` × 2, × 4, × 8);
* IMU noise (0.2°, 1 °/s, × ½, 1, 2) and a measurement delay (1, 2, 4 periods of 5 ms).

Structural flex is not modelled. Each row gives both experiments' cross-coupling MSE for
``mixer`` and ``svd`` and the change [%], beside the seed's.

Usage: ``python benchmarks/pvtol_hardware_sensitivity.py [--jobs 2]
[--out docs/measurements/pvtol_hardware_sensitivity.json]``
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Any

import numpy as np

DEG = math.pi / 180.0
FRICTION = 0.016933034280545076
"""Viscous friction of the calibrated bench [N m s/rad] (``docs/measurements/pvtol_bench.json``)."""

SEED_CHANGE = {"pitch_steps": -20.458, "yaw_steps": -70.540}
"""Seed 000 Table 5, `svd` against the mixer [%]: the held axis's cross-coupling."""

CROSS = {"pitch_steps": "psi", "yaw_steps": "theta"}
"""The held axis of each experiment."""

EFFECTS: dict[str, tuple[str, tuple[float, ...]]] = {
    "backlash": ("tilt-servo dead band [deg]", (0.05, 0.075, 0.1, 0.125, 0.25, 0.5)),
    "servo_offset": ("tilt-servo trim offset, opposite on the two servos [deg]",
                     (0.025, 0.05, 0.1, 0.2)),
    "torque_spread": ("torque-ratio spread κ between the rotors [%]", (1.0, 2.0, 5.0, 10.0)),
    "arm_misalignment": ("pivot off the rotors' midpoint δ [mm]", (0.5, 1.0, 2.0)),
    "friction": ("tilt-axis friction, times the bench's", (2.0, 4.0, 8.0)),
    "noise": ("IMU noise, times 0.2° and 1 °/s", (0.5, 1.0, 2.0)),
    "delay": ("measurement delay [5 ms periods]", (1.0, 2.0, 4.0)),
}
"""Each effect: what its size means, and the sizes flown."""


def plant_with(effect: str | None, size: float) -> Any:
    """The bench's plant (model + calibrated friction) with one effect of that size."""
    from tiltbench.control.plant import Plant
    from tiltbench.vehicles import make_vehicle

    veh = make_vehicle("pvtol")
    p = veh.params
    over: dict[str, Any] = {"friction_pitch": FRICTION, "friction_yaw": FRICTION}
    noise = np.zeros(4)
    delay, offset, backlash = 0, np.zeros(4), np.zeros(4)
    if effect == "backlash":
        backlash[[1, 3]] = size * DEG
    elif effect == "servo_offset":
        offset[[1, 3]] = (size * DEG, -size * DEG)
    elif effect == "torque_spread":
        k = size / 100.0
        over["torque_ratio"] = (p.torque_ratio[0] * (1 + k), p.torque_ratio[1] * (1 - k))
    elif effect == "arm_misalignment":
        d = size * 1e-3
        over["arm"] = (p.arm[0] + d / 2, p.arm[1] - d / 2)
    elif effect == "friction":
        over.update(friction_pitch=FRICTION * size, friction_yaw=FRICTION * size)
    elif effect == "noise":
        noise = size * np.array([0.2 * DEG, 0.2 * DEG, 1.0 * DEG, 1.0 * DEG])
    elif effect == "delay":
        delay = int(size)
    return Plant(veh.replace(**over), noise, delay, servo_offset=offset, backlash=backlash,
                 seed=0)


def fly(effect: str | None, size: float, allocator: str, experiment: str) -> dict[str, Any]:
    """One experiment with the Table 4 gains on that plant: held-axis MSE [deg²]."""
    from tiltbench.control.closed_loop import run_closed_loop
    from tiltbench.control.registry import make_controller
    from tiltbench.eval import metrics
    from tiltbench.eval.runs import build_allocator, scenario
    from tiltbench.vehicles import get_profile, make_vehicle

    veh = make_vehicle("pvtol")
    log = run_closed_loop(veh, make_controller("pvtol_pid", veh, gains="experiment"),
                          build_allocator(allocator, veh), scenario("pvtol", experiment),
                          envelope=get_profile(veh).flight.inside,
                          plant=plant_with(effect, size))
    return {"effect": effect, "size": size, "allocator": allocator, "experiment": experiment,
            "cross": float(metrics.cross_coupling_mse(log)[CROSS[experiment]]),
            "terminated": bool(log.terminated)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="docs/measurements/pvtol_hardware_sensitivity.json")
    args = ap.parse_args(argv)
    from tiltbench.artefacts import atomic_write_json, provenance
    from tiltbench.executor import make_executor

    t0 = time.perf_counter()
    configs = [(None, 0.0)] + [(e, s) for e, (_, sizes) in EFFECTS.items() for s in sizes]
    tasks = [(e, s, a, x) for e, s in configs for a in ("mixer", "svd") for x in SEED_CHANGE]
    with make_executor("local", args.jobs) as ex:
        flights = ex.map(fly, tasks, desc="pvtol bench effects", progress=True, unit="flight")
    by = {(f["effect"], f["size"], f["allocator"], f["experiment"]): f for f in flights}
    rows = []
    for e, s in configs:
        row: dict[str, Any] = {"effect": e or "none (friction only)", "size": s,
                               "meaning": EFFECTS[e][0] if e else ""}
        for x in SEED_CHANGE:
            m, v = by[e, s, "mixer", x], by[e, s, "svd", x]
            row[x] = {"mixer": m["cross"], "svd": v["cross"],
                      "change_pct": 100.0 * (v["cross"] / m["cross"] - 1.0),
                      "terminated": m["terminated"] or v["terminated"]}
        rows.append(row)
        pv, yv = row["pitch_steps"]["change_pct"], row["yaw_steps"]["change_pct"]
        print(f"{row['effect']:18s} {s:6.3g}  pitch-varying yaw {pv:+7.1f} %  "
              f"yaw-varying pitch {yv:+7.1f} %")
    doc = {**provenance("python benchmarks/pvtol_hardware_sensitivity.py "
                        + " ".join(argv if argv is not None else sys.argv[1:])),
           "gains": "seed 000 Table 4 (experiment)", "friction_n_m_s_per_rad": FRICTION,
           "seed_change_pct": SEED_CHANGE, "rows": rows, "wall_s": time.perf_counter() - t0}
    atomic_write_json(args.out, doc)
    print(f"wrote {args.out} ({doc['wall_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
