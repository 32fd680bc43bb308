"""One benchmark run: a vehicle, an allocator variant, a scenario and a seed → metrics.

A :class:`RunSpec` names the run; :func:`execute_run` builds the classical closed loop the
vehicle's profile names (PID on the PVTOL, seed 000; INDI on the quad-plane, seed 001; attitude
PID and thrust-vector outer loop on the tiltrotor, seed 002; altitude and attitude PIDs on the
quadrotor), flies the profile's scenario with
:func:`~tiltbench.control.closed_loop.run_closed_loop` and turns the log into the metrics of
:mod:`tiltbench.eval.metrics`. Runs are plain data in and out, so they go to worker processes.

Seeds: seed 0 flies the nominal actuator model; seed ``s > 0`` draws the actuator bandwidth,
delay and rate limit with a 20 % spread from ``default_rng(s)`` (domain randomisation), so
several seeds measure robustness to the actuators rather than repeat one number.
"""

from __future__ import annotations

import json
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from tiltbench.allocators import make_allocator
from tiltbench.allocators.base import Allocator
from tiltbench.control.closed_loop import TrajectoryLog, run_closed_loop
from tiltbench.control.plant import Plant, draw_plant, nominal_plant
from tiltbench.control.registry import classical_controller, classical_outer_loop
from tiltbench.control.wind import INTENSITY, Wind
from tiltbench.eval import metrics
from tiltbench.eval.policies import load_agent, policy_folder, rollout, sb3_policy
from tiltbench.vehicles import available_vehicles, get_profile, make_vehicle
from tiltbench.vehicles.base import Vehicle
from tiltbench.vehicles.profile import env_profile
from tiltbench.vehicles.scenario import Scenario

SIZES = ("full", "tiny")
"""Run sizes: the seed's scenario, or a few seconds of it (end-to-end checks)."""

ACTUATOR_SPREAD = 0.2
"""Relative spread of the randomised actuator model of seeds > 0."""

PLANT_SPREAD = 1.0
"""Spread of the perturbed plants of seeds > 0 (the profile's typical uncertainty)."""

WINDS = ("calm", *INTENSITY)
"""Wind levels of a run: still air, or MIL-HDBK-1797's light, moderate and severe
turbulence (:func:`run_wind`)."""


def run_wind(spec: RunSpec) -> Wind | None:
    """The wind a run flies in (None: still air, and for a vehicle that feels none).

    At a level other than ``calm``: a headwind of that level's ``W_20`` (7.7, 15.4,
    23.2 m/s; the air moves south, against the aircraft that take off and transition
    northwards, as VTOL aircraft are flown into the wind) with the level's Dryden turbulence
    seeded by the run's seed (:mod:`tiltbench.control.wind`). Headwinds, as the seeds'
    manoeuvres are flown; since the wings stall (``docs/physics.md``) a tail or cross wind is
    physical too (the hovering quad-plane in 7.7 m/s from behind feels the headwind's
    3.38 m/s² of drag, where the linear polar gave 474 m/s² of lift), but no preset flies one.
    """
    if spec.wind == "calm" or make_vehicle(spec.vehicle).WIND_STATE is None:
        return None
    return Wind(mean=[-INTENSITY[spec.wind], 0.0, 0.0], turbulence=spec.wind, seed=spec.seed)


def plant_seed(spec: RunSpec) -> list[int] | None:
    """Seed of the plant a run flies: None (the model) for seed 0, else ``[seed, 7]``.

    A stream of its own (the randomised actuators keep ``default_rng(seed)``). The classical
    loop (:func:`run_plant`) and a policy's environment (``plant_seed=``) draw from it, so both
    fly the same aircraft. None as well for a vehicle whose profile describes no uncertainty.
    """
    return drawn_plant_seed(spec.vehicle, spec.seed)


def drawn_plant_seed(vehicle: str, seed: int) -> list[int] | None:
    """:func:`plant_seed` of a vehicle's run with this seed."""
    if seed == 0 or get_profile(vehicle).plant is None:
        return None
    return [seed, 7]


def plant_options(vehicle: str, seed: int) -> dict[str, Any]:
    """The environment options that fly a run's aircraft (:func:`plant_seed`'s plant).

    Seed 0: the model with nominal actuators; a seed > 0: the drawn plant (the env draws it
    on the model the policy learnt on) and randomised actuators, as :func:`fly` flies them.
    """
    kw: dict[str, Any] = {"randomise_actuators": ACTUATOR_SPREAD if seed > 0 else 0.0}
    drawn = drawn_plant_seed(vehicle, seed)
    if drawn is not None:
        kw.update(plant=PLANT_SPREAD, plant_seed=drawn)
    return kw


def run_plant(spec: RunSpec, vehicle: Vehicle) -> Plant | None:
    """The aircraft a run flies (None: the model).

    Drawn by :func:`~tiltbench.control.plant.draw_plant` at :data:`PLANT_SPREAD` from
    :func:`plant_seed`.
    """
    seed = plant_seed(spec)
    wind = run_wind(spec)
    plant = None if seed is None else draw_plant(vehicle, np.random.default_rng(seed),
                                                  PLANT_SPREAD)
    if wind is not None:
        plant = (nominal_plant(vehicle) if plant is None else plant).with_wind(wind)
    return plant


def _variant(name: str, **options: Any) -> Callable[[Vehicle], Allocator]:
    return lambda vehicle: make_allocator(name, vehicle, **options)


ALLOCATOR_VARIANTS: dict[str, Callable[[Vehicle], Allocator]] = {
    "wls_identity": lambda v: make_allocator("wls", v, W_u=np.ones(v.n_u)),
    "wls_local_10": _variant("wls_local", delta_c=float(np.radians(10.0))),
    "wls_local_5": _variant("wls_local", delta_c=float(np.radians(5.0))),
    "gi": _variant("nullspace", decouple=False, minimise_energy=False),
}
"""Named variants beyond the registry's defaults: seed 001 Table 4's ``W_u = I`` and
``δc = 10°, 5°`` rows; seed 002's traditional generalised inverse (``nullspace`` without
decoupling and energy optimisation)."""


def build_allocator(label: str, vehicle: Vehicle) -> Allocator:
    """An allocator from a variant label or a registry name (default options)."""
    if label in ALLOCATOR_VARIANTS:
        return ALLOCATOR_VARIANTS[label](vehicle)
    return make_allocator(label, vehicle)


@dataclass(frozen=True)
class RunSpec:
    """One run of the benchmark.

    Attributes:
        vehicle: A registered vehicle (:func:`~tiltbench.vehicles.available_vehicles`).
        allocator: Variant label (:data:`ALLOCATOR_VARIANTS`) or registry name.
        scenario: Scenario name of that vehicle's profile (``flight.scenarios``).
        seed: 0 = the design model; ``s > 0`` = a perturbed plant (:func:`run_plant`) with
            randomised actuators from ``default_rng(s)``.
        size: ``"full"`` or ``"tiny"``.
        wind: A level of :data:`WINDS` (:func:`run_wind`); a calm run's record leaves it out.
    """

    vehicle: str
    allocator: str
    scenario: str
    seed: int = 0
    size: str = "full"
    wind: str = "calm"

    def __post_init__(self) -> None:
        if self.vehicle not in available_vehicles():
            raise ValueError(f"vehicle: unknown {self.vehicle!r}; choose from "
                             f"{available_vehicles()}")
        names = known_scenarios(self.vehicle)
        if self.scenario not in names:
            raise ValueError(f"scenario: {self.scenario!r} is not a {self.vehicle} scenario; "
                             f"choose from {names}")
        if self.size not in SIZES:
            raise ValueError(f"size: expected one of {SIZES}, got {self.size!r}")
        if self.seed < 0:
            raise ValueError("seed: must be non-negative")
        if self.wind not in WINDS:
            raise ValueError(f"wind: expected one of {WINDS}, got {self.wind!r}")


def scenario_names(vehicle: str) -> list[str]:
    """The benchmark scenarios of a vehicle's profile."""
    return sorted(get_profile(vehicle).flight.scenarios)


def main_scenario(vehicle: str) -> str:
    """The scenario that stands for a vehicle: the failure matrix's manoeuvre.

    The profile's ``main_scenario``, else the first of :func:`scenario_names`.
    """
    return get_profile(vehicle).flight.main_scenario or scenario_names(vehicle)[0]


def heldout_names(vehicle: str) -> list[str]:
    """The held-out scenarios of a vehicle's profile (the ``heldout`` preset's)."""
    return sorted(get_profile(vehicle).flight.heldout)


def known_scenarios(vehicle: str) -> list[str]:
    """Every scenario a run of the vehicle may fly: the named ones, then the held-out ones."""
    return scenario_names(vehicle) + heldout_names(vehicle)


def scenario(vehicle: str, name: str, size: str = "full") -> Scenario:
    """A benchmark scenario (named or held out) of a vehicle at a size (``"full"``/``"tiny"``)."""
    flight = get_profile(vehicle).flight
    return (flight.scenarios[name] if name in flight.scenarios else flight.heldout[name])(size)


def tilt_indices(vehicle: Vehicle) -> list[int]:
    """Actuators whose command variation is the 'oscillation' metric.

    The angles: rotor tilts, the quad-plane's elevations and azimuths, the tiltrotor's fan
    swing and elevons.
    """
    return [j for j, unit in enumerate(vehicle.actuator_units) if unit == "rad"]


HIGH_FREQUENCY_HZ = 5.0
"""Cut-off of the high-frequency share of the tilt commands [Hz]."""


Perturb = Callable[[Callable[..., Any]], Callable[..., Any]]
"""Wraps the part of a loop that decides (the classical controller, a policy) in another
callable (:mod:`tiltbench.eval.rounding`: the same commands, rounded differently)."""


def fly(spec: RunSpec, allocator: Allocator | None = None, fault: Any = None,
        scenario_override: Scenario | None = None,
        perturb: Perturb | None = None, plant: Plant | None = None) -> TrajectoryLog:
    """Fly one run's closed loop and return its log.

    Args:
        spec: The run.
        allocator: Use this allocator instead of building ``spec.allocator`` (e.g. a loaded
            neural model).
        fault: An actuator fault (:class:`~tiltbench.control.flight.Fault` or its dict), told
            to the allocator.
        scenario_override: Fly this scenario instead of ``spec.scenario`` (e.g. a hover).
        perturb: Fly the classical controller through this wrapper.
        plant: Fly this aircraft instead of the run's (:func:`run_plant`), e.g. the model
            with one kind of sensor noise.
    """
    sc = scenario_override if scenario_override is not None else \
        scenario(spec.vehicle, spec.scenario, spec.size)
    vehicle = make_vehicle(spec.vehicle, **dict(sc.vehicle_overrides))
    fp = get_profile(vehicle).flight
    alloc = allocator if allocator is not None else build_allocator(spec.allocator, vehicle)
    rng = np.random.default_rng(spec.seed) if spec.seed > 0 else None
    controller = classical_controller(vehicle)
    if perturb is not None:
        controller = perturb(controller)
    return run_closed_loop(vehicle, controller, alloc, sc,
                           envelope=fp.inside, rng=rng, fault=fault,
                           actuator_spread=ACTUATOR_SPREAD if spec.seed > 0 else 0.0,
                           incremental=fp.incremental,
                           outer_loop=classical_outer_loop(vehicle),
                           plant=run_plant(spec, vehicle) if plant is None else plant)


def log_metrics(spec: RunSpec, log: TrajectoryLog, vehicle: Vehicle) -> dict[str, Any]:
    """The benchmark's metrics of a run (units in :mod:`tiltbench.eval.report`)."""
    fp = get_profile(vehicle).flight
    tilt = tilt_indices(vehicle)
    out: dict[str, Any] = {
        "cross_coupling_mse": metrics.cross_coupling_mse(log),
        "tracking_mse": metrics.tracking_mse(log),
        **metrics.residual_stats(log),
        "saturation_fraction": metrics.saturation_fraction(log, vehicle.lower, vehicle.upper),
        "tilt_variation": metrics.tilt_variation(log, tilt),
        "tilt_high_frequency_share": metrics.high_frequency_share(
            log.u_command[:, tilt], log.meta["dt"], HIGH_FREQUENCY_HZ),
        **metrics.solve_time_stats(log),
        "iterations_median": float(np.median(log.iterations)),
        "statuses": dict(Counter(str(s) for s in log.status)),
        "duration_s": float(len(log.t) * log.meta["dt"]),
        "terminated": bool(log.terminated),
        "success": metrics.success(log, fp.bounds(spec.size)),
        "failure": metrics.failure_reason(log, fp.bounds(spec.size)),
        "energy_j": None,
    }
    if fp.energy:
        total = metrics.energy(log, vehicle.power, fp.phase_of)
        alloc = metrics.energy(log, vehicle.allocation_power, fp.phase_of)
        out["energy_j"] = total["total"]
        out["energy_by_phase_j"] = {k: v for k, v in total.items() if k != "total"}
        out["allocation_energy_j"] = alloc["total"]
        out["allocation_energy_by_phase_j"] = {k: v for k, v in alloc.items() if k != "total"}
        if hasattr(vehicle, "allocation_energy_index"):  # seed 002 eq. 35, integrated
            index = metrics.energy(log, vehicle.allocation_energy_index, fp.phase_of)
            out["energy_index_by_phase_w2s"] = {k: v for k, v in index.items() if k != "total"}
    return out


def _series(log: TrajectoryLog, max_points: int = 1500) -> dict[str, Any]:
    """Down-sampled time series for the plots."""
    step = max(1, len(log.t) // max_points)
    sl = slice(None, None, step)
    idx = list(log.meta["state_index"])
    out = {"t": log.t[sl], "measured": log.x[sl][:, idx], "reference": log.reference[sl],
           "u_command": log.u_command[sl], "u": log.u[sl], "channels": list(log.channels),
           "v_demand": log.v_demand[sl], "v_allocated": log.v_allocated[sl]}
    extra = get_profile(log.meta["vehicle"]).flight.series
    if extra is not None:
        out.update(extra(log.x[sl]))
    return out


def fly_policy(spec: RunSpec, policy_dir: str, perturb: Perturb | None = None
               ) -> TrajectoryLog:
    """Fly a run's scenario with a trained SB3 policy in its environment (same metrics).

    The environment runs the policy's action mode and allocator, with the run's scenario and
    seed (for seeds > 0 the same perturbed plant and randomised actuators as :func:`fly`),
    from the trim as :func:`fly` starts (not the training's jittered start), logged every
    control period as :func:`fly` logs (the env steps single periods and the policy decides
    every ``action_repeat`` of them, as it learnt), so a residual policy's zero action flies
    :func:`fly`'s loop and both are measured on the same grid; ``perturb`` wraps the policy.
    """
    model, stats, info = load_agent(policy_dir)
    kw = {**info["env_kwargs"], "scenario": scenario(spec.vehicle, spec.scenario, spec.size),
          **plant_options(spec.vehicle, spec.seed), "action_repeat": 1}
    repeat = int(info["env_kwargs"].get("action_repeat", 1))
    wind = run_wind(spec)
    if wind is not None:
        kw.update(wind=wind)
    env = gym.make(info["env_id"], **kw)
    if env.unwrapped.core.vehicle.name != spec.vehicle:
        raise ValueError(f"policy: {policy_dir} flies the {env.unwrapped.core.vehicle.name}")
    policy = sb3_policy(model, stats)
    log, _ = rollout(env, policy if perturb is None else perturb(policy), seed=spec.seed,
                     start="trim", decide_every=repeat)
    env.close()
    return log


def policy_vehicle(policy_dir: str) -> str:
    """The vehicle a trained policy folder flies."""
    run = json.loads((policy_folder(policy_dir) / "run.json").read_text())
    return env_profile(run["env_id"]).name


def execute_run(spec: RunSpec, allocator: Allocator | None = None,
                policy: str | None = None, perturb: Perturb | None = None) -> dict[str, Any]:
    """Fly a run and measure it.

    A run that fails (leaves the envelope, or raises) is reported with ``success: False`` and
    the error, never dropped.

    Args:
        spec: The run.
        allocator: Use this allocator instead of building ``spec.allocator``.
        policy: Fly this trained SB3 policy folder instead of the classical loop.
        perturb: Wrap the classical controller or the policy (:data:`Perturb`).

    Returns:
        ``{"vehicle", "allocator", "scenario", "seed", "size", "metrics", "wall_s", "error",
        "series"}`` (``series``: arrays for the plots, not for ``results.json``).
    """
    t0 = time.perf_counter()
    out: dict[str, Any] = {**asdict(spec), "error": None, "series": None}
    if spec.wind == "calm":  # the records of still air read as before winds existed
        del out["wind"]
    if policy is not None:
        out["policy"] = str(policy)
    try:
        log = (fly_policy(spec, policy, perturb) if policy is not None
               else fly(spec, allocator, perturb=perturb))
        out["metrics"] = log_metrics(spec, log, make_vehicle(spec.vehicle))
        out["plant"] = log.meta.get("plant")
        out["series"] = _series(log)
    except Exception as exc:  # noqa: BLE001 - a failed run is a result, reported as such
        out["metrics"] = {"success": False, "terminated": True}
        out["error"] = f"{type(exc).__name__}: {exc}"
    out["wall_s"] = time.perf_counter() - t0
    return out
