"""Nonlinear SQP allocator (seed 001 eq. 9): against IPOPT, feasibility, halving, budgets."""

from __future__ import annotations

import numpy as np
import pytest
from numba import carray, cfunc, types

from tiltbench.allocators import make_allocator
from tiltbench.allocators.activeset import initial_working_set
from tiltbench.allocators.eq9 import Eq9
from tiltbench.allocators.sqp import FAILED, OPTIMAL, sqp_loop
from tiltbench.eval.local_minima import local_minimum_study
from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.quadplane_profile import sample_table5


@pytest.fixture(scope="module")
def quadplane():
    veh = make_vehicle("quadplane")
    return veh, make_allocator("sqp", veh), make_allocator("sqp", veh, method="ipopt")


def test_equals_ipopt_started_at_the_same_point(quadplane):
    veh, sqp, ipopt = quadplane
    rng = np.random.default_rng(12)
    x, u0 = veh.trim()
    span = veh.upper - veh.lower
    for _ in range(15):
        u = np.clip(u0 + rng.normal(size=12) * 0.08 * span, veh.lower, veh.upper)
        v = veh.pseudo_control(x, u) + rng.uniform(-2, 2, 6)
        a = sqp.allocate(v, u0=u, x=x)
        b = ipopt.allocate(v, u0=u, x=x)
        assert a.status == b.status and a.status in ("optimal", "infeasible_demand")
        np.testing.assert_allclose(a.u / span, b.u / span, atol=1e-6)


def test_every_iterate_is_inside_the_bounds(quadplane):
    veh, sqp, _ = quadplane
    rng = np.random.default_rng(3)
    x, u0, v = sample_table5(veh, rng, 5)
    for i in range(5):
        start = rng.uniform(veh.lower, veh.upper)
        for k in (1, 2, 3, 5, 8):
            capped = make_allocator("sqp", veh, max_iter=k)
            u, _, _ = capped.solve_from(v[i], x[i], u0[i], start)
            assert np.all(u >= veh.lower) and np.all(u <= veh.upper)


def test_iteration_cap_and_time_budget_report_their_status(quadplane):
    veh, _, _ = quadplane
    rng = np.random.default_rng(4)
    x, u0, v = sample_table5(veh, rng, 1)
    res = make_allocator("sqp", veh, max_iter=1).allocate(v[0], u0=u0[0], x=x[0])
    assert res.status == "max_iterations" and res.iterations == 1
    res = make_allocator("sqp", veh, time_budget=1e-9).allocate(v[0], u0=u0[0], x=x[0])
    assert res.status == "time_budget" and res.iterations == 1
    assert np.all(res.u >= veh.lower) and np.all(res.u <= veh.upper)


def test_gauss_newton_reaches_the_same_answer_on_a_mild_problem(quadplane):
    veh, sqp, _ = quadplane
    gn = make_allocator("sqp", veh, method="gauss_newton", max_iter=500)
    x, u0 = veh.trim()
    v = veh.pseudo_control(x, u0) + np.array([0.2, -0.1, -0.3, 0.1, 0.05, -0.02])
    a, b = sqp.allocate(v, u0=u0, x=x), gn.allocate(v, u0=u0, x=x)
    np.testing.assert_allclose(a.achieved, b.achieved, atol=1e-6)
    assert a.iterations < b.iterations


def test_warm_start_previous_uses_the_last_solution(quadplane):
    veh, _, _ = quadplane
    alloc = make_allocator("sqp", veh, warm_start="previous")
    x, u0 = veh.trim()
    v = veh.pseudo_control(x, u0) + np.array([0.5, 0, -0.5, 0, 0.2, 0])
    first = alloc.allocate(v, u0=u0, x=x)
    again = alloc.allocate(v, u0=u0, x=x)
    assert again.iterations <= 2
    np.testing.assert_allclose(again.u, first.u, atol=1e-6 * 850)


# -- the kernel on a synthetic model: f(u) = u (2 actuators, 2 pseudo-controls) ------------

_MODEL_SIGNATURE = types.void(*[types.CPointer(types.float64)] * 4)


@cfunc(_MODEL_SIGNATURE)
def _identity_model(px, pu, pv, pj):
    u, v, jt = carray(pu, 2), carray(pv, 2), carray(pj, (2, 2))
    for i in range(2):
        v[i] = u[i] if u[0] <= 0.5 else np.nan  # no valid evaluation beyond u0 = 0.5
        for j in range(2):
            jt[j, i] = 1.0 if i == j else 0.0


@cfunc(_MODEL_SIGNATURE)
def _zero_curvature(px, pu, pl, po):
    out = carray(po, (2, 2))
    for i in range(2):
        for j in range(2):
            out[i, j] = 0.0


def _run(target, start):
    model = (_identity_model.address, _zero_curvature.address)  # as FastModel.handle
    un = np.array(start, dtype=float)
    lo, hi = -np.ones(2), np.ones(2)
    ws = initial_working_set(np.zeros(2), lo - un, hi - un)
    ones = np.ones(2)
    p = Eq9(model=model, x=np.zeros(1), u0=np.zeros(2), g=ones, h=ones,
            target=np.array(target, float), wv=ones, wd=1e-3 * ones, ud=np.zeros(2), lower=lo,
            upper=hi)
    it, st, cost, _ = sqp_loop(p, un, ws, 60, 1e-12, 1e-14, True, 0, 0.0)
    return un, it, st, cost


def test_step_halving_on_non_finite_evaluations():
    un, it, st, cost = _run([0.9, 0.2], [0.0, 0.0])
    assert st == OPTIMAL and np.isfinite(cost)
    assert un[0] <= 0.5  # never accepted a step into the non-finite region
    assert un[0] > 0.4  # but halved its way up to it
    # the other actuator moved towards its target along the halved steps (every full step
    # still points into the invalid region, so halving gives partial progress only)
    assert 0.0 < un[1] <= 0.2


def test_kernel_reports_a_non_finite_start():
    _, it, st, _ = _run([0.0, 0.0], [0.8, 0.0])
    assert st == FAILED and it == 0


def test_kernel_solves_the_identity_problem_exactly():
    un, it, st, _ = _run([0.3, -0.4], [0.0, 0.0])
    assert st == OPTIMAL and it <= 3
    np.testing.assert_allclose(un, np.array([0.3, -0.4]) / (1 + 1e-6), atol=1e-9)


# -- seed 001 §5 local-minimum study at reduced size --------------------------------------

def test_local_minimum_study_reduced():
    study = local_minimum_study(n_tests=30, n_starts=8, seed=5)
    assert study.fraction_within(0.10) >= 29 / 30
    # the study's u0 costs are the eq. 9 costs of sqp started at u0 on the same Table 5 draws
    veh = make_vehicle("quadplane")
    alloc = make_allocator("sqp", veh)
    x, u0, v = sample_table5(veh, np.random.default_rng(5), 30)
    for i in (0, 7, 29):
        _, cost, _ = alloc.solve_from(v[i], x[i], u0[i], u0[i])
        assert cost == pytest.approx(study.cost_u0[i], rel=1e-9)


@pytest.mark.slow
def test_local_minimum_study_at_the_seeds_criterion():
    """≥ 99 % of u0 starts within 10 % of the best of 30 random starts (seed: 98.6 % of 7000
    tests with 300 starts)."""
    study = local_minimum_study(n_tests=300, n_starts=30, seed=7)
    assert study.fraction_within(0.10) >= 0.99


def test_symmetric_eig_matches_lapack_and_reconstructs():
    """The SQP's own eigen-decomposition against numpy's LAPACK one, indefinite and degenerate
    matrices included."""
    from tiltbench.allocators.linalg import symmetric_eig

    rng = np.random.default_rng(0)
    for n in (1, 2, 3, 6, 12, 20):
        w, q, e = np.empty(n), np.empty((n, n)), np.empty(n)
        for kind in range(4):
            a = rng.normal(size=(n, n))
            a = a + a.T
            if kind == 1:  # repeated eigenvalues
                basis, _ = np.linalg.qr(rng.normal(size=(n, n)))
                a = basis @ np.diag(np.round(rng.normal(size=n), 1)) @ basis.T
            elif kind == 2:  # widely spread scales
                a = np.diag(rng.normal(size=n)) * 1e6 + 1e-3 * a
            elif kind == 3:
                a *= 1e-8
            assert symmetric_eig(a, w, q, e)
            scale = np.abs(np.linalg.eigvalsh(a)).max()
            np.testing.assert_allclose(np.sort(w), np.linalg.eigvalsh(a), rtol=0,
                                       atol=1e-13 * scale)
            np.testing.assert_allclose(q @ np.diag(w) @ q.T, a, rtol=0, atol=1e-13 * scale)
            np.testing.assert_allclose(q.T @ q, np.eye(n), rtol=0, atol=1e-13)


def test_hessian_at_is_the_second_derivative_of_the_eq9_cost(quadplane):
    """``hessian_at`` against central differences of ``cost`` in normalised units."""
    veh, sqp, _ = quadplane
    rng = np.random.default_rng(21)
    x, _ = veh.trim()
    u0 = rng.uniform(veh.lower, veh.upper)
    v = veh.pseudo_control(x, u0) + rng.uniform(-1.0, 1.0, veh.n_v)
    u = np.clip(u0 + 0.1 * (veh.upper - veh.lower) * rng.uniform(-1, 1, veh.n_u),
                veh.lower, veh.upper)
    p = sqp._problem(v, x, u0)
    g = sqp.scale
    h = 1e-4

    def cost(un):
        return sqp.cost(p, un * g)

    un = u / g
    fd = np.empty((veh.n_u, veh.n_u))
    for j in range(veh.n_u):
        for k in range(veh.n_u):
            ej, ek = np.eye(veh.n_u)[j] * h, np.eye(veh.n_u)[k] * h
            fd[j, k] = (cost(un + ej + ek) - cost(un + ej - ek) - cost(un - ej + ek)
                        + cost(un - ej - ek)) / (4 * h * h)
    hes = sqp.hessian_at(v, x, u0, u)
    np.testing.assert_allclose(hes, hes.T)
    np.testing.assert_allclose(hes, fd, rtol=1e-4, atol=1e-6)
    with pytest.raises(ValueError, match="u"):
        sqp.hessian_at(v, x, u0, u[:3])


def _box_draws(veh, n, seed):
    """Actuators anywhere in the box, demands ±20 % of the spread off what they give."""
    rng = np.random.default_rng(seed)
    x, _ = veh.trim()
    u0 = rng.uniform(veh.lower, veh.upper, (n, veh.n_u))
    f0 = np.array([veh.pseudo_control(x, u) for u in u0])
    return x, u0, f0 + rng.uniform(-0.2, 0.2, f0.shape) * f0.std(axis=0)


def test_gauss_newton_first_reaches_newtons_minimum_in_fewer_iterations(quadplane):
    """The default (Gauss–Newton, then the exact Hessian) against the exact Hessian throughout."""
    veh, _, _ = quadplane
    x, u0, v = _box_draws(veh, 12, 5)
    hybrid = make_allocator("sqp", veh, max_iter=1000)
    newton = make_allocator("sqp", veh, max_iter=1000, gauss_newton_iterations=0)
    its, gaps = [], []
    for k in range(len(u0)):
        a = hybrid.allocate(v[k], u0=u0[k], x=x)
        b = newton.allocate(v[k], u0=u0[k], x=x)
        hybrid.reset()
        newton.reset()
        assert a.status in ("optimal", "infeasible_demand")
        its.append((a.iterations, b.iterations))
        c_newton = newton.solve_from(v[k], x, u0[k], u0[k])[1]
        gaps.append((hybrid.solve_from(v[k], x, u0[k], u0[k])[1] - c_newton) / c_newton)
    its = np.array(its)
    assert np.median(its[:, 0]) < 0.8 * np.median(its[:, 1])
    assert abs(np.median(gaps)) < 1e-8  # the same local minimum, as a rule


def test_a_time_budget_carries_the_gauss_newton_phase_between_iterations(quadplane):
    veh, _, _ = quadplane
    x, u0, v = _box_draws(veh, 3, 6)
    plain = make_allocator("sqp", veh)
    budget = make_allocator("sqp", veh, time_budget=1e3)  # one kernel call per iteration
    for k in range(3):
        a = plain.allocate(v[k], u0=u0[k], x=x)
        b = budget.allocate(v[k], u0=u0[k], x=x)
        assert a.iterations == b.iterations and a.status == b.status
        np.testing.assert_array_equal(a.u, b.u)


@pytest.mark.parametrize("opt, value", [("gauss_newton_iterations", -1),
                                        ("gauss_newton_iterations", 2.5),
                                        ("gauss_newton_until", -1e-3)])
def test_gauss_newton_options_are_checked(quadplane, opt, value):
    veh, _, _ = quadplane
    with pytest.raises(ValueError, match=opt):
        make_allocator("sqp", veh, **{opt: value})
