"""The demand projection behind ``neural``: its linear algebra, and what it does to the cost."""

from __future__ import annotations

import numpy as np
import pytest

from tiltbench.allocators import make_allocator
from tiltbench.allocators.activeset import active_set_lsq
from tiltbench.allocators.projection import bounded_damped_step, step_work
from tiltbench.training.dataset import eq9_costs, label
from tiltbench.training.distill import TEACHER_OPTIONS
from tiltbench.training.sampling import sample
from tiltbench.vehicles import make_vehicle


def _work(n_v: int, n_u: int, wd: np.ndarray) -> tuple:
    """The step, the state and the work arrays of :func:`bounded_damped_step`."""
    return np.empty(n_u), np.empty(n_u, dtype=np.int64), step_work(n_v, n_u, wd)


@pytest.mark.parametrize("seed", range(20))
def test_bounded_damped_step_is_the_box_least_squares_optimum(seed):
    rng = np.random.default_rng(seed)
    n_v, n_u = 3, 7
    a = rng.normal(size=(n_v, n_u))
    c = rng.normal(size=n_v) * rng.choice([0.1, 3.0])
    wd = rng.uniform(0.05, 0.5, n_u)
    lo, hi = -rng.uniform(0.0, 1.0, n_u), rng.uniform(0.0, 1.0, n_u)
    lo[0] = hi[0] = 0.0  # a held actuator
    step, *work = _work(n_v, n_u, wd)
    bounded_damped_step(a, c, wd, lo, hi, step, *work)
    ref = np.zeros(n_u)
    active_set_lsq(np.vstack([a, np.diag(wd)]), np.concatenate([c, np.zeros(n_u)]), lo, hi,
                   ref, np.zeros(n_u, dtype=np.int64), 100)
    assert np.all(step >= lo - 1e-12) and np.all(step <= hi + 1e-12)
    np.testing.assert_allclose(step, ref, atol=1e-9)


def test_unconstrained_step_is_the_closed_form():
    rng = np.random.default_rng(4)
    a, c, wd = rng.normal(size=(2, 5)), rng.normal(size=2), rng.uniform(0.5, 1.0, 5)
    step, *work = _work(2, 5, wd)
    big = np.full(5, 1e6)
    used = bounded_damped_step(a, c, wd, -big, big, step, *work)
    exact = np.linalg.solve(a.T @ a + np.diag(wd ** 2), a.T @ c)
    assert not used
    np.testing.assert_allclose(step, exact, atol=1e-12)


@pytest.fixture(scope="module")
def quadplane_samples():
    veh = make_vehicle("quadplane")
    x, u0, v = sample(veh, np.random.default_rng(2024), 120)
    return veh, label(veh, x, u0, v, TEACHER_OPTIONS)


def test_projection_removes_the_missed_demand_and_lowers_the_cost(quadplane_samples):
    veh, data = quadplane_samples
    ok = data["teacher_ok"]
    raw = make_allocator("neural", veh, project=0, fallback=None)
    proj = make_allocator("neural", veh, fallback=None)
    args = [(data["target"][i], data["u0"][i], data["x"][i]) for i in range(len(ok))]
    r_raw = [raw.allocate(t, u0=u, x=x) for t, u, x in args]
    r_proj = [proj.allocate(t, u0=u, x=x, dt=veh.control_dt) for t, u, x in args]
    r_free = [proj.allocate(t, u0=u, x=x) for t, u, x in args]
    assert {r.status for r in r_raw} == {"approximate"}
    assert {r.status for r in r_free} <= {"approximate", "infeasible_demand"}
    for r in r_proj:  # rate limits over dt are bounds too
        assert np.all(r.u >= r.lower) and np.all(r.u <= r.upper)
    w_v = proj._weights.W_v  # eq. 9's weights: the missed demand as the cost counts it
    res_raw = np.array([np.sum((w_v * r.residual) ** 2) for r in r_raw])[ok]
    res_free = np.array([np.sum((w_v * r.residual) ** 2) for r in r_free])[ok]
    assert np.median(res_free) < np.median(res_raw) / 100
    teach = make_allocator("sqp", veh, **TEACHER_OPTIONS)
    cost = {k: eq9_costs(teach, data["x"], data["u0"], data["target"],
                         np.array([r.u for r in rs]))[ok] / data["cost"][ok]
            for k, rs in (("raw", r_raw), ("proj", r_free))}
    # the targets on held-out Table 5 draws: median within 1.1x, p95 within 2x
    assert np.median(cost["proj"]) < 1.1 and np.percentile(cost["proj"], 95) < 2.0
    assert np.median(cost["raw"]) > 10 * np.median(cost["proj"])


@pytest.mark.parametrize("name", ["pvtol", "tiltrotor"])
def test_projection_meets_the_cost_targets(name):
    veh = make_vehicle(name)
    x, u0, v = sample(veh, np.random.default_rng(77), 100)
    data = label(veh, x, u0, v, TEACHER_OPTIONS)
    ok = data["teacher_ok"]
    alloc = make_allocator("neural", veh, fallback=None)
    u = np.array([alloc.allocate(v[i], u0=u0[i], x=x[i]).u for i in range(len(v))])
    teach = make_allocator("sqp", veh, **TEACHER_OPTIONS)
    ratio = eq9_costs(teach, x, data["u0"], v, u)[ok] / data["cost"][ok]
    assert np.median(ratio) < 1.1 and np.percentile(ratio, 95) < 2.0


def test_pull_default_and_option_errors():
    assert make_allocator("neural", make_vehicle("tiltrotor"))._pull  # u_d = u0: min change
    assert not make_allocator("neural", make_vehicle("quadplane"))._pull
    veh = make_vehicle("pvtol")
    for opts, name in (({"project": -1}, "project"), ({"project": 1.5}, "project"),
                       ({"rtol": 0.0}, "rtol"), ({"pull": "yes"}, "pull")):
        with pytest.raises(ValueError, match=name):
            make_allocator("neural", veh, **opts)
