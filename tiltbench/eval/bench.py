"""The benchmark runner behind ``tiltbench bench``: presets × runs → results.json, report, plots.

A preset lists runs (vehicle × allocator × scenario × seed, :class:`~tiltbench.eval.runs.
RunSpec`) and studies (the open-loop coupling matrices, the seed 001 §5 local-minimum study).
Runs go to local worker processes (``jobs``) with a progress bar; a run that fails is reported
as failed, never dropped. :func:`run_bench` writes ``results.json``, ``report.md`` and the PNG
plots (:mod:`tiltbench.eval.report`) to the output folder.
"""

from __future__ import annotations

import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from tiltbench import __version__
from tiltbench.allocators.neural import shipped_model_path
from tiltbench.artefacts import atomic_write_json
from tiltbench.eval.coupling import coupling_matrix
from tiltbench.eval.failures import failure_matrix
from tiltbench.eval.local_minima import LOCAL_MINIMA_VEHICLE, local_minimum_study
from tiltbench.eval.report import write_report
from tiltbench.eval.runs import (
    SIZES,
    RunSpec,
    build_allocator,
    execute_run,
    policy_vehicle,
    scenario,
    scenario_names,
)
from tiltbench.vehicles import available_vehicles, get_profile, make_vehicle
from tiltbench.vehicles.profile import registered_profiles


@dataclass(frozen=True)
class Preset:
    """A named benchmark.

    Attributes:
        name: Preset name.
        description: One line for ``--help`` and the report.
        allocators: Allocator labels per vehicle.
        scenarios: Scenario names per vehicle.
        coupling: Measure the open-loop coupling matrices of the preset's allocators.
        local_minima: Run the local-minimum study (seed 001 §5).
        failures: Run the single-actuator failure matrix (:mod:`tiltbench.eval.failures`);
            ``--allocators`` then narrows the matrix and no benchmark runs are flown.
    """

    name: str
    description: str
    allocators: dict[str, tuple[str, ...]] = field(default_factory=dict)
    scenarios: dict[str, tuple[str, ...]] = field(default_factory=dict)
    coupling: bool = True
    local_minima: bool = False
    failures: bool = False


def _profile_presets() -> dict[str, Preset]:
    """One preset per vehicle profile that declares one (its paper's runs), then the studies."""
    out: dict[str, Preset] = {}
    for vname, prof in registered_profiles().items():
        if prof.flight.preset is None:
            continue
        name, desc, allocs, scens = prof.flight.preset
        out[name] = Preset(name, desc, {vname: tuple(allocs)}, {vname: tuple(scens)})
    out["monte-carlo"] = Preset(
        "monte-carlo", "seed 001 §5: does SQP started at u0 find the best local minimum "
        "(reduced size)", coupling=False, local_minima=True)
    out["failures"] = Preset(
        "failures", "each actuator failed, jammed at each limit and at 50 % effectiveness, in "
        "hover: which allocators keep flying, against a multi-start feasibility check",
        coupling=False, failures=True)
    out["all"] = Preset(
        "all", "every preset above (the default)",
        {k: v for p in out.values() for k, v in p.allocators.items()},
        {k: v for p in out.values() for k, v in p.scenarios.items()}, local_minima=True)
    return out


PRESETS: dict[str, Preset] = _profile_presets()
"""The presets: each vehicle profile's paper preset, ``monte-carlo`` and ``all``."""

LOCAL_MINIMA_SIZE = {"full": (100, 20), "tiny": (4, 3)}
"""(tests, random starts) of the local-minimum study per size (the seed: 7000 × 300)."""


def _with_neural(preset: Preset) -> Preset:
    """Add the learned allocators of each vehicle's profile when its shipped model exists.

    ``neural`` everywhere (compared with ``sqp``, its teacher), ``neural_refined`` where the
    profile lists it (the quad-plane).
    """
    allocs = dict(preset.allocators)
    for v, names in allocs.items():
        if shipped_model_path(v).exists():
            allocs[v] = (*names, *get_profile(v).allocation.learned)
    return Preset(preset.name, preset.description, allocs, preset.scenarios, preset.coupling,
                  preset.local_minima, preset.failures)


def plan_runs(preset: str = "all", vehicles: list[str] | None = None,
              allocators: list[str] | None = None, scenarios: list[str] | None = None,
              seeds: int = 1, size: str = "full") -> tuple[Preset, list[RunSpec]]:
    """The runs of a preset, narrowed or overridden by the command line.

    Args:
        preset: Preset name (:data:`PRESETS`).
        vehicles: Keep only these vehicles.
        allocators: Use these allocator labels on every vehicle instead of the preset's.
        scenarios: Use these scenario names (those of each vehicle) instead of the preset's.
        seeds: Number of seeds, ``0 … seeds−1`` (seed 0 nominal, others randomised actuators).
        size: ``"full"`` or ``"tiny"``.

    Raises:
        ValueError: naming the argument for an unknown preset, vehicle, allocator or scenario.
    """
    if preset not in PRESETS:
        raise ValueError(f"preset: unknown {preset!r}; choose from {sorted(PRESETS)}")
    if size not in SIZES:
        raise ValueError(f"size: expected one of {SIZES}, got {size!r}")
    if seeds < 1:
        raise ValueError("seeds: need at least 1")
    p = _with_neural(PRESETS[preset])
    if p.failures:
        return p, []
    veh_names = list(p.allocators)
    if vehicles:
        unknown = [v for v in vehicles if v not in available_vehicles()]
        if unknown:
            raise ValueError(f"vehicles: unknown {unknown}; choose from {available_vehicles()}")
        veh_names = [v for v in vehicles if v in p.allocators or allocators]
    runs = []
    for v in veh_names:
        allocs = tuple(allocators) if allocators else p.allocators.get(v, ())
        scens = p.scenarios.get(v, tuple(scenario_names(v)))
        if scenarios:
            known = {s for w in available_vehicles() for s in scenario_names(w)}
            unknown = [s for s in scenarios if s not in known]
            if unknown:
                raise ValueError(f"scenarios: unknown {unknown}")
            scens = tuple(s for s in scenarios if s in scenario_names(v))
        vehicle = make_vehicle(v)
        for a in allocs:
            try:
                build_allocator(a, vehicle)
            except (KeyError, TypeError, ValueError) as exc:
                raise ValueError(f"allocators: {a!r} does not run on the {v}: {exc}") from exc
            for s in scens:
                for seed in range(seeds):
                    runs.append(RunSpec(v, a, s, seed, size))
    return p, runs


def plan_policy_runs(policies: list[str], preset: Preset, scenarios: list[str] | None,
                     seeds: int, size: str) -> list[tuple[RunSpec, str]]:
    """Runs of trained policies: each on its vehicle's scenarios in the preset.

    Raises:
        ValueError: for a folder that holds no trained policy.
    """
    out = []
    for folder in policies:
        try:
            v = policy_vehicle(folder)
        except (OSError, KeyError, ValueError) as exc:
            raise ValueError(f"policy: {folder} is not a `tiltbench train` folder ({exc})") \
                from exc
        scens = preset.scenarios.get(v, tuple(scenario_names(v)))
        if scenarios:
            scens = tuple(s for s in scenarios if s in scenario_names(v))
        label = "policy:" + Path(folder).name
        env_channels = get_profile(v).env.channels
        for s in scens:
            if scenario(v, s).channels != env_channels:
                continue  # e.g. the tiltrotor transition: a classical-loop scenario, whose
                # references the environment does not observe
            for seed in range(seeds):
                out.append((RunSpec(v, label, s, seed, size), folder))
    return out


def _run_all(runs: list[RunSpec], jobs: int, progress: bool,
             policy_runs: list[tuple[RunSpec, str]] | None = None) -> list[dict[str, Any]]:
    """Execute runs (in ``jobs`` processes when > 1), then policy runs, in the order given."""
    policy_runs = policy_runs or []
    results: list[dict[str, Any] | None] = [None] * len(runs)
    bar = None
    if progress:
        bar = tqdm(total=len(runs) + len(policy_runs), desc="benchmark runs", unit="run")
    if jobs > 1 and len(runs) > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = {pool.submit(execute_run, r): i for i, r in enumerate(runs)}
            for fut in as_completed(futures):
                results[futures[fut]] = fut.result()
                if bar is not None:
                    bar.update()
    else:
        for i, r in enumerate(runs):
            results[i] = execute_run(r)
            if bar is not None:
                bar.update()
    for spec, folder in policy_runs:
        results.append(execute_run(spec, policy=folder))
        if bar is not None:
            bar.update()
    if bar is not None:
        bar.close()
    return [r for r in results if r is not None]


def _coupling_study(preset: Preset, runs: list[RunSpec]) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for v in dict.fromkeys(r.vehicle for r in runs):
        vehicle = make_vehicle(v)
        out[v] = {}
        for a in dict.fromkeys(r.allocator for r in runs if r.vehicle == v):
            mats = coupling_matrix(vehicle, build_allocator(a, vehicle))
            out[v][a] = {k: m.tolist() for k, m in mats.items()}
        out[v]["axes"] = list(vehicle.pseudo_control_names)
    return out


def _local_minima(size: str, progress: bool) -> dict[str, Any]:
    n_tests, n_starts = LOCAL_MINIMA_SIZE[size]
    t0 = time.perf_counter()
    study = local_minimum_study(n_tests, n_starts, seed=0, progress=progress,
                                vehicle=make_vehicle(LOCAL_MINIMA_VEHICLE))
    ratio = study.cost_u0 / np.maximum(study.cost_best, 1e-300)
    return {"n_tests": n_tests, "n_starts": n_starts,
            "fraction_within_10pct": study.fraction_within(0.10),
            "seed_fraction_within_10pct": 0.986, "worst_ratio": float(ratio.max()),
            "cost_ratio": ratio.tolist(),
            "displacement_u0": study.displacement_u0.tolist(),
            "displacement_arbitrary": study.displacement_arbitrary.tolist(),
            "wall_s": time.perf_counter() - t0}


def run_bench(preset: str = "all", *, vehicles: list[str] | None = None,
              allocators: list[str] | None = None, scenarios: list[str] | None = None,
              seeds: int = 1, size: str = "full", out: str | os.PathLike | None = None,
              jobs: int = 1, progress: bool = True, plots: bool = True,
              command: str = "", policies: list[str] | None = None) -> dict[str, Any]:
    """Run a preset and write its results.

    Args:
        preset: Preset name.
        vehicles: Keep only these vehicles.
        allocators: Allocator labels instead of the preset's.
        scenarios: Scenario names instead of the preset's.
        seeds: Number of seeds.
        size: ``"full"`` or ``"tiny"`` (all as :func:`plan_runs`).
        out: Output folder for ``results.json``, ``report.md`` and the plots (None: nothing
            written).
        jobs: Worker processes for the runs.
        progress: Show progress bars.
        plots: Draw the PNG plots (``out`` needed).
        command: The command line, recorded in the report.
        policies: Trained policy folders (``tiltbench train`` output) flown on their
            vehicle's scenarios of the preset, measured like the allocators.

    Returns:
        The ``results.json`` content.
    """
    if jobs < 1:
        raise ValueError("jobs: need at least 1")
    p, runs = plan_runs(preset, vehicles, allocators, scenarios, seeds, size)
    policy_runs = plan_policy_runs(policies or [], p, scenarios, seeds, size)
    t0 = time.perf_counter()
    results = _run_all(runs, jobs, progress, policy_runs)
    series = [r.pop("series") for r in results]
    doc: dict[str, Any] = {
        "preset": p.name, "version": __version__, "size": size, "seeds": seeds,
        "command": command, "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "machine": {"platform": platform.platform(), "python": platform.python_version(),
                    "cpus": os.cpu_count(), "jobs": jobs},
        "runs": results,
    }
    if p.coupling and runs:
        doc["coupling"] = _coupling_study(p, runs)
    if p.local_minima and (not vehicles or LOCAL_MINIMA_VEHICLE in vehicles):
        doc["local_minima"] = _local_minima(size, progress)
    if p.failures:
        doc["failures"] = failure_matrix(vehicles or available_vehicles(), size, jobs, progress,
                                         allocators)
    doc["wall_s"] = time.perf_counter() - t0
    if out is not None:
        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write_json(folder / "results.json", doc, default=_jsonable)
        write_report(doc, series, folder, plots=plots)
    return doc


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
