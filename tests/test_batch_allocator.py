"""BatchAllocator: one compiled call over the rows of a batch equals single calls per instance."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numba
import numpy as np
import pytest

import tiltbench  # noqa: F401  (registers the environments)
from tiltbench.allocators import make_allocator
from tiltbench.allocators.batch import BatchAllocator
from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.compiled import FastStepper

COMPILED = [("quadplane", "wls"), ("pvtol", "wls"), ("tiltrotor", "wls"), ("quadrotor", "wls"),
            ("pvtol", "svd"), ("quadplane", "neural"), ("pvtol", "neural"),
            ("tiltrotor", "neural"), ("quadplane", "sqp"), ("pvtol", "sqp"),
            ("tiltrotor", "sqp"), ("quadplane", "wls_local"), ("tiltrotor", "wls_local"),
            ("quadplane", "rpi"), ("pvtol", "rpi"), ("tiltrotor", "rpi"),
            ("quadplane", "svd"), ("tiltrotor", "svd"), ("quadrotor", "svd"),
            ("tiltrotor", "nullspace"), ("tiltrotor", "mixer")]
FIELDS = ("u", "achieved", "demand", "residual", "saturated", "lower", "upper", "u_request",
          "iterations")


def _demands(alloc, rng, n, spread):
    """``n`` demands around the trim's pseudo-control, ``spread`` of each channel's authority.

    (No allocate call here: it would move ``alloc``'s warm start.)
    """
    veh = alloc.vehicle
    base = alloc.model.value(*alloc._trim)
    return base + spread * alloc.authority * rng.uniform(-1, 1, (n, veh.n_v))


def _fly_both(name, alg, steps=25, n=5, spread=0.4, seed=0, options=None, **batch_kw):
    """Consecutive calls: singles per instance and the batch on random subsets of the rows."""
    veh = make_vehicle(name)
    options = options or {}
    singles = [make_allocator(alg, veh, **options) for _ in range(n)]
    batch = BatchAllocator([make_allocator(alg, veh, **options) for _ in range(n)], **batch_kw)
    x0, u0 = singles[0]._trim
    rng = np.random.default_rng(seed)
    X = x0 + 0.01 * rng.normal(size=(n, veh.n_x))
    U, P = np.tile(u0, (n, 1)), np.tile(u0, (n, 1))
    seen = set()
    for step in range(steps):
        rows = np.flatnonzero(rng.uniform(size=n) < 0.7)
        if not len(rows):
            continue
        V = _demands(singles[0], rng, len(rows), spread)
        H = np.ones((len(rows), veh.n_u))
        H[:, step % veh.n_u] = 0.0 if step % 3 == 0 else 0.6
        Y = V + 0.05 * singles[0].authority * rng.normal(size=V.shape)
        got = batch.allocate(rows, V, U[rows], X[rows], dt=0.01, health=H, ydot0=Y,
                             u_prev=P[rows])
        for j, i in enumerate(rows):
            want = singles[i].allocate(V[j], u0=U[i], x=X[i], dt=0.01, health=H[j],
                                       ydot0=Y[j], u_prev=P[i])
            for f in FIELDS:
                np.testing.assert_allclose(getattr(got, f)[j], getattr(want, f), rtol=0,
                                           atol=1e-12, err_msg=f"{f}, step {step}, row {i}")
            assert got.status[j] == want.status, (step, i, want.message)
            assert got.message[j] == want.message, (step, i)  # one set of messages
            seen.add(want.status)
        U[rows], P[rows] = got.u, got.u
    return batch, seen


SEEN: set[str] = set()


@pytest.mark.parametrize(("name", "alg"), COMPILED)
def test_compiled_rows_equal_single_calls_warm_starts_included(name, alg):
    batch, seen = _fly_both(name, alg)
    assert batch.compiled
    SEEN.update(seen)


def test_the_comparisons_above_cover_every_judged_status():
    """The statuses the batch judges itself all occurred (and agreed) in the runs above."""
    if len(SEEN) == 0:
        for name, alg in COMPILED:
            SEEN.update(_fly_both(name, alg, steps=8)[1])
    assert {"optimal", "approximate", "infeasible_demand"} <= SEEN, SEEN


def test_a_network_input_outside_its_ranges_falls_back_to_wls_in_both_paths():
    veh = make_vehicle("quadplane")
    singles = [make_allocator("neural", veh) for _ in range(2)]
    batch = BatchAllocator([make_allocator("neural", veh) for _ in range(2)])
    assert batch.compiled
    x0, u0 = singles[0]._trim
    X = np.tile(x0, (2, 1))
    X[1, 6:9] += 60.0  # far outside the trained velocities
    U = np.tile(u0, (2, 1))
    V = np.tile(singles[0].model.value(x0, u0), (2, 1))
    for _ in range(3):
        got = batch.allocate([0, 1], V, U, X, dt=0.01)
        for i in range(2):
            want = singles[i].allocate(V[i], u0=U[i], x=X[i], dt=0.01)
            np.testing.assert_array_equal(got.u[i], want.u)
            assert got.status[i] == want.status
    assert got.status[1] == "out_of_range" and got.status[0] != "out_of_range"


@pytest.mark.parametrize(("name", "alg", "options"), [
    ("quadplane", "sqp", {"warm_start": "previous"}), ("quadplane", "sqp", {"time_budget": 1.0}),
    ("quadplane", "qp", {}), ("tiltrotor", "edms", {})])
def test_allocators_without_a_row_solve_are_called_one_by_one(name, alg, options):
    batch, _ = _fly_both(name, alg, steps=6, n=3, options=options)
    assert not batch.compiled


def test_compiled_false_is_the_same_batch():
    batch, _ = _fly_both("quadplane", "wls", steps=10, compiled=False)
    assert not batch.compiled


def test_differently_configured_instances_are_not_compiled_together():
    veh = make_vehicle("quadplane")
    batch = BatchAllocator([make_allocator("wls", veh), make_allocator("wls", veh, gamma=10.0)])
    assert not batch.compiled
    same = BatchAllocator([make_allocator("wls", veh, gamma=10.0) for _ in range(2)])
    assert same.compiled


def test_reset_forgets_one_instance_warm_start_only():
    veh = make_vehicle("quadplane")
    batch = BatchAllocator([make_allocator("wls", veh) for _ in range(2)])
    a = batch.allocators[0]
    x0, u0 = a._trim
    rng = np.random.default_rng(3)
    V = _demands(a, rng, 2, 1.5)
    X, U = np.tile(x0, (2, 1)), np.tile(u0, (2, 1))
    batch.allocate([0, 1], V, U, X, dt=0.01)
    kept = batch._state.copy()
    assert np.any(kept != 0)
    batch.reset(1)
    assert np.array_equal(batch._state[0], kept[0]) and not np.any(batch._state[1])
    assert batch._init.tolist() == [False, True]
    fresh = make_allocator("wls", veh).allocate(V[0], u0=U[1], x=X[1], dt=0.01)
    again = batch.allocate([1], V[:1], U[1:], X[1:], dt=0.01)
    np.testing.assert_array_equal(again.u[0], fresh.u)


def test_bad_rows_raise_the_single_call_value_error():
    veh = make_vehicle("quadplane")
    batch = BatchAllocator([make_allocator("wls", veh) for _ in range(3)])
    x0, u0 = batch.allocators[0]._trim
    V = np.zeros((3, veh.n_v))
    X, U = np.tile(x0, (3, 1)), np.tile(u0, (3, 1))
    V[2, 1] = np.nan
    with pytest.raises(ValueError, match="^v:"):
        batch.allocate([0, 1, 2], V, U, X, dt=0.01)
    X[1, 0] = np.inf
    with pytest.raises(ValueError, match="^x:"):
        batch.allocate([0, 1], np.zeros((2, veh.n_v)), U[:2], X[:2], dt=0.01)
    with pytest.raises(ValueError, match="^u0:"):
        batch.allocate([0, 1], np.zeros((2, veh.n_v)), U[:1], X[:2], dt=0.01)
    health = np.ones((1, veh.n_u))
    health[0, 3] = 2.0
    with pytest.raises(ValueError, match="health"):
        batch.allocate([0], np.zeros((1, veh.n_v)), U[:1], np.tile(x0, (1, 1)), dt=0.01,
                       health=health)
    with pytest.raises(ValueError, match="allocators"):
        BatchAllocator([])


def test_pickled_batch_continues_identically():
    veh = make_vehicle("quadplane")
    batch = BatchAllocator([make_allocator("wls", veh) for _ in range(2)])
    x0, u0 = batch.allocators[0]._trim
    rng = np.random.default_rng(5)
    X, U = np.tile(x0, (2, 1)), np.tile(u0, (2, 1))
    batch.allocate([0, 1], _demands(batch.allocators[0], rng, 2, 1.0), U, X, dt=0.01)
    copy = pickle.loads(pickle.dumps(batch))
    assert copy.compiled
    V = _demands(batch.allocators[0], rng, 2, 1.0)
    a = batch.allocate([0, 1], V, U, X, dt=0.01)
    b = copy.allocate([0, 1], V, U, X, dt=0.01)
    np.testing.assert_array_equal(a.u, b.u)


@pytest.mark.parametrize(("env_id", "alg"), [("tiltbench/QuadPlane-v0", "wls"),
                                             ("tiltbench/PVTOL-v0", "svd")])
def test_vector_env_pseudo_mode_is_the_same_compiled_or_called_per_instance(env_id, alg):
    runs = []
    for compiled in (True, False):
        vec = gym.make_vec(env_id, num_envs=6, vectorization_mode="vector_entry_point",
                           action_mode="pseudo", allocator=alg)
        core = vec.unwrapped.core
        core.batch_allocator = BatchAllocator(core.allocators, compiled=compiled)
        assert core.batch_allocator.compiled == compiled
        obs, _ = vec.reset(seed=3)
        acts = np.random.default_rng(0).uniform(-1, 1, (60, *vec.action_space.shape))
        trace = [obs]
        for a in acts:  # random actions end episodes: autoresets are inside the comparison
            obs, rew, term, trunc, info = vec.step(a)
            trace += [obs, rew, term, trunc, info["allocator_status"].astype(str)]
        runs.append(trace)
        vec.close()
    for a, b in zip(*runs, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("name", ["quadplane", "tiltrotor", "quadrotor"])
def test_batched_derivatives_equal_the_single_call(name):
    veh = make_vehicle(name)
    st = FastStepper(veh)
    rng = np.random.default_rng(1)
    x0, u0 = veh.trim()
    X = x0 + 0.1 * rng.normal(size=(4, veh.n_x))
    U = u0 + 0.01 * rng.normal(size=(4, veh.n_u))
    UD, UDD = rng.normal(size=(2, 4, veh.n_u))
    got = st.derivatives(X, U, UD, UDD)
    want = np.array([st.derivative(X[i], U[i], UD[i], UDD[i]) for i in range(4)])
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(st.derivatives(X, U), np.array(
        [st.derivative(X[i], U[i]) for i in range(4)]))
    if name == "quadplane":
        np.testing.assert_array_equal(st.measured_pseudo_controls(X, U, UD, UDD), np.array(
            [st.measured_pseudo_control(X[i], U[i], UD[i], UDD[i]) for i in range(4)]))


def _fly_fused_and_python(name, alg, steps=30, spread=0.5, seed=0, **options):
    """The same call sequence through the fused single call and the Python path."""
    veh = make_vehicle(name)
    fused, python = make_allocator(alg, veh, **options), make_allocator(alg, veh, **options)
    python.__dict__["_fused"] = False  # the Python path: prepare kernel, _solve, finish kernel
    rng = np.random.default_rng(seed)
    x0, u0 = fused._trim
    u, prev = u0.copy(), u0.copy()
    seen = set()
    for step in range(steps):
        v = _demands(fused, rng, 1, spread)[0]
        x = x0 + 0.01 * rng.normal(size=veh.n_x)
        kw = {}
        if step % 2:
            kw["health"] = np.where(np.arange(veh.n_u) == step % veh.n_u, 0.5 * (step % 3), 1.0)
        if step % 3:
            kw["ydot0"] = v + 0.05 * fused.authority * rng.normal(size=veh.n_v)
        if step % 4:
            kw["u_prev"], kw["dt"] = prev, 0.01
        got, want = fused.allocate(v, u, x, **kw), python.allocate(v, u, x, **kw)
        assert type(got).__name__ == "PackedResult" and type(want).__name__ != "PackedResult"
        for f in FIELDS:  # wls: bit for bit; svd's P⁺ v sums in another order than numpy,
            # and the network's compiled code, inlined elsewhere, rounds a few ulp apart
            np.testing.assert_allclose(getattr(got, f), getattr(want, f),
                                       rtol=0.0 if alg == "wls" else 1e-12,
                                       atol=0.0 if alg == "wls" else 1e-12,
                                       err_msg=f"{f}, step {step}")
        assert (got.status, got.message) == (want.status, want.message), step
        assert got.solve_time > 0
        seen.add(got.status)
        prev, u = got.u, np.clip(got.u + 0.01 * (veh.upper - veh.lower), veh.lower, veh.upper)
    return seen


@pytest.mark.parametrize(("name", "alg"), COMPILED)
def test_fused_single_call_equals_the_python_path(name, alg):
    SEEN.update(_fly_fused_and_python(name, alg))


def test_fused_single_call_statuses_and_messages_at_the_edges():
    seen = set()
    for name, alg in COMPILED:
        seen |= _fly_fused_and_python(name, alg, spread=4.0, steps=12, seed=1)
    seen |= _fly_fused_and_python("quadplane", "wls", steps=12, max_iter=1)
    seen |= _fly_fused_and_python("quadplane", "neural", steps=6, project=0)
    seen |= _fly_fused_and_python("quadplane", "sqp", steps=6, max_iter=1)
    seen |= _fly_fused_and_python("quadplane", "sqp", steps=6, method="gauss_newton")
    assert {"optimal", "approximate", "infeasible_demand", "max_iterations",
            "saturated"} <= seen, seen


FAST_FORMS = {("quadplane", "wls"), ("quadplane", "sqp"), ("pvtol", "neural"),
              ("tiltrotor", "nullspace"), ("tiltrotor", "mixer"), ("quadrotor", "svd")}


@pytest.mark.parametrize(("name", "alg"), [
    c if c in FAST_FORMS else pytest.param(*c, marks=pytest.mark.slow) for c in COMPILED])
def test_batches_bounds_and_other_types_run_the_compiled_row(name, alg):
    """Every input form of a compiled allocator runs ``fastcall.row``; the Python path agrees.

    Batched demands, bounds for one call and lists go through the same kernel as a plain
    single call (the Python ``_solve`` is never called), and give the Python path's answer:
    a batch as single calls on freshly reset allocators, after which the allocator keeps
    the last row's warm start.
    """
    veh = make_vehicle(name)
    rng = np.random.default_rng(5)
    fused, python = make_allocator(alg, veh), make_allocator(alg, veh)
    python.__dict__["_fused"] = False

    def no_python(p):
        raise AssertionError("the compiled allocator called its Python _solve")

    fused._solve = no_python
    x0, u0 = fused._trim
    exact = alg == "wls"
    V = _demands(fused, rng, 4, 1.5)
    X = x0 + 0.01 * rng.normal(size=(4, veh.n_x))
    H = np.ones(veh.n_u)
    H[1] = 0.5
    lo = np.maximum(veh.lower, u0 - 0.3 * (veh.upper - veh.lower))
    hi = np.minimum(veh.upper, u0 + 0.3 * (veh.upper - veh.lower))
    calls = [((V, u0, X), dict(dt=0.01, health=H, ydot0=V[0])),
             ((V[0].tolist(), list(u0), X[0]), dict(lower=lo, upper=hi)),
             ((V, u0, X), dict(lower=lo, upper=hi, u_prev=u0, dt=0.02)),
             ((V[1], u0.astype(np.float32), X[1]), {}),
             # unpickled arrays (an executor's task): float64 equal to numpy's, not the same
             (pickle.loads(pickle.dumps((V[2], u0, X[2]))), dict(dt=0.01, u_prev=u0))]
    for args, kw in calls:
        got, want = fused.allocate(*args, **kw), python.allocate(*args, **kw)
        for f in FIELDS:
            np.testing.assert_allclose(getattr(got, f), getattr(want, f),
                                       rtol=0.0 if exact else 1e-12,
                                       atol=0.0 if exact else 1e-12, err_msg=f)
        np.testing.assert_array_equal(got.status, want.status)
        np.testing.assert_array_equal(got.message, want.message)
        assert np.all(np.asarray(got.solve_time) > 0)
    # the single call and the batch hand row the same types: one compiled row, not two
    from tiltbench.allocators import fastcall

    kind = numba.typeof(fused.compiled_call().contract)
    single = [sig[1:7] for sig in fastcall.one.signatures if sig[0] == kind]
    batch = [sig[2].types[:6] for sig in fastcall.rows.signatures if sig[0] == kind]
    assert len(single) == len(batch) == 1
    assert [(t.dtype, t.layout) for t in single[0]] == [(t.dtype, t.layout) for t in batch[0]]
    assert {t.ndim for t in single[0]} == {1} and {t.ndim for t in batch[0]} == {2}
    # the warm start after a batch is the last row's: the next single calls agree too
    for _ in range(2):
        got, want = fused.allocate(V[2], u0, X[2]), python.allocate(V[2], u0, X[2])
        np.testing.assert_allclose(got.u, want.u, rtol=0.0 if exact else 1e-12,
                                   atol=0.0 if exact else 1e-12)
        assert got.iterations == want.iterations


def test_fused_single_call_refuses_bad_values_naming_them():
    veh = make_vehicle("quadplane")
    alloc = make_allocator("wls", veh)
    x0, u0 = alloc._trim
    v = alloc.model.value(x0, u0)
    alloc.allocate(v, u0, x0)
    assert alloc.__dict__["_fused"]  # the fused call is in use
    for kw, name in ((dict(v=np.full(veh.n_v, np.nan)), "v"),
                     (dict(x=np.full(veh.n_x, np.inf)), "x"),
                     (dict(health=np.full(veh.n_u, 1.5)), "health"), (dict(dt=-1.0), "dt"),
                     (dict(u_prev=np.full(veh.n_u, np.nan)), "u_prev")):
        args = {"v": v, "u0": u0, "x": x0, **kw}
        with pytest.raises(ValueError, match=f"^{name}"):
            alloc.allocate(args.pop("v"), **args)
    # other types are converted, with the same answer
    a = alloc.allocate(list(v), list(u0), x0.astype(np.float32).astype(float))
    b = make_allocator("wls", veh).allocate(v, u0, x0)
    np.testing.assert_array_equal(a.u, b.u)


def _strided(a):
    """``a`` as a non-contiguous view (every other element of a buffer of twice its size)."""
    buf = np.full((*a.shape[:-1], 2 * a.shape[-1]), -7.0)
    buf[..., ::2] = a
    view = buf[..., ::2]
    assert not view.flags.c_contiguous
    return view


@pytest.mark.parametrize(("name", "alg"), COMPILED)
def test_strided_inputs_give_the_contiguous_answer(name, alg):
    """Views of other arrays (a column of a log, every other element) are read as numbers.

    The compiled kernels pass their inputs' addresses to the model's C code, which reads
    them as contiguous; before this was checked a strided ``x`` gave the quad-plane a
    command 552 rad/s away.
    """
    veh = make_vehicle(name)
    rng = np.random.default_rng(3)
    a, b = make_allocator(alg, veh), make_allocator(alg, veh)
    x0, u0 = a._trim
    for _ in range(3):
        v = _demands(a, rng, 1, 0.3)[0]
        x = x0 + 0.01 * rng.normal(size=veh.n_x)
        h = np.full(veh.n_u, 0.9)
        want = a.allocate(v, u0, x, dt=0.01, health=h, u_prev=u0, ydot0=v)
        got = b.allocate(_strided(v), _strided(u0), _strided(x), dt=0.01, health=_strided(h),
                         u_prev=_strided(u0), ydot0=_strided(v))
        for f in FIELDS:
            np.testing.assert_array_equal(getattr(got, f), getattr(want, f), err_msg=f)
    V = _demands(a, rng, 4, 0.3)
    X = x0 + 0.01 * rng.normal(size=(4, veh.n_x))
    want = make_allocator(alg, veh).allocate(V, np.tile(u0, (4, 1)), X)
    got = make_allocator(alg, veh).allocate(_strided(V), _strided(np.tile(u0, (4, 1))),
                                            _strided(X))
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(got, f), getattr(want, f), err_msg=f)


def test_a_packed_result_pickles_and_compares_like_the_dataclass():
    import dataclasses

    veh = make_vehicle("pvtol")
    alloc = make_allocator("svd", veh)
    x0, u0 = alloc._trim
    res = alloc.allocate(alloc.model.value(x0, u0), u0, x0)
    copy = pickle.loads(pickle.dumps(res))
    fields = dataclasses.asdict(res)
    assert set(fields) == {f.name for f in dataclasses.fields(res)}
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(copy, f), fields[f])
    assert "residual_norm" in repr(res)
    with pytest.raises(AttributeError):
        res.nonexistent  # noqa: B018
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.u = None
