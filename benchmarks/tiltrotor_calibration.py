"""How seed 002's headline depends on the tiltrotor's calibrated parameters (±20 % each).

    python benchmarks/tiltrotor_calibration.py [--jobs 2] \
        [--out docs/measurements/tiltrotor_calibration.json]

The tiltrotor's defaults that are calibrated rather than printed (``TiltrotorParams``'
docstring says from which seed number each follows): the mass, the pitch and yaw inertias,
the fan arm ``l``, the elevator's ``C_m_de`` and the throttle limit ``sigma_max``. Each is set
to 0.8 and 1.2 times its default, one at a time, on the design model (loop and allocators built
on the changed model, no noise), and the transition is flown with ``gi`` and ``nullspace``;
the headline is ``nullspace``'s transition-II allocation energy against ``gi``'s.
``docs/make_parameters.py`` puts the table into ``docs/parameters.md``.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from typing import Any

CALIBRATED = ("mass", "J_y", "J_z", "l", "C_m_de", "sigma_max")
"""The tiltrotor parameters calibrated to seed 002's printed figures."""

FACTORS = (0.8, 1.2)


def fly(parameter: str | None, factor: float, allocator: str) -> dict[str, Any]:
    """One transition on the model with ``parameter`` scaled by ``factor`` (None: default)."""
    from tiltbench.control.closed_loop import run_closed_loop
    from tiltbench.control.registry import classical_controller, classical_outer_loop
    from tiltbench.eval import metrics
    from tiltbench.eval.runs import build_allocator, scenario
    from tiltbench.vehicles import get_profile, make_vehicle

    base = make_vehicle("tiltrotor")
    overrides = {} if parameter is None else {
        parameter: factor * getattr(base.params, parameter)}
    veh = make_vehicle("tiltrotor", **overrides)
    fp = get_profile(veh).flight
    try:
        log = run_closed_loop(veh, classical_controller(veh), build_allocator(allocator, veh),
                              scenario("tiltrotor", "transition"), envelope=fp.inside,
                              incremental=fp.incremental,
                              outer_loop=classical_outer_loop(veh))
    except Exception as exc:  # noqa: BLE001 - a model that cannot fly is a result
        return {"error": f"{type(exc).__name__}: {exc}"}
    energy = metrics.energy(log, veh.allocation_power, fp.phase_of)
    return {"error": None, "terminated": bool(log.terminated),
            "energy_j": energy.get("transition_2"), "value": overrides.get(parameter)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", default="docs/measurements/tiltrotor_calibration.json")
    args = ap.parse_args(argv)
    from tiltbench.artefacts import atomic_write_json
    from tiltbench.executor import make_executor

    cases = [(None, 1.0)] + [(p, f) for p in CALIBRATED for f in FACTORS]
    tasks = [(p, f, a) for p, f in cases for a in ("gi", "nullspace")]
    with make_executor("local", args.jobs) as ex:
        flown = ex.map(fly, tasks, desc="transitions", progress=True, unit="run")
    by = {(p, f, a): r for (p, f, a), r in zip(tasks, flown, strict=True)}
    rows = []
    for p, f in cases:
        gi, ns = by[p, f, "gi"], by[p, f, "nullspace"]
        ok = all(r["error"] is None and not r["terminated"] and r["energy_j"]
                 for r in (gi, ns))
        rows.append({"parameter": p, "factor": f, "gi": gi, "nullspace": ns,
                     "saving_percent": 100 * (1 - ns["energy_j"] / gi["energy_j"]) if ok
                     else None})
    doc = {"command": "python benchmarks/tiltrotor_calibration.py " + " ".join(
               argv if argv is not None else sys.argv[1:]),
           "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
           "machine": {"platform": platform.platform(), "python": platform.python_version(),
                       "cpus": os.cpu_count(), "jobs": args.jobs},
           "rows": rows}
    atomic_write_json(args.out, doc)
    for r in rows:
        print(r["parameter"], r["factor"], r["saving_percent"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
