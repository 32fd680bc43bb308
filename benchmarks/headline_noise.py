"""The seeds' headline comparisons with sensor noise alone (the design model otherwise).

    python benchmarks/headline_noise.py [--seeds 3] [--jobs 2] \
        [--out docs/measurements/headline_noise.json]

Each vehicle's headline pair of allocators (the one ``docs/make_results.py`` reports: PVTOL
``mixer``/``svd`` on the yaw steps, quad-plane ``wls``/``sqp`` on the manoeuvre, tiltrotor
``gi``/``nullspace`` on the transition, quadrotor ``mixer``/``sqp`` on the attitude steps)
flown on the design model whose measurements carry the profile's sensor noise
(``PlantProfile.sensor_noise``, white) and nothing else — no parameter, delay, servo or
actuator change — for noise seeds ``1 … --seeds``. Between the design model and the
benchmark's drawn plants (``docs/measurements/plants/``), this says how much of a change is
the noise's. Writes every run's metrics with the command, machine and date.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from typing import Any

HEADLINES = {"pvtol": (("mixer", "svd"), "yaw_steps"),
             "quadplane": (("wls", "sqp"), "manoeuvre"),
             "tiltrotor": (("gi", "nullspace"), "transition"),
             "quadrotor": (("mixer", "sqp"), "attitude_steps")}
"""Vehicle → (the two allocators compared, the scenario)."""


def fly_noisy(vehicle: str, allocator: str, scenario_name: str, seed: int) -> dict[str, Any]:
    """One run on the model with the profile's sensor noise (seed ``seed``): its metrics."""
    from tiltbench.control.plant import Plant, profile_noise
    from tiltbench.eval.runs import RunSpec, fly, log_metrics
    from tiltbench.vehicles import make_vehicle

    veh = make_vehicle(vehicle)
    spec = RunSpec(vehicle, allocator, scenario_name, 0)
    log = fly(spec, plant=Plant(veh, profile_noise(veh), seed=seed))
    return log_metrics(spec, log, veh)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="docs/measurements/headline_noise.json")
    args = ap.parse_args(argv)
    from tiltbench.artefacts import atomic_write_json
    from tiltbench.eval.bench import without_timings
    from tiltbench.executor import make_executor

    tasks = [(v, a, sc, s) for v, (pair, sc) in HEADLINES.items() for a in pair
             for s in range(1, args.seeds + 1)]
    with make_executor("local", args.jobs) as ex:
        flown = ex.map(fly_noisy, tasks, desc="noisy runs", progress=True, unit="run")
    runs = [{"vehicle": v, "allocator": a, "scenario": sc, "noise_seed": s,
             "metrics": without_timings({"metrics": m})["metrics"]}
            for (v, a, sc, s), m in zip(tasks, flown, strict=True)]
    doc = {"command": "python benchmarks/headline_noise.py " + " ".join(
               argv if argv is not None else sys.argv[1:]),
           "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "machine": {"platform": platform.platform(), "python": platform.python_version(),
                       "cpus": os.cpu_count(), "jobs": args.jobs},
           "seeds": args.seeds, "runs": runs}
    atomic_write_json(args.out, doc, default=lambda o: o.tolist())  # numpy scalars, arrays
    print(f"{args.out}: {len(runs)} runs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
