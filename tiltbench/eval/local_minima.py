"""The local-minimum study of seed 001 §5: does SQP started at ``u0`` find the best minimum?

For random states, actuator states and demands over seed 001 Table 5 (the quad-plane profile's
sampling ranges; any vehicle with a sampling profile can be studied), the ``sqp`` allocator is
run from the current actuators ``u0`` and from many random start points; the study records the
eq. 9 cost of each, the residual norms and the scaled displacement ``|u_n − u_n0|`` (Figs. 15
and 16). The seed reports that the ``u0`` start is within 10 % of the best cost in 98.6 % of
7000 tests (300 starts each).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from tiltbench.allocators import make_allocator
from tiltbench.allocators.sqp import SQPAllocator
from tiltbench.executor import Executor, LocalExecutor, TaskStore
from tiltbench.vehicles import get_profile, make_vehicle
from tiltbench.vehicles.base import Vehicle

FEASIBILITY_OPTIONS = {"gamma_u": 1e-12, "max_iter": 300}
"""``sqp`` options of the feasibility check: eq. 9 without its actuator term, run longer."""

LOCAL_MINIMA_VEHICLE = "quadplane"
"""The vehicle of the study by default: seed 001 §5 studies its quad-plane."""


@dataclass(frozen=True)
class LocalMinimaStudy:
    """Outcome of :func:`local_minimum_study`.

    Attributes:
        cost_u0: Cost from the ``u0`` start, shape ``(n_tests,)``.
        cost_best: Lowest cost over all starts (``u0`` included), ``(n_tests,)``.
        cost_worst: Highest cost over the random starts, ``(n_tests,)``.
        cost_arbitrary: Cost from the first random start, ``(n_tests,)``.
        residual_u0: Residual norm of the ``u0`` solution minus the minimum residual norm.
        residual_arbitrary: Same for the first random start.
        residual_max: Largest minus smallest residual norm over the starts.
        residual_best: Smallest residual norm over the starts.
        feasible: The demand can be met: a minimum-residual solve (``sqp`` with
            ``gamma_u`` = 1e-12 and 300 iterations, from ``u0`` and from the study's
            minimum-residual solution) meets it within the allocator's residual tolerance (0.1 %
            of each channel's authority). eq. 9's own optimum trades residual for actuator
            effort, so its residual is not the test; the others are draws no start can meet.
        displacement_u0: Scaled displacement ``|u_n − u_n0|`` of the ``u0`` solution.
        displacement_arbitrary: Same for the first random start.
        displacement_min_residual: Same for the minimum-residual solution.
    """

    cost_u0: np.ndarray
    cost_best: np.ndarray
    cost_worst: np.ndarray
    cost_arbitrary: np.ndarray
    residual_u0: np.ndarray
    residual_arbitrary: np.ndarray
    residual_max: np.ndarray
    residual_best: np.ndarray
    feasible: np.ndarray
    displacement_u0: np.ndarray
    displacement_arbitrary: np.ndarray
    displacement_min_residual: np.ndarray

    def within(self, rel: float = 0.10) -> np.ndarray:
        """Per test: the ``u0`` cost is within ``rel`` of the best cost, ``(n_tests,)``."""
        return self.cost_u0 <= (1.0 + rel) * self.cost_best + 1e-15

    def fraction_within(self, rel: float = 0.10, subset: np.ndarray | None = None) -> float:
        """Share of tests whose ``u0`` cost is within ``rel`` of the best cost.

        Of ``subset`` (a boolean mask) when given; NaN for an empty subset.
        """
        ok = self.within(rel)
        if subset is not None:
            ok = ok[np.asarray(subset, bool)]
        return float(np.mean(ok)) if ok.size else float("nan")


def local_minimum_study(n_tests: int = 100, n_starts: int = 30, seed: int = 0,
                        progress: bool = False, vehicle: Vehicle | None = None,
                        executor: Executor | None = None, chunk: int = 10,
                        store: TaskStore | None = None,
                        **sqp_options: object) -> LocalMinimaStudy:
    """Run the study of seed 001 §5 at a chosen size.

    The draws come from ``default_rng(seed)``; the random starts of test ``i`` from
    ``default_rng([seed, i])``, so the tests split into independent tasks of ``chunk`` tests
    and the result does not depend on where or in which order they ran.

    Args:
        n_tests: Random (state, actuators, demand) draws (the seed: 7000).
        n_starts: Random start points per draw (the seed: 300).
        seed: Seed of the random generator.
        progress: Show a progress bar.
        vehicle: The vehicle (default the Gen-2 quad-plane of the seed); its profile's sampler
            draws the tests.
        executor: Where the tasks run (default: this process).
        chunk: Tests per task.
        store: Keep finished tasks here (an interrupted study resumes).
        **sqp_options: Options for the ``sqp`` allocator.
    """
    if n_tests < 1 or n_starts < 1 or chunk < 1:
        raise ValueError("n_tests, n_starts, chunk: must be positive")
    veh = vehicle or make_vehicle(LOCAL_MINIMA_VEHICLE)
    sampling = get_profile(veh).sampling
    if sampling is None:
        raise ValueError(f"vehicle: the {veh.name} profile has no sampling ranges")
    x, u0, v = sampling.sample(veh, np.random.default_rng(seed), n_tests)
    tasks = [(veh, dict(sqp_options), x[a:a + chunk], u0[a:a + chunk], v[a:a + chunk],
              seed, a, n_starts) for a in range(0, n_tests, chunk)]
    ex = executor or LocalExecutor(1)
    parts = ex.map(study_chunk, tasks, desc="local-minimum study", progress=progress,
                   store=store)
    out = {k: np.concatenate([p[k] for p in parts]) for k in LocalMinimaStudy.__dataclass_fields__}
    return LocalMinimaStudy(**out)


def study_chunk(veh: Vehicle, sqp_options: dict[str, Any], x: np.ndarray, u0: np.ndarray,
                v: np.ndarray, seed: int, first: int, n_starts: int) -> dict[str, np.ndarray]:
    """The study's measures for tests ``first … first + len(x) − 1`` (one executor task).

    Args:
        veh: The vehicle.
        sqp_options: Options of the ``sqp`` allocator.
        x: States of these tests, ``(m, n_x)``.
        u0: Current actuators, ``(m, n_u)``.
        v: Demands, ``(m, n_v)``.
        seed: The study's seed (test ``i`` starts from ``default_rng([seed, i])``).
        first: Index of the first of these tests in the study.
        n_starts: Random starts per test.

    Returns:
        Each :class:`LocalMinimaStudy` field for these tests, ``(m,)``.
    """
    alloc = make_allocator("sqp", veh, **sqp_options)
    if not isinstance(alloc, SQPAllocator):
        raise TypeError("sqp: the registry's 'sqp' is not the SQP allocator")
    check = make_allocator("sqp", veh, **{**sqp_options, **FEASIBILITY_OPTIONS})
    g = alloc.scale
    tol = alloc.residual_tolerance()
    n = len(x)
    out = {k: np.empty(n, dtype=bool if k == "feasible" else float)
           for k in LocalMinimaStudy.__dataclass_fields__}
    for i in range(n):
        starts = np.random.default_rng([seed, first + i]).uniform(
            veh.lower, veh.upper, size=(n_starts, veh.n_u))
        sols, costs, resid = [], [], []
        for start in [u0[i], *starts]:
            u, c, _ = alloc.solve_from(v[i], x[i], u0[i], start)
            sols.append(u)
            costs.append(c)
            resid.append(np.linalg.norm(veh.pseudo_control(x[i], u) - v[i]))
        costs_a, resid_a = np.array(costs), np.array(resid)
        met = []
        for start in (u0[i], sols[int(np.argmin(resid_a))]):
            u, _, _ = check.solve_from(v[i], x[i], u0[i], start)
            met.append(bool(np.all(np.abs(veh.pseudo_control(x[i], u) - v[i]) <= tol)))
        disp = np.array([np.linalg.norm((s - u0[i]) / g) for s in sols])
        r_min = resid_a.min()
        out["cost_u0"][i] = costs_a[0]
        out["cost_best"][i] = costs_a.min()
        out["cost_worst"][i] = costs_a[1:].max()
        out["cost_arbitrary"][i] = costs_a[1]
        out["residual_u0"][i] = resid_a[0] - r_min
        out["residual_arbitrary"][i] = resid_a[1] - r_min
        out["residual_max"][i] = resid_a.max() - r_min
        out["residual_best"][i] = r_min
        out["feasible"][i] = any(met)
        out["displacement_u0"][i] = disp[0]
        out["displacement_arbitrary"][i] = disp[1]
        out["displacement_min_residual"][i] = disp[int(np.argmin(resid_a))]
    return out
