"""A realistic seed 000 bench: friction and imbalances calibrated to Table 5's mixer row.

The seed's Table 5 was measured on hardware with its experiment gains (Table 4), which are
unstable on the frictionless model. This script builds a plant (``tiltbench/control/plant.py``)
with the three effects the seed names or implies — viscous friction on both axes (§3.2, §4),
an arm imbalance (the pivot not exactly at the rotors' midpoint) and a torque-ratio imbalance
between the two rotors (propellers are not identical) — plus IMU noise of 0.2° and 1°/s one
sample late, and calibrates them one after another, each by bisection on a log scale:

1. friction ``f`` (both axes) so that the mixer's pitch tracking MSE in the pitch-varying
   experiment comes closest to Table 5's 37.45 deg² (golden section: the tracking error has
   a minimum in the friction, near 39 deg² without noise, so the target may not be met);
2. arm imbalance ``δ`` (``l = 0.205 ± δ/2``) so that the mixer's pitch cross-coupling in the
   yaw-varying experiment is Table 5's 2.39 deg²;
3. torque-ratio imbalance ``κ`` (``k = 0.0103 (1 ± κ)``) so that the mixer's yaw
   cross-coupling in the pitch-varying experiment is Table 5's 4.12 deg².

(Each effect moves mostly its own target: measured while writing this, 1 mm of imbalance
moves the yaw-varying pitch coupling from 0.07 to 2.9 deg² and the pitch-varying yaw coupling
not at all.) Then it flies ``mixer``, ``svd`` and ``sqp`` on the calibrated bench with the
Table 4 gains: ``svd``'s change against ``mixer`` is a *prediction*, set beside the seed's
−20.5 % and −70.5 %. The scenarios are the benchmark's ``pitch_steps`` and ``yaw_steps``
(seed 000 §3.1's step sequences).

Usage: ``python benchmarks/calibrate_pvtol_bench.py [--out docs/measurements/pvtol_bench.json]``
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from tiltbench.control.closed_loop import run_closed_loop
from tiltbench.control.plant import Plant
from tiltbench.control.registry import make_controller
from tiltbench.eval import metrics
from tiltbench.eval.runs import build_allocator, scenario
from tiltbench.vehicles import get_profile, make_vehicle

TABLE5 = {"pitch_steps": {"tracking": ("theta", 37.4525, 38.2600),
                          "cross": ("psi", 4.1196, 3.2768)},
          "yaw_steps": {"tracking": ("psi", 118.6156, 120.5088),
                        "cross": ("theta", 2.3904, 0.7042)}}
"""Seed 000 Table 5: experiment → (channel, mixer MSE, svd MSE) [deg²]."""

DEG = math.pi / 180.0


def bench_plant(f: float, delta: float, kappa: float) -> Plant:
    """The bench: friction ``f`` [N m s/rad], arm imbalance ``δ`` [m], torque imbalance ``κ``."""
    veh = make_vehicle("pvtol")
    p = veh.params
    phys = veh.replace(friction_pitch=f, friction_yaw=f,
                       arm=(p.arm[0] + delta / 2, p.arm[1] - delta / 2),
                       torque_ratio=(p.torque_ratio[0] * (1 + kappa),
                                     p.torque_ratio[1] * (1 - kappa)))
    noise = np.array([0.2 * DEG, 0.2 * DEG, 1.0 * DEG, 1.0 * DEG])
    return Plant(phys, noise, 1, seed=0)


def fly(allocator: str, plant: Plant, experiment: str) -> dict:
    """One full experiment with the Table 4 gains; tracking and cross-coupling MSE [deg²]."""
    veh = make_vehicle("pvtol")
    log = run_closed_loop(veh, make_controller("pvtol_pid", veh, gains="experiment"),
                          build_allocator(allocator, veh), scenario("pvtol", experiment),
                          envelope=get_profile(veh).flight.inside, plant=plant)
    t = TABLE5[experiment]
    return {"tracking": metrics.tracking_mse(log)[t["tracking"][0]],
            "cross": metrics.cross_coupling_mse(log)[t["cross"][0]],
            "terminated": bool(log.terminated)}


def bisect(measure, target: float, lo: float, hi: float, steps: int = 12) -> float:
    """``x`` in ``[lo, hi]`` (log scale) with ``measure(x) ≈ target``, ``measure`` monotone."""
    f_lo, f_hi = measure(lo) - target, measure(hi) - target
    if f_lo * f_hi > 0:
        raise RuntimeError(f"target {target} not bracketed by [{lo}, {hi}]: "
                           f"{f_lo + target:.3g}, {f_hi + target:.3g}")
    for _ in range(steps):
        mid = math.sqrt(lo * hi)
        f_mid = measure(mid) - target
        if f_mid * f_lo > 0:
            lo, f_lo = mid, f_mid
        else:
            hi = mid
    return math.sqrt(lo * hi)


def golden(measure, target: float, lo: float, hi: float, steps: int = 14) -> float:
    """``x`` in ``[lo, hi]`` (log scale) minimising ``|log(measure(x) / target)|``."""
    a, b = math.log(lo), math.log(hi)
    r = (math.sqrt(5) - 1) / 2

    def cost(z: float) -> float:
        return abs(math.log(measure(math.exp(z)) / target))

    c, d = b - r * (b - a), a + r * (b - a)
    fc, fd = cost(c), cost(d)
    for _ in range(steps):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - r * (b - a)
            fc = cost(c)
        else:
            a, c, fc = c, d, fd
            d = a + r * (b - a)
            fd = cost(d)
    return math.exp((a + b) / 2)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/measurements/pvtol_bench.json")
    args = ap.parse_args()
    t0 = time.perf_counter()
    f = golden(lambda v: fly("mixer", bench_plant(v, 0.0, 0.0), "pitch_steps")["tracking"],
               TABLE5["pitch_steps"]["tracking"][1], 0.008, 0.08)
    print(f"friction {f:.4g} N m s/rad")
    delta = bisect(lambda v: fly("mixer", bench_plant(f, v, 0.0), "yaw_steps")["cross"],
                   TABLE5["yaw_steps"]["cross"][1], 1e-5, 3e-3)
    print(f"arm imbalance {delta * 1e3:.3g} mm")
    kappa = bisect(lambda v: fly("mixer", bench_plant(f, delta, v), "pitch_steps")["cross"],
                   TABLE5["pitch_steps"]["cross"][1], 1e-3, 0.3)
    print(f"torque-ratio imbalance ±{kappa * 100:.3g} %")
    plant = bench_plant(f, delta, kappa)
    flights = {a: {e: fly(a, plant, e) for e in TABLE5} for a in ("mixer", "svd", "sqp")}
    rows = []
    for e, t in TABLE5.items():
        for kind in ("tracking", "cross"):
            ch, seed_mixer, seed_svd = t[kind]
            m, s = flights["mixer"][e][kind], flights["svd"][e][kind]
            rows.append({"experiment": e, "axis": ch, "kind": kind,
                         "seed_mixer": seed_mixer, "seed_svd": seed_svd,
                         "seed_change_pct": 100 * (seed_svd / seed_mixer - 1),
                         "mixer": m, "svd": s, "sqp": flights["sqp"][e][kind],
                         "change_pct": 100 * (s / m - 1)})
            print(f"{e:11s} {ch:5s} {kind:8s} seed {seed_mixer:8.3f} → {seed_svd:8.3f} "
                  f"({rows[-1]['seed_change_pct']:+.1f} %) | here {m:8.3f} → {s:8.3f} "
                  f"({rows[-1]['change_pct']:+.1f} %), sqp {rows[-1]['sqp']:.3f}")
    out = {"command": "python benchmarks/calibrate_pvtol_bench.py",
           "gains": "seed 000 Table 4 (experiment)",
           "calibrated": {"friction_n_m_s_per_rad": f, "arm_imbalance_m": delta,
                          "torque_ratio_imbalance": kappa,
                          "sensor_noise_deg": [0.2, 0.2], "sensor_noise_deg_s": [1.0, 1.0],
                          "sensor_delay_periods": 1},
           "plant": plant.describe(), "rows": rows,
           "terminated": any(v["terminated"] for fl in flights.values() for v in fl.values()),
           "wall_s": time.perf_counter() - t0}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {args.out} ({out['wall_s']:.0f} s)")


if __name__ == "__main__":
    main()
