"""Every registered allocator on every vehicle it supports: the contract of DESIGN §4."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_states

from tiltbench.allocators import (
    REGISTRY,
    STATUSES,
    WeightedAllocator,
    available_allocators,
    make_allocator,
)
from tiltbench.vehicles import make_vehicle

VEHICLES = ["pvtol", "quadplane", "tiltrotor", "quadrotor"]
CASES = [(veh, name) for veh in VEHICLES for name in available_allocators(veh)]
# Allocators that trade demand against weights (the infeasible-demand priority test).
WEIGHTED = {"wls", "wls_local", "qp", "sqp"}
LEARNED = {"neural", "neural_refined"}


def _operating_points(veh, rng, n):
    """Trim-like states and actuators near them (the envelope the allocators serve)."""
    if veh.name == "tiltrotor":
        phases = ["vtol", "transition_1", "transition_2", "transition_3", "level"]
        pts = [veh.trim(phases[i % len(phases)]) for i in range(n)]
        return np.array([p[0] for p in pts]), np.array([p[1] for p in pts])
    x0, u0 = veh.trim()
    x = np.tile(x0, (n, 1))
    if veh.name == "quadplane":
        x[:, 6:8] = random_states("quadplane", rng, n)[:, 6:8] * 0.5
    span = veh.upper - veh.lower
    u = np.clip(u0 + rng.normal(size=(n, veh.n_u)) * 0.05 * span, veh.lower, veh.upper)
    return x, u


@pytest.fixture(scope="module")
def allocators():
    cache = {}

    def get(veh_name, name):
        if (veh_name, name) not in cache:
            cache[veh_name, name] = make_allocator(name, make_vehicle(veh_name))
        return cache[veh_name, name]

    return get


@pytest.mark.parametrize("veh_name, name", CASES)
def test_bounded_finite_solution_with_status(allocators, veh_name, name):
    alloc = allocators(veh_name, name)
    veh = alloc.vehicle
    rng = np.random.default_rng(11)
    x, u0 = _operating_points(veh, rng, 12)
    v = veh.pseudo_control(x, u0) + rng.normal(size=(12, veh.n_v)) * 0.5
    v[-1] *= 1e3  # far outside the attainable set
    res = alloc.allocate(v, u0=u0, x=x)
    assert res.u.shape == (12, veh.n_u)
    assert np.all(np.isfinite(res.u))
    assert np.all(res.u >= res.lower) and np.all(res.u <= res.upper)
    assert np.all(res.u >= veh.lower) and np.all(res.u <= veh.upper)
    assert set(res.status) <= set(STATUSES)
    np.testing.assert_allclose(res.achieved, veh.pseudo_control(x, res.u), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(res.residual, res.achieved - v, rtol=1e-12, atol=1e-9)
    # a learned allocator flags a demand outside its training ranges (and falls back to wls)
    assert res.status[-1] in ("infeasible_demand", "saturated", "max_iterations", "out_of_range")
    assert np.any(res.saturated[-1])
    assert np.all(res.solve_time > 0) and np.all(res.iterations >= 1)
    single = alloc.allocate(v[0], u0=u0[0], x=x[0])
    assert isinstance(single.status, str) and single.u.shape == (veh.n_u,)


@pytest.mark.parametrize("veh_name, name", CASES)
def test_rate_bounds_with_dt(allocators, veh_name, name):
    alloc = allocators(veh_name, name)
    veh = alloc.vehicle
    x, u0 = veh.trim("transition_2") if veh_name == "tiltrotor" else veh.trim()
    v = veh.pseudo_control(x, u0) + 0.5 * np.abs(veh.pseudo_control(x, u0)).max() + 1.0
    dt = 0.005
    res = alloc.allocate(v, u0=u0, x=x, dt=dt)
    step = np.abs(res.u - u0)
    assert np.all(step <= veh.rate_limit * dt + 1e-9)


@pytest.mark.parametrize("veh_name, name", CASES)
def test_zero_demand_change_keeps_the_operating_point(veh_name, name):
    """With the desired actuators at the operating point, asking for what the vehicle already
    does must return it. (With the seed's quad-plane ``u_d`` — motors at 100 rad/s — the
    weighted methods trade some acceleration for lower motor speed by design, seed 001 eq. 8.)
    """
    veh = make_vehicle(veh_name)
    x, u0 = veh.trim("level") if veh_name == "tiltrotor" else veh.trim()
    weighted = issubclass(REGISTRY[name], WeightedAllocator)
    alloc = make_allocator(name, veh, **({"u_d": u0} if weighted else {}))
    res = alloc.allocate(veh.pseudo_control(x, u0), u0=u0, x=x)
    if name in LEARNED:
        # a network is approximate by nature: its answer stays within 15 % of the environment's
        # pseudo-control scale (measured: pvtol 0.5 %, quad-plane 2.6 %, tiltrotor 2.6 %)
        from tiltbench.eval.coupling import demand_scale

        scale = 4.0 * np.linalg.norm(demand_scale(make_vehicle(veh_name)))  # the env's pseudo_scale
        assert np.linalg.norm(res.residual) < 0.15 * scale
        return
    assert np.linalg.norm(res.residual) < 1e-6 * (1 + np.linalg.norm(res.demand))


def test_seed_weights_trade_acceleration_for_motor_speed_at_hover():
    veh = make_vehicle("quadplane")
    x, u0 = veh.trim()
    res = make_allocator("wls", veh).allocate(veh.pseudo_control(x, u0), u0=u0, x=x)
    assert np.all(res.u[:4] < u0[:4])  # pulled towards u_d = 100 rad/s
    assert res.residual[2] > 0.1  # at the price of a downward acceleration [m/s²]


@pytest.mark.parametrize("veh_name, name", CASES)
def test_failed_actuator_is_held(allocators, veh_name, name):
    alloc = allocators(veh_name, name)
    veh = alloc.vehicle
    x, u0 = veh.trim("transition_2") if veh_name == "tiltrotor" else veh.trim()
    health = np.ones(veh.n_u)
    failed = veh.n_u - 1
    health[failed] = 0.0
    rng = np.random.default_rng(5)
    v = veh.pseudo_control(x, u0) + rng.normal(size=veh.n_v) * 0.2
    res = alloc.allocate(v, u0=u0, x=x, health=health)
    assert res.u[failed] == pytest.approx(u0[failed], abs=1e-12)
    assert np.all(np.isfinite(res.u))


@pytest.mark.parametrize("veh_name, name", CASES)
def test_rank_deficient_effectiveness(allocators, veh_name, name):
    if veh_name == "quadrotor":
        pytest.skip("the quadrotor's effectiveness is constant and of full rank everywhere")
    alloc = allocators(veh_name, name)
    veh = alloc.vehicle
    x, u0 = veh.trim()
    u0 = u0.copy()
    if veh_name == "pvtol":
        u0[0::2] = 0.0  # no thrust: the tilts have no effect, rank 1
    elif veh_name == "quadplane":
        u0[4:8] = -np.pi / 2  # all rotors forward: the azimuths lose their lift effect
    else:
        u0[2] = 0.0  # no fan thrust and no airspeed: A_b and the elevons do nothing
    jac = veh.effectiveness(x, u0)
    assert np.linalg.matrix_rank(jac, tol=1e-9) < min(veh.n_v, veh.n_u) or \
        np.sum(np.abs(jac).max(axis=0) < 1e-12) > 0
    rng = np.random.default_rng(6)
    res = alloc.allocate(veh.pseudo_control(x, u0) + rng.normal(size=veh.n_v), u0=u0, x=x)
    assert np.all(np.isfinite(res.u))
    assert np.all(res.u >= veh.lower) and np.all(res.u <= veh.upper)
    assert res.status in STATUSES


# Two axes that compete for the same actuators (quad-plane: the motors carry z and pitch;
# tiltrotor: T_n serves roll and yaw; quadrotor: the rotors carry thrust and roll).
COMPETING = {"pvtol": (0, 1), "quadplane": (2, 4), "tiltrotor": (0, 2), "quadrotor": (0, 1)}


@pytest.mark.parametrize("veh_name, name", [c for c in CASES if c[1] in WEIGHTED])
def test_infeasible_demand_meets_higher_priority_axes_first(veh_name, name):
    veh = make_vehicle(veh_name)
    x, u0 = veh.trim("transition_2") if veh_name == "tiltrotor" else veh.trim()
    f0 = veh.pseudo_control(x, u0)
    a0, a1 = COMPETING[veh_name]
    big = np.zeros(veh.n_v)
    big[[a0, a1]] = 50.0 * (np.abs(f0).max() + 1.0)
    results = {}
    for hi_axis in (a0, a1):
        w = np.ones(veh.n_v)
        w[hi_axis] = 100.0
        alloc = make_allocator(name, veh, W_v=w)
        results[hi_axis] = alloc.allocate(f0 + big, u0=u0, x=x)
        assert results[hi_axis].status == "infeasible_demand"
    # the prioritised axis is met better when it is the prioritised one
    err = {k: np.abs(r.residual) for k, r in results.items()}
    assert err[a0][a0] < err[a1][a0]
    assert err[a1][a1] < err[a0][a1]


@pytest.mark.parametrize("veh_name, name", CASES)
def test_bad_input_raises_naming_the_argument(allocators, veh_name, name):
    alloc = allocators(veh_name, name)
    veh = alloc.vehicle
    x, u0 = veh.trim()
    v = veh.pseudo_control(x, u0)
    with pytest.raises(ValueError, match="^v:"):
        alloc.allocate(np.full(veh.n_v, np.nan), u0=u0, x=x)
    with pytest.raises(ValueError, match="^v:"):
        alloc.allocate(np.zeros(veh.n_v + 1), u0=u0, x=x)
    with pytest.raises(ValueError, match="^u0:"):
        alloc.allocate(v, u0=np.zeros(veh.n_u - 1), x=x)
    with pytest.raises(ValueError, match="^x:"):
        alloc.allocate(v, u0=u0, x=np.full(veh.n_x, np.nan))
    with pytest.raises(ValueError, match="lower, upper"):
        alloc.allocate(v, u0=u0, x=x, lower=veh.upper, upper=veh.lower)
    with pytest.raises(ValueError, match="^dt:"):
        alloc.allocate(v, u0=u0, x=x, dt=-1.0)
    with pytest.raises(ValueError, match="^health:"):
        alloc.allocate(v, u0=u0, x=x, health=np.full(veh.n_u, 2.0))
    with pytest.raises(ValueError, match="lower, upper"):
        make_allocator(name, veh, lower=veh.upper, upper=veh.lower)
    with pytest.raises(TypeError, match="not_an_option"):
        make_allocator(name, veh, not_an_option=1)


def test_registry():
    assert set(available_allocators()) >= {"mixer", "piu", "wpi", "svd", "rpi", "wls",
                                           "wls_local", "qp", "sqp", "nullspace", "edms"}
    assert "mixer" not in available_allocators("quadplane")
    with pytest.raises(ValueError, match="name"):
        make_allocator("magic", make_vehicle("pvtol"))
    with pytest.raises(ValueError, match="vehicle"):
        make_allocator("nullspace", make_vehicle("pvtol"))
    with pytest.raises(ValueError, match="hold"):
        make_allocator("wls", make_vehicle("pvtol"), hold=("rotor9",))
    with pytest.raises(ValueError, match="gamma"):
        make_allocator("wls", make_vehicle("pvtol"), gamma=-1.0)
    with pytest.raises(ValueError, match="W_u"):
        make_allocator("wls", make_vehicle("pvtol"), W_u=[1.0, 2.0])


def _bounds_by_definition(lo, hi, u0, rate, dt, health, base):
    """Seed 002 eq. 5 written out: position box ∩ (base ± rate·dt), failed held at u0."""
    a, b = lo.copy(), hi.copy()
    if dt is not None:
        a = np.clip(np.maximum(lo, base - rate * dt), lo, hi)
        b = np.clip(np.minimum(hi, base + rate * dt), lo, hi)
    held = np.clip(u0, a, b)
    failed = health <= 0.0
    return np.where(failed, held, a), np.where(failed, held, b)


def test_compiled_bounds_equal_the_reference_rule():
    """The compiled rate/position/fault box is the rule of seed 002 eq. 5, sample by sample."""
    from tiltbench.allocators.problem import effective_bounds

    rng = np.random.default_rng(0)
    for _ in range(500):
        n = 6
        lo = rng.uniform(-2, 0, n)
        hi = lo + rng.uniform(0, 3, n)
        u0, base = rng.uniform(-3, 3, n), rng.uniform(-3, 3, n)
        rate = rng.uniform(0, 10, n)
        rate[0] = np.inf
        dt = 0.01 if rng.random() < 0.7 else None
        health = rng.choice([0.0, 0.5, 1.0], n)
        want = _bounds_by_definition(lo, hi, u0, rate, dt, health, base)
        got = effective_bounds(lo, hi, u0, rate, dt, health, base)
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])


@pytest.mark.parametrize("dt", ["0.01", True, -0.01, float("nan"), [0.01]])
def test_a_bad_dt_is_a_value_error_naming_it(dt):
    veh = make_vehicle("pvtol")
    alloc = make_allocator("wls", veh)
    x, u0 = veh.trim()
    for v in (np.zeros(2), np.zeros((3, 2))):
        with pytest.raises(ValueError, match="dt"):
            alloc.allocate(v + veh.pseudo_control(x, u0), u0=u0, x=x, dt=dt)
