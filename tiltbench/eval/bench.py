"""The benchmark runner behind ``tiltbench bench``: presets × runs → results.json, report, plots.

A preset lists runs (vehicle × allocator × scenario × seed, :class:`~tiltbench.eval.runs.
RunSpec`) and studies (the open-loop coupling matrices, the seed 001 §5 local-minimum study).
Runs go to local worker processes (``jobs``) with a progress bar; a run that fails is reported
as failed, never dropped. :func:`run_bench` writes ``results.json``, ``report.md`` and the PNG
plots (:mod:`tiltbench.eval.report`) to the output folder.
"""

from __future__ import annotations

import json
import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tiltbench import __version__
from tiltbench.eval.runs import SCENARIOS, SIZES, RunSpec, build_allocator, execute_run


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
    """

    name: str
    description: str
    allocators: dict[str, tuple[str, ...]] = field(default_factory=dict)
    scenarios: dict[str, tuple[str, ...]] = field(default_factory=dict)
    coupling: bool = True
    local_minima: bool = False


QUADPLANE_PAPER = ("piu", "wls", "wls_identity", "wls_local_10", "wls_local_5", "sqp")
"""Seed 001 Table 4's allocators (``neural`` joins when a shipped model exists)."""

PRESETS: dict[str, Preset] = {
    "pvtol-paper": Preset(
        "pvtol-paper", "seed 000 §3.1: mixer vs svd (and sqp, neural), pitch- and yaw-varying "
        "(Table 5, Figs. 9-13)",
        {"pvtol": ("mixer", "svd", "sqp")}, {"pvtol": ("pitch_steps", "yaw_steps")}),
    "quadplane-paper": Preset(
        "quadplane-paper", "seed 001 §4.4-4.5: INDI with each allocator of Table 4 on the "
        "attitude/altitude/position manoeuvre (Figs. 12-14)",
        {"quadplane": QUADPLANE_PAPER}, {"quadplane": ("manoeuvre",)}),
    "tiltrotor-paper": Preset(
        "tiltrotor-paper", "seed 002 §V.B: generalised inverse vs nullspace minimum energy over "
        "the VTOL -> transition -> level profile (energy per phase, RCAI, Figs. 16-22)",
        {"tiltrotor": ("gi", "nullspace", "sqp")}, {"tiltrotor": ("transition",)}),
    "monte-carlo": Preset(
        "monte-carlo", "seed 001 §5: does SQP started at u0 find the best local minimum "
        "(reduced size)", coupling=False, local_minima=True),
}
PRESETS["all"] = Preset(
    "all", "every preset above (the default)",
    {k: v for p in PRESETS.values() for k, v in p.allocators.items()},
    {k: v for p in PRESETS.values() for k, v in p.scenarios.items()}, local_minima=True)

LOCAL_MINIMA_SIZE = {"full": (100, 20), "tiny": (4, 3)}
"""(tests, random starts) of the local-minimum study per size (the seed: 7000 × 300)."""


def _with_neural(preset: Preset) -> Preset:
    """Add the learned allocators to each vehicle whose shipped model exists.

    ``neural`` everywhere (compared with ``sqp``, its teacher), ``neural_refined`` on the
    quad-plane.
    """
    from tiltbench.allocators.neural import shipped_model_path

    allocs = dict(preset.allocators)
    for v, names in allocs.items():
        if shipped_model_path(v).exists():
            extra = ("neural", "neural_refined") if v == "quadplane" else ("neural",)
            allocs[v] = (*names, *extra)
    return Preset(preset.name, preset.description, allocs, preset.scenarios, preset.coupling,
                  preset.local_minima)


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
    veh_names = list(p.allocators)
    if vehicles:
        unknown = [v for v in vehicles if v not in SCENARIOS]
        if unknown:
            raise ValueError(f"vehicles: unknown {unknown}; choose from {sorted(SCENARIOS)}")
        veh_names = [v for v in vehicles if v in p.allocators or allocators]
    runs = []
    for v in veh_names:
        allocs = tuple(allocators) if allocators else p.allocators.get(v, ())
        scens = p.scenarios.get(v, tuple(SCENARIOS[v]))
        if scenarios:
            unknown = [s for s in scenarios if not any(s in SCENARIOS[w] for w in SCENARIOS)]
            if unknown:
                raise ValueError(f"scenarios: unknown {unknown}")
            scens = tuple(s for s in scenarios if s in SCENARIOS[v])
        from tiltbench.vehicles import make_vehicle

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
    from tiltbench.eval.runs import policy_vehicle

    out = []
    for folder in policies:
        try:
            v = policy_vehicle(folder)
        except (OSError, KeyError, ValueError) as exc:
            raise ValueError(f"policy: {folder} is not a `tiltbench train` folder ({exc})") \
                from exc
        scens = preset.scenarios.get(v, tuple(SCENARIOS[v]))
        if scenarios:
            scens = tuple(s for s in scenarios if s in SCENARIOS[v])
        label = "policy:" + Path(folder).name
        for s in scens:
            if v == "tiltrotor" and s == "transition":
                continue  # the transition profile is a classical-loop scenario, not an episode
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
        from tqdm import tqdm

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
    from tiltbench.eval.coupling import coupling_matrix
    from tiltbench.vehicles import make_vehicle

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
    from tiltbench.eval.local_minima import local_minimum_study

    n_tests, n_starts = LOCAL_MINIMA_SIZE[size]
    t0 = time.perf_counter()
    study = local_minimum_study(n_tests, n_starts, seed=0, progress=progress)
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
    if p.local_minima and (not vehicles or "quadplane" in vehicles):
        doc["local_minima"] = _local_minima(size, progress)
    doc["wall_s"] = time.perf_counter() - t0
    if out is not None:
        from tiltbench.eval.report import write_report

        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / "results.json.tmp"
        tmp.write_text(json.dumps(doc, indent=1, default=_jsonable))
        tmp.replace(folder / "results.json")
        write_report(doc, series, folder, plots=plots)
    return doc


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
