"""Where seed 002's transition-II energy saving goes under navigation noise, and what is left
with an estimator's output instead of raw noise.

    python benchmarks/tiltrotor_noise_energy.py [--seeds 3] [--jobs 2] [--out FILE.json]

Flies the tiltrotor's benchmark transition with ``gi`` and ``nullspace`` on the design model
with only measurement noise (no parameter, servo or delay change), one case at a time:

* ``white``: the profile's navigation noise (``PlantProfile.sensor_noise``) as the benchmark's
  drawn plants have it, white at the 200 Hz control rate; ``white_position_velocity``,
  ``white_attitude``, ``white_rates``: the same on one group of states;
* ``estimator``: the same standard deviations, but position, velocity and attitude errors
  correlated over ``--tau`` seconds (a navigation filter's output errs slowly;
  ``Plant.noise_correlation``), rates white (a gyro);
* ``estimator_mems_gyro``: as ``estimator`` with a gyro of ``--gyro`` deg/s (a MEMS gyro's
  0.005–0.01 deg/s/√Hz over the 100 Hz band is 0.05–0.1 deg/s) instead of the profile's
  1 deg/s; ``estimator_exact_rates``: as ``estimator`` with noiseless rates.

Per run: the transition-II allocation energy [J] (what ``docs/results.md``'s saving compares),
the fraction of transition-II periods the allocator reported ``saturated``, the fraction the
fan sat at its lower bound, the RMS of the moment demand and of the allocation residual.
Writes the numbers with the command, machine and date.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from typing import Any

import numpy as np

GROUPS = {"position_velocity": range(0, 6), "attitude": range(6, 9), "rates": range(9, 12)}


def case_plant(case: str, tau: float, gyro_deg_s: float) -> tuple[list[float], list[float]]:
    """``(sensor_noise, noise_correlation)`` of a case, ``(n_x,)`` each (empty: the model)."""
    from tiltbench.control.plant import profile_noise
    from tiltbench.vehicles import make_vehicle
    veh = make_vehicle("tiltrotor")
    full = profile_noise(veh)
    sigma, corr = np.zeros(veh.n_x), np.zeros(veh.n_x)
    if case == "model":
        return [], []
    if case == "white":
        sigma = full
    elif case.startswith("white_"):
        idx = list(GROUPS[case.removeprefix("white_")])
        sigma[idx] = full[idx]
    else:
        sigma = full.copy()
        corr[:9] = tau
        if case == "estimator_mems_gyro":
            sigma[9:12] = np.radians(gyro_deg_s)
        elif case == "estimator_exact_rates":
            sigma[9:12] = 0.0
    return sigma.tolist(), corr.tolist()


def fly(allocator: str, sigma: list[float], corr: list[float], seed: int) -> dict[str, Any]:
    """One transition; the transition-II figures of the module docstring."""
    from tiltbench.control.plant import Plant
    from tiltbench.eval import metrics
    from tiltbench.eval.runs import RunSpec
    from tiltbench.eval.runs import fly as fly_run
    from tiltbench.vehicles import get_profile, make_vehicle

    veh = make_vehicle("tiltrotor")
    fp = get_profile(veh).flight
    plant = Plant(veh, np.array(sigma), noise_correlation=np.array(corr), seed=seed) \
        if sigma else None
    log = fly_run(RunSpec("tiltrotor", allocator, "transition"), plant=plant)
    phase = np.array([fp.phase_of(x) == "transition_2" for x in log.x])
    fan = veh.actuator_names.index("T_b")
    return {
        "terminated": bool(log.terminated),
        "energy_j": metrics.energy(log, veh.allocation_power, fp.phase_of).get(
            "transition_2", 0.0),
        "saturated_fraction": float(np.mean(np.asarray(log.status)[phase] == "saturated")),
        "fan_at_lower_fraction": float(np.mean(np.isclose(log.u_command[phase, fan],
                                                          veh.lower[fan]))),
        "demand_rms": np.sqrt(np.mean(log.v_demand[phase] ** 2, axis=0)).tolist(),
        "residual_rms": np.sqrt(np.mean((log.v_allocated[phase] - log.v_demand[phase]) ** 2,
                                        axis=0)).tolist(),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--tau", type=float, default=1.0)
    ap.add_argument("--gyro", type=float, default=0.1)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    from tiltbench.executor import make_executor

    cases = ["model", "white", "white_position_velocity", "white_attitude", "white_rates",
             "estimator", "estimator_mems_gyro", "estimator_exact_rates"]
    tasks, labels = [], []
    for case in cases:
        sigma, corr = case_plant(case, args.tau, args.gyro)
        for seed in ([0] if case == "model" else range(1, args.seeds + 1)):
            for alloc in ("gi", "nullspace"):
                tasks.append((alloc, sigma, corr, seed))
                labels.append((case, seed, alloc))
    with make_executor("local", args.jobs) as ex:
        flown = ex.map(fly, tasks, desc="transitions", progress=True, unit="run")
    doc: dict[str, Any] = {
        "command": "python benchmarks/tiltrotor_noise_energy.py " + " ".join(
            argv if argv is not None else sys.argv[1:]),
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "cpus": os.cpu_count()},
        "tau_s": args.tau, "gyro_deg_s": args.gyro, "cases": {}}
    for case in cases:
        runs = {(s, a): r for (c, s, a), r in zip(labels, flown, strict=True) if c == case}
        seeds = sorted({s for s, _ in runs})
        savings = [100 * (1 - runs[s, "nullspace"]["energy_j"] / runs[s, "gi"]["energy_j"])
                   for s in seeds]
        doc["cases"][case] = {
            "saving_percent": savings, "saving_mean": float(np.mean(savings)),
            "saving_std": float(np.std(savings)),
            "runs": {f"{a}/{s}": r for (s, a), r in runs.items()}}
    print("| case | saving [%] | gi energy [J] | nullspace energy [J] | gi saturated | "
          "gi fan at 0 |")
    print("|---|---|---|---|---|---|")
    for case, d in doc["cases"].items():
        def mean(a: str, k: str, rs: dict = d["runs"]) -> float:
            return float(np.mean([r[k] for key, r in rs.items() if key.startswith(a + "/")]))

        print(f"| {case} | {d['saving_mean']:.1f} ± {d['saving_std']:.1f} | "
              f"{mean('gi', 'energy_j'):.0f} | {mean('nullspace', 'energy_j'):.0f} | "
              f"{100 * mean('gi', 'saturated_fraction'):.0f} % | "
              f"{100 * mean('gi', 'fan_at_lower_fraction'):.0f} % |")
    if args.out:
        from tiltbench.artefacts import atomic_write_json
        atomic_write_json(args.out, doc)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
