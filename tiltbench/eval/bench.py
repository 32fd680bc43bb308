"""The benchmark runner behind ``tiltbench bench``: presets × runs → results.json, report, plots.

A preset lists runs (vehicle × allocator × scenario × seed, :class:`~tiltbench.eval.runs.
RunSpec`) and studies (the open-loop coupling matrices, the seed 001 §5 local-minimum study).
Runs and studies are tasks of an executor (:mod:`tiltbench.executor`: local processes, or Ray
with ``backend="ray"``) with a progress bar; a run that fails is reported as failed, never
dropped. Each finished task is kept in ``<out>/.partial/`` until ``results.json`` is written, so
an interrupted benchmark started again with the same arguments resumes from what finished.
:func:`run_bench` writes ``results.json``, ``report.md`` and the PNG plots
(:mod:`tiltbench.eval.report`) to the output folder.
"""

from __future__ import annotations

import json
import os
import platform
import time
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
from tiltbench.eval.local_minima import (
    LOCAL_MINIMA_VEHICLE,
    LocalMinimaStudy,
    local_minimum_study,
)
from tiltbench.eval.policies import policy_folder
from tiltbench.eval.report import write_report
from tiltbench.eval.runs import (
    SIZES,
    WINDS,
    RunSpec,
    build_allocator,
    execute_run,
    known_scenarios,
    policy_vehicle,
    scenario,
    scenario_names,
)
from tiltbench.executor import Executor, TaskStore, make_executor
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
        local_minima_size: (tests, starts) of the local-minimum study at full size (default
            :data:`LOCAL_MINIMA_SIZE`).
    """

    name: str
    description: str
    allocators: dict[str, tuple[str, ...]] = field(default_factory=dict)
    scenarios: dict[str, tuple[str, ...]] = field(default_factory=dict)
    coupling: bool = True
    local_minima: bool = False
    failures: bool = False
    local_minima_size: tuple[int, int] | None = None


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
    out["monte-carlo-seed"] = Preset(
        "monte-carlo-seed", "seed 001 §5 at the seed's scale: 7000 draws x 300 starts "
        "(about 2.1 million SQP solves; --backend ray for a cluster)", coupling=False,
        local_minima=True, local_minima_size=(7000, 300))
    out["failures"] = Preset(
        "failures", "each actuator failed, jammed at each limit and at 50 % effectiveness, in "
        "hover and in the seed's manoeuvre: which allocators keep flying, against a "
        "multi-start feasibility check",
        coupling=False, failures=True)
    out["all"] = Preset(
        "all", "every preset above (the default)",
        {k: v for p in out.values() for k, v in p.allocators.items()},
        {k: v for p in out.values() for k, v in p.scenarios.items()}, local_minima=True)
    held = {v: tuple(sorted(p.flight.heldout)) for v, p in registered_profiles().items()
            if p.flight.heldout}
    out["heldout"] = Preset(
        "heldout", "manoeuvres no named preset or training config uses (simultaneous and "
        "opposite-sign steps, sinusoids, larger steps), flown by policies and classical loops "
        "alike; add --seeds N for drawn plants and --wind light for turbulence",
        {v: out["all"].allocators[v] for v in held if v in out["all"].allocators}, held,
        coupling=False)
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
                  preset.local_minima, preset.failures, preset.local_minima_size)


def plan_runs(preset: str = "all", vehicles: list[str] | None = None,
              allocators: list[str] | None = None, scenarios: list[str] | None = None,
              seeds: int = 1, size: str = "full", wind: str = "calm",
              progress: bool = False) -> tuple[Preset, list[RunSpec]]:
    """The runs of a preset, narrowed or overridden by the command line.

    Args:
        preset: Preset name (:data:`PRESETS`).
        vehicles: Keep only these vehicles.
        allocators: Use these allocator labels on every vehicle instead of the preset's.
        scenarios: Use these scenario names (those of each vehicle) instead of the preset's.
        seeds: Number of seeds, ``0 … seeds−1`` (seed 0 the design model, others a drawn
            plant with randomised actuators).
        size: ``"full"`` or ``"tiny"``.
        wind: Wind level of every run (:data:`~tiltbench.eval.runs.WINDS`).
        progress: A progress bar over the allocators built to check them (their first use
            in an environment compiles their kernels, which takes minutes).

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
    if scenarios:
        known = {s for w in available_vehicles() for s in known_scenarios(w)}
        unknown = [s for s in scenarios if s not in known]
        if unknown:
            raise ValueError(f"scenarios: unknown {unknown}")
    pairs = [(v, a) for v in veh_names
             for a in (tuple(allocators) if allocators else p.allocators.get(v, ()))]
    runs = []
    vehicles_made: dict[str, Any] = {}
    bar = tqdm(pairs, desc="preparing allocators (a first use compiles)", unit="allocator",
               disable=not progress or not pairs, leave=False)
    for v, a in bar:
        bar.set_postfix_str(f"{v} {a}")
        if v not in vehicles_made:
            vehicles_made[v] = make_vehicle(v)
        vehicle = vehicles_made[v]
        try:
            build_allocator(a, vehicle)
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"allocators: {a!r} does not run on the {v}: {exc}") from exc
        scens = p.scenarios.get(v, tuple(scenario_names(v)))
        if scenarios:
            scens = tuple(s for s in scenarios if s in known_scenarios(v))
        for s in scens:
            for seed in range(seeds):
                runs.append(RunSpec(v, a, s, seed, size, wind))
    return p, runs


def plan_policy_runs(policies: list[str], preset: Preset, scenarios: list[str] | None,
                     seeds: int, size: str, wind: str = "calm"
                     ) -> list[tuple[RunSpec, str]]:
    """Runs of trained policies: each on its vehicle's scenarios in the preset.

    Raises:
        ValueError: for a folder that holds no trained policy.
    """
    out = []
    for folder in policies:
        path = policy_folder(folder)  # a run folder or a shipped agent's name
        try:
            v = policy_vehicle(path)
        except (OSError, KeyError, ValueError) as exc:
            raise ValueError(f"policy: {folder} is not a `tiltbench train` folder ({exc})") \
                from exc
        scens = preset.scenarios.get(v, tuple(scenario_names(v)))
        if scenarios:
            scens = tuple(s for s in scenarios if s in known_scenarios(v))
        label = "policy:" + path.name
        env = get_profile(v).env
        # the observation the policy learnt on: with the outer loop's references (trained on
        # a scenario that has them, e.g. the tiltrotor transition) or without
        trained = json.loads((path / "run.json").read_text())["env_kwargs"].get(
            "scenario", "random_steps")
        outer = isinstance(trained, str) and env.follows_outer(trained)
        channels = tuple(env.channels) + (tuple(env.outer_channels) if outer else ())
        for s in scens:
            if tuple(scenario(v, s).channels) != channels:
                continue  # references this policy's observation does not hold
            for seed in range(seeds):
                out.append((RunSpec(v, label, s, seed, size, wind), folder))
    return out


def bench_task(spec: RunSpec, policy: str | None = None) -> dict[str, Any]:
    """One benchmark run as an executor task (:func:`~tiltbench.eval.runs.execute_run`)."""
    return execute_run(spec, policy=policy)


def _run_all(runs: list[RunSpec], executor: Executor, progress: bool,
             policy_runs: list[tuple[RunSpec, str]] | None = None,
             store: TaskStore | None = None) -> list[dict[str, Any]]:
    """Execute the runs, then the policy runs; the results in the order given."""
    tasks = [(r, None) for r in runs] + [(spec, folder) for spec, folder in policy_runs or []]
    return executor.map(bench_task, tasks, desc="benchmark runs", progress=progress,
                        store=store, unit="run")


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


RESIDUAL_TIE = 1e-9
"""Residual-norm difference below which a start counts as reaching the minimum residual."""


def _residual_statistics(study: LocalMinimaStudy) -> dict[str, Any]:
    """Seed 001 §5.1's residual figures (Fig. 15) of a local-minimum study.

    How far each start's residual norm lies above the smallest over all starts of its test,
    and how often the ``u0`` start has that smallest one. The seed (7000 × 300): at most 3.5
    from ``u0``, 7.2 from an arbitrary start, 10.4 for the worst start; ``u0`` gives the
    lowest residual in 20 tests. Norms mix m/s² and rad/s², as the seed's do.
    """
    out: dict[str, Any] = {}
    for name, values in (("u0", study.residual_u0), ("arbitrary", study.residual_arbitrary),
                         ("worst", study.residual_max)):
        v = np.asarray(values, float)
        out[f"residual_{name}"] = {"max": float(v.max()), "p99": float(np.quantile(v, 0.99)),
                                   "median": float(np.median(v))}
    out["n_u0_lowest_residual"] = int(np.sum(np.asarray(study.residual_u0) <= RESIDUAL_TIE))
    out["seed_residual"] = {"u0": 3.5, "arbitrary": 7.2, "worst": 10.4, "n_u0_lowest": 20}
    out["residual_u0_values"] = np.asarray(study.residual_u0, float).tolist()
    return out


def _local_minima(preset: Preset, size: str, progress: bool, executor: Executor,
                  store: TaskStore | None) -> dict[str, Any]:
    n_tests, n_starts = LOCAL_MINIMA_SIZE[size]
    if preset.local_minima_size is not None and size == "full":
        n_tests, n_starts = preset.local_minima_size
    t0 = time.perf_counter()
    study = local_minimum_study(n_tests, n_starts, seed=0, progress=progress,
                                vehicle=make_vehicle(LOCAL_MINIMA_VEHICLE), executor=executor,
                                store=store)
    ratio = study.cost_u0 / np.maximum(study.cost_best, 1e-300)
    feas = study.feasible
    return {"n_tests": n_tests, "n_starts": n_starts, **_residual_statistics(study),
            "fraction_within_10pct": study.fraction_within(0.10),
            "n_feasible": int(feas.sum()), "n_infeasible": int((~feas).sum()),
            "fraction_within_10pct_feasible": study.fraction_within(0.10, feas),
            "fraction_within_10pct_infeasible": study.fraction_within(0.10, ~feas),
            "seed_fraction_within_10pct": 0.986, "worst_ratio": float(ratio.max()),
            "cost_ratio": ratio.tolist(),
            "displacement_u0": study.displacement_u0.tolist(),
            "displacement_arbitrary": study.displacement_arbitrary.tolist(),
            "wall_s": time.perf_counter() - t0}


def run_bench(preset: str = "all", *, vehicles: list[str] | None = None,
              allocators: list[str] | None = None, scenarios: list[str] | None = None,
              seeds: int = 1, size: str = "full", out: str | os.PathLike | None = None,
              jobs: int = 1, progress: bool = True, plots: bool = True,
              command: str = "", policies: list[str] | None = None,
              backend: str = "local", address: str | None = None,
              executor: Executor | None = None, fresh: bool = False,
              wind: str = "calm") -> dict[str, Any]:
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
        jobs: Worker processes for the runs (local backend), or the CPUs of a private Ray
            instance.
        progress: Show progress bars.
        plots: Draw the PNG plots (``out`` needed).
        command: The command line, recorded in the report.
        policies: Trained policy folders (``tiltbench train`` output) flown on their
            vehicle's scenarios of the preset, measured like the allocators.
        backend: ``"local"`` or ``"ray"`` (:func:`~tiltbench.executor.make_executor`).
        address: A Ray cluster to join (default ``RAY_ADDRESS``; neither: a private instance).
        executor: Run the tasks here instead of making one from ``backend``/``jobs``.
        fresh: Discard the finished tasks of an interrupted earlier run in ``out``.
        wind: Fly every run in this wind level (:data:`~tiltbench.eval.runs.WINDS`: still
            air, or light, moderate, severe turbulence with a mean wind of that level).

    Returns:
        The ``results.json`` content.
    """
    if not isinstance(jobs, int) or jobs < 1:
        raise ValueError("jobs: need at least 1")
    if wind not in WINDS:
        raise ValueError(f"wind: expected one of {WINDS}, got {wind!r}")
    t0 = time.perf_counter()  # wall_s covers the preparation (compiling) too
    # policies first: a wrong name fails before any allocator is built (the preset's
    # scenarios, all they read, are those plan_runs keeps; an unknown preset fails there)
    policy_runs = plan_policy_runs(policies or [], PRESETS[preset], scenarios, seeds, size,
                                   wind) if policies and preset in PRESETS else []
    p, runs = plan_runs(preset, vehicles, allocators, scenarios, seeds, size, wind, progress)
    store = None
    if out is not None:
        store = TaskStore(Path(out) / ".partial")
        if fresh:
            store.clear()
    own = executor is None
    ex = executor if executor is not None else make_executor(backend, jobs, address)
    try:
        results = _run_all(runs, ex, progress, policy_runs, store)
        series = [r.pop("series") for r in results]
        doc: dict[str, Any] = {
            "preset": p.name, "version": __version__, "size": size, "seeds": seeds,
            "command": command, "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "machine": {"platform": platform.platform(), "python": platform.python_version(),
                        "cpus": os.cpu_count(), "jobs": jobs, "executor": ex.describe()},
            "runs": results,
        }
        if wind != "calm":
            doc["wind"] = wind
        if p.coupling and runs:
            doc["coupling"] = _coupling_study(p, runs)
        if p.local_minima and (not vehicles or LOCAL_MINIMA_VEHICLE in vehicles):
            doc["local_minima"] = _local_minima(p, size, progress, ex, store)
        if p.failures:
            doc["failures"] = failure_matrix(vehicles or available_vehicles(), size, ex,
                                             progress, allocators, store=store)
        doc["wall_s"] = time.perf_counter() - t0
    finally:
        if own:
            ex.close()
    if out is not None:
        folder = Path(out)
        folder.mkdir(parents=True, exist_ok=True)
        atomic_write_json(folder / "results.json", doc, default=_jsonable)
        write_report(doc, series, folder, plots=plots)
        if store is not None:
            store.clear()  # finished: the next run with this folder starts afresh
    return doc


TIMING_KEYS = ("wall_s", "solve_time_us_median", "solve_time_us_p99")
"""Fields of a run that measure this machine's clock (they differ between any two runs)."""


def without_timings(run: dict[str, Any]) -> dict[str, Any]:
    """A run of ``results.json`` without :data:`TIMING_KEYS`.

    What remains must agree across backends, machines and repetitions.
    """
    out = {k: v for k, v in run.items() if k not in TIMING_KEYS}
    if isinstance(out.get("metrics"), dict):
        out["metrics"] = {k: v for k, v in out["metrics"].items() if k not in TIMING_KEYS}
    return out


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
