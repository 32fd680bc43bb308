"""Single-actuator failure matrix: which allocators keep flying, and what they report.

For every vehicle, every actuator and every case of :data:`CASES` (failed, jammed at its
lower or upper position limit, 50 % effectiveness) the study asks two questions:

1. **Can the aircraft still hover and be controlled at all?** A multi-start feasibility
   check: the hover pseudo-control of the trim, and the same plus and minus
   :data:`MARGIN` of each channel's authority (a loop needs both signs of every channel
   to hold a reference), are solved with the actuator pinned (a failed motor at 0, a failed
   servo at its trim position, a jammed one at its limit) by ``sqp`` with a negligible
   actuator weight (so only the residual counts), every holdable actuator released, from the
   answer to the previous demand, the trim and ``starts`` random points. Feasible when every
   demand is met within
   :meth:`~tiltbench.allocators.base.Allocator.residual_tolerance` from some start. Loss of
   effectiveness changes how fast, not where, the actuator gets: it is feasible exactly when
   the nominal hover is.
2. **Does each allocator keep flying?** The vehicle's classical loop flies, with the fault from
   ``FAULT_TIME`` on, told to the allocator, each of :data:`PHASES`: a hover (every reference held
   at the value its main benchmark scenario starts from, :func:`~tiltbench.eval.runs.main_scenario`)
   and that scenario itself, the seed's manoeuvre (the PVTOL's pitch steps, the quad-plane's §4.4
   manoeuvre, the tiltrotor's transition, the quadrotor's altitude step). "Flies" = stays in the
   envelope and within the profile's tracking bounds (:func:`tiltbench.eval.metrics.success`). The
   statuses the allocator reported after the fault are counted. The feasibility check is the
   hover's: a manoeuvre asks for more, so an allocator that loses a feasible case there may have met
   a demand no allocator can.

An allocator that loses a feasible case is a finding; one that keeps an infeasible one
flying for the run's duration shows the check is static (the loop may hold on for seconds).
"""

from __future__ import annotations

from collections import Counter
from typing import Any

import numpy as np

from tiltbench.allocators import available_allocators, make_allocator
from tiltbench.eval import metrics
from tiltbench.eval.runs import RunSpec, build_allocator, fly, main_scenario, scenario
from tiltbench.executor import Executor, LocalExecutor, TaskStore
from tiltbench.vehicles import get_profile, make_vehicle
from tiltbench.vehicles.scenario import Scenario

CASES = ("failed", "stuck_lower", "stuck_upper", "loss50")
"""The fault cases per actuator."""

FAULT_TIME = 0.5
"""Fault onset in the hover and the manoeuvre [s]."""

PHASES = ("hover", "manoeuvre")
"""Flights of each fault case: the hover and the vehicle's main benchmark scenario."""

HOVER_SECONDS = {"full": 8.0, "tiny": 2.0}
"""Hover length per benchmark size [s]."""

MARGIN = 0.02
"""Demand offsets of the feasibility check, as a fraction of each channel's authority."""

STARTS = {"full": 30, "tiny": 8}
"""Random starts of the feasibility check per size (plus the trim)."""


def fault_spec(case: str, actuator: int) -> dict[str, Any] | None:
    """The :class:`~tiltbench.control.flight.Fault` dict of a case (None for ``"none"``)."""
    if case == "none":
        return None
    if case == "loss50":
        return {"actuator": actuator, "time": FAULT_TIME, "kind": "loss", "value": 0.5}
    return {"actuator": actuator, "time": FAULT_TIME, "kind": case}


def hover(vehicle: str, size: str) -> Scenario:
    """Every reference of the vehicle's main benchmark scenario held at its start value."""
    sc = scenario(vehicle, main_scenario(vehicle), size)
    n = len(sc.channels)
    return Scenario("hover", sc.channels, ((0.0,),) * n, tuple((v[0],) for v in sc.values),
                    HOVER_SECONDS[size])


def pinned_value(vehicle: Any, case: str, actuator: int) -> float | None:
    """Where the case pins the actuator (None: not pinned, ``loss50``)."""
    j = actuator
    if case in ("loss50", "none"):
        return None
    if case == "stuck_lower":
        return float(vehicle.lower[j])
    if case == "stuck_upper":
        return float(vehicle.upper[j])
    motor = vehicle.actuator_units[j] != "rad"  # as the flight's failed motor: it stops
    return 0.0 if motor else float(vehicle.trim()[1][j])


def hover_feasible(vehicle_name: str, case: str, actuator: int, starts: int,
                   seed: int = 0) -> dict[str, Any]:
    """The multi-start check of question 1 (module docstring).

    Returns:
        ``{"feasible", "worst_residual"`` (over the demands, the best start's worst channel
        over the tolerance), ``"unmet"`` (the first demand no start met: ``"hover"`` or
        ``"+phi"``-style), ``"starts"}``.
    """
    veh = make_vehicle(vehicle_name)
    x0, u_trim = veh.trim()
    v_hover = np.asarray(veh.pseudo_control(x0, u_trim), dtype=float)
    pin = pinned_value(veh, case, actuator)
    lo, hi = veh.lower.copy(), veh.upper.copy()
    if pin is not None:
        lo[actuator] = hi[actuator] = pin
    sqp = make_allocator("sqp", veh, hold=(), gamma_u=1e-9, max_iter=300)
    tol = sqp.residual_tolerance()
    demands = [("hover", v_hover)]
    for i, name in enumerate(veh.pseudo_control_names):
        for sign in (1.0, -1.0):
            d = v_hover.copy()
            d[i] += sign * MARGIN * sqp.authority[i]
            demands.append((f"{'+' if sign > 0 else '-'}{name}", d))
    rng = np.random.default_rng([seed, max(actuator, 0), (*CASES, "none").index(case)])
    randoms = [rng.uniform(veh.lower, veh.upper) for _ in range(starts)]
    worst, unmet, last = 0.0, None, u_trim
    for label, v in demands:
        best, best_u = np.inf, last
        for u0 in [last, u_trim, *randoms]:
            sqp.reset()
            res = sqp.allocate(v, u0=np.clip(u0, lo, hi), x=x0, lower=lo, upper=hi)
            r = float(np.max(np.abs(res.residual) / tol))
            if r < best:
                best, best_u = r, res.u
            if best <= 1.0:
                break
        worst, last = max(worst, best), best_u
        if best > 1.0:
            unmet = label
            break
    return {"feasible": unmet is None, "worst_residual": worst, "unmet": unmet,
            "starts": starts + 2}


def _one(args: tuple[str, str, str, int, str, str]) -> dict[str, Any]:
    """Fly one allocator through one fault case in one phase (a worker task)."""
    vehicle_name, allocator, case, actuator, size, phase = args
    veh = make_vehicle(vehicle_name)
    spec = RunSpec(vehicle_name, allocator, main_scenario(vehicle_name), 0, size)
    out: dict[str, Any] = {"allocator": allocator, "error": None}
    try:
        log = fly(spec, build_allocator(allocator, veh), fault=fault_spec(case, actuator),
                  scenario_override=hover(vehicle_name, size) if phase == "hover" else None)
        # a hover is held, not compressed: its bounds are the full size's
        bounds = get_profile(veh).flight.bounds("full" if phase == "hover" else size)
        out["flies"] = bool(metrics.success(log, bounds))
        out["terminated"] = bool(log.terminated)
        after = log.t >= FAULT_TIME
        out["statuses"] = dict(Counter(str(s) for s in np.asarray(log.status)[after]))
    except Exception as exc:  # noqa: BLE001 - a failed run is a result, reported as such
        out.update(flies=False, terminated=True, statuses={},
                   error=f"{type(exc).__name__}: {exc}")
    return out


def matrix_allocators(vehicle: str) -> list[str]:
    """The classical allocators of a vehicle (the learned ones need their own models)."""
    learned = set(get_profile(vehicle).allocation.learned)
    return [a for a in available_allocators(vehicle) if a not in learned]


def failure_matrix(vehicles: list[str], size: str = "full", jobs: int | Executor = 1,
                   progress: bool = True, allocators: list[str] | None = None,
                   store: TaskStore | None = None) -> dict[str, Any]:
    """The whole study for ``vehicles`` (see the module docstring).

    Args:
        vehicles: Vehicle names.
        size: ``"full"`` or ``"tiny"``.
        jobs: Local worker processes, or the executor to run the tasks on.
        progress: Progress bars.
        allocators: Narrow the matrix to these allocators.
        store: Keep finished tasks here (an interrupted study resumes).

    Returns:
        ``{vehicle: {"allocators": [...], "manoeuvre": scenario name, "rows": [{"actuator",
        "name", "case", "feasible", "worst_residual", "unmet", "runs": {allocator: {...}},
        "manoeuvre_runs": {allocator: {...}}}], "summary", "summary_manoeuvre"}}`` (``runs``:
        the hover); the first row of each vehicle is the flight without a fault (case
        ``"none"``), which the summaries leave out.
    """
    out: dict[str, Any] = {}
    tasks, rows = [], []
    for v in vehicles:
        veh = make_vehicle(v)
        allocs = [a for a in (allocators or matrix_allocators(v))
                  if a in available_allocators(v)]
        manoeuvre = main_scenario(v)
        out[v] = {"allocators": allocs, "rows": [], "hover_s": HOVER_SECONDS[size],
                  "fault_time_s": FAULT_TIME, "manoeuvre": manoeuvre,
                  "manoeuvre_s": scenario(v, manoeuvre, size).duration}
        cases = [(-1, "(no fault)", "none")] + [(j, name, case) for j, name in
                                                enumerate(veh.actuator_names) for case in CASES]
        for j, name, case in cases:
            row = {"actuator": j, "name": name, "case": case, "runs": {},
                   "manoeuvre_runs": {}}
            out[v]["rows"].append(row)
            rows.append((v, row))
            tasks += [(v, a, case, j, size, phase) for phase in PHASES for a in allocs]
    ex = jobs if isinstance(jobs, Executor) else LocalExecutor(jobs)
    try:
        checks = ex.map(hover_feasible, [(v, row["case"], row["actuator"], STARTS[size])
                                         for v, row in rows],
                        desc="failure matrix: feasibility", progress=progress, store=store)
        for (_, row), check in zip(rows, checks, strict=True):
            row.update(check)
        index = {(v, r["actuator"], r["case"]): r for v, r in rows}
        results = ex.map(_one, [(t,) for t in tasks], desc="failure matrix: flights",
                         progress=progress, store=store)
        for task, res in zip(tasks, results, strict=True):
            key = "runs" if task[5] == "hover" else "manoeuvre_runs"
            index[task[0], task[3], task[2]][key][task[1]] = res
    finally:
        if ex is not jobs:
            ex.close()
    for v in out:
        rs = [r for r in out[v]["rows"] if r["case"] != "none"]
        for name, key in (("summary", "runs"), ("summary_manoeuvre", "manoeuvre_runs")):
            out[v][name] = {
                a: {"feasible_kept": sum(r["feasible"] and r[key][a]["flies"] for r in rs),
                    "feasible": sum(r["feasible"] for r in rs),
                    "infeasible_kept": sum(not r["feasible"] and r[key][a]["flies"]
                                           for r in rs)}
                for a in out[v]["allocators"]}
    return out
