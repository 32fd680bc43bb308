"""solve_wls against an independent reference: scipy's bounded least squares (BVLS)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from tiltbench.allocators import solve_wls
from tiltbench.allocators.wls import wls_cost

SIZES = [(2, 4), (3, 6), (4, 8), (3, 8), (6, 12), (5, 10), (2, 6), (6, 9)]


def _random_problem(rng: np.random.Generator, n_v: int, n_u: int):
    B = rng.normal(size=(n_v, n_u)) * rng.uniform(0.1, 10, size=(1, n_u))
    lo = -rng.uniform(0.2, 2.0, n_u)
    hi = rng.uniform(0.2, 2.0, n_u)
    W_v = rng.uniform(0.1, 2.0, n_v)
    W_u = rng.uniform(0.1, 3.0, n_u)
    u_d = rng.uniform(lo, hi) * rng.integers(0, 2)
    # demands from within to far outside the attainable set
    v = B @ rng.uniform(lo, hi) * rng.choice([0.5, 1.0, 3.0, 10.0])
    gamma = float(10 ** rng.uniform(0, 6))
    return B, v, lo, hi, W_v, W_u, u_d, gamma


def test_matches_bvls_on_2000_random_problems():
    rng = np.random.default_rng(2024)
    n_saturated = 0
    worst = 0.0
    for i in range(2000):
        n_v, n_u = SIZES[i % len(SIZES)]
        B, v, lo, hi, W_v, W_u, u_d, gamma = _random_problem(rng, n_v, n_u)
        u, info = solve_wls(B, v, lo, hi, W_v=W_v, W_u=W_u, u_d=u_d, gamma=gamma)
        assert info["status"] == "optimal"
        assert np.all(u >= lo) and np.all(u <= hi) and np.all(np.isfinite(u))
        g = np.sqrt(gamma) * W_v
        A = np.vstack([g[:, None] * B, np.diag(W_u)])
        b = np.concatenate([g * v, W_u * u_d])
        ref = lsq_linear(A, b, bounds=(lo, hi), method="bvls", tol=1e-15).x
        c_ours = wls_cost(B, v, u, W_v, W_u, u_d, gamma)
        c_ref = wls_cost(B, v, ref, W_v, W_u, u_d, gamma)
        worst = max(worst, (c_ours - c_ref) / max(c_ref, 1e-300))
        n_saturated += bool(np.any((u <= lo + 1e-12) | (u >= hi - 1e-12)))
    assert worst < 1e-9
    assert n_saturated >= 2000 // 3


def test_warm_start_from_previous_working_set_gives_same_answer_in_fewer_steps():
    rng = np.random.default_rng(7)
    B, v, lo, hi, W_v, W_u, u_d, gamma = _random_problem(rng, 6, 12)
    v = v * 10
    u1, info1 = solve_wls(B, v, lo, hi, W_v=W_v, W_u=W_u, u_d=u_d, gamma=gamma)
    u2, info2 = solve_wls(B, v * 1.001, lo, hi, W_v=W_v, W_u=W_u, u_d=u_d, gamma=gamma, u0=u1,
                          working_set=info1["working_set"])
    u3, info3 = solve_wls(B, v * 1.001, lo, hi, W_v=W_v, W_u=W_u, u_d=u_d, gamma=gamma)
    np.testing.assert_allclose(u2, u3, atol=1e-10)
    assert info1["iterations"] > 1
    assert info2["iterations"] < info3["iterations"]


def test_unconstrained_case_is_the_weighted_least_squares_solution():
    rng = np.random.default_rng(3)
    B = rng.normal(size=(3, 6))
    v = rng.normal(size=3) * 0.01
    u, info = solve_wls(B, v, -np.ones(6) * 100, np.ones(6) * 100, gamma=1e4)
    A = np.vstack([100 * B, np.eye(6)])
    expected = np.linalg.lstsq(A, np.concatenate([100 * v, np.zeros(6)]), rcond=None)[0]
    np.testing.assert_allclose(u, expected, atol=1e-12)
    assert info["iterations"] == 1


def test_rank_deficient_and_zero_weight():
    B = np.array([[1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
    u, info = solve_wls(B, np.array([1.0, 5.0]), -np.ones(3), np.ones(3), W_u=[1, 1, 0])
    assert info["status"] == "optimal"
    np.testing.assert_allclose(B[0] @ u, 1.0, atol=1e-4)


@pytest.mark.parametrize("kwargs, name", [
    ({"B": np.ones(3)}, "B"),
    ({"B": np.full((2, 3), np.nan)}, "B"),
    ({"v": np.ones(3)}, "v"),
    ({"v": np.array([np.nan, 1.0])}, "v"),
    ({"lower": np.ones(3) * 2}, "lower"),
    ({"upper": np.ones(2)}, "upper"),
    ({"W_v": -np.ones(2)}, "W_v"),
    ({"W_u": np.ones((3, 2))}, "W_u"),
    ({"gamma": 0.0}, "gamma"),
    ({"max_iter": 0}, "max_iter"),
    ({"working_set": np.array([2, 0, 0])}, "working_set"),
])
def test_bad_input_names_the_argument(kwargs, name):
    args = {"B": np.ones((2, 3)), "v": np.ones(2), "lower": -np.ones(3), "upper": np.ones(3)}
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        solve_wls(**args)
