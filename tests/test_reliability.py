"""Issue 15: honest statuses, validated inputs and model files, atomic artefacts.

Each test here failed on main before the fix it checks (c3878d9 / 712311f).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import tiltbench  # noqa: F401
from tiltbench.allocators import available_allocators, make_allocator
from tiltbench.allocators.neural import load_model, model_files, shipped_model_path
from tiltbench.artefacts import atomic_write, atomic_write_with, sha256, write_file_set
from tiltbench.eval import fuzz
from tiltbench.vehicles import make_vehicle

VEHICLES = ["pvtol", "quadplane", "tiltrotor", "quadrotor"]
CASES = [(veh, name) for veh in VEHICLES for name in available_allocators(veh)]
SOLVED = {"optimal"}


def _honest(alloc, res) -> None:
    """``optimal`` only when the nonlinear residual is within the allocator's tolerance.

    A solver of the nonlinear problem (``sqp``, the learned ones) may leave a residual its
    weights choose, but only while some actuator is free and off its bounds.
    """
    st = np.atleast_1d(res.status)
    r = np.atleast_2d(res.residual)
    free = np.atleast_2d((res.upper > res.lower) & ~res.saturated)
    for s, row, f in zip(st, r, free, strict=True):
        if s in SOLVED and not np.all(np.abs(row) <= alloc.residual_tolerance()):
            assert alloc.NONLINEAR and f.any(), (s, row, alloc.residual_tolerance())


@pytest.mark.parametrize("veh_name, name", CASES)
def test_nothing_can_move_is_not_optimal(veh_name, name):
    """Every actuator failed and a demand unmet: never ``optimal`` (28 of 34 pairs were)."""
    alloc = fuzz.allocator(veh_name, name)  # one cached allocator per pair
    veh = alloc.vehicle
    x0, u0 = veh.trim()
    rng = np.random.default_rng(2)
    for _ in range(5):
        v = veh.pseudo_control(x0, u0) + rng.normal(size=veh.n_v) * 0.05 * alloc.authority
        res = alloc.allocate(v, u0=u0, x=x0, health=np.zeros(veh.n_u))
        np.testing.assert_array_equal(res.u, u0)
        if np.any(np.abs(res.residual) > alloc.residual_tolerance()):
            assert res.status != "optimal", res.message
        _honest(alloc, res)


@pytest.mark.parametrize("veh_name, name", CASES)
def test_huge_and_stuck_demands_have_honest_status(veh_name, name):
    """Huge demands, and one actuator stuck at a bound: the status follows the residual."""
    alloc = fuzz.allocator(veh_name, name)  # one cached allocator per pair
    veh = alloc.vehicle
    x0, u0 = veh.trim()
    rng = np.random.default_rng(3)
    f0 = veh.pseudo_control(x0, u0)
    span = alloc.authority
    v = f0 + rng.normal(size=(6, veh.n_v)) * span * np.array([[0.1], [0.3], [1], [3], [10],
                                                               [100]])
    _honest(alloc, alloc.allocate(v, u0=np.tile(u0, (6, 1)), x=np.tile(x0, (6, 1))))
    for j in range(veh.n_u):
        u = u0.copy()
        u[j] = veh.upper[j] if j % 2 else veh.lower[j]
        h = np.ones(veh.n_u)
        h[j] = 0.0
        res = alloc.allocate(f0 + rng.normal(size=veh.n_v) * 0.2 * span, u0=u, x=x0, health=h)
        assert res.u[j] == u[j]
        _honest(alloc, res)


def test_pvtol_svd_example_of_the_issue():
    alloc = make_allocator("svd", make_vehicle("pvtol"))
    res = alloc.allocate([-0.033, -0.025], health=np.zeros(4))
    assert res.status == "infeasible_demand"
    assert "no free actuator" in res.message
    np.testing.assert_allclose(np.abs(res.residual), [0.033, 0.025], rtol=1e-6)


def test_linear_model_met_but_not_the_aircraft_is_approximate():
    """The mixer is a fixed linear map: where it misses, it says so."""
    veh = make_vehicle("pvtol")
    alloc = make_allocator("mixer", veh)
    res = alloc.allocate([-0.033, -0.025])
    assert np.any(np.abs(res.residual) > alloc.residual_tolerance())
    assert res.status == "approximate" and "nonlinear residual" in res.message


# -- input validation --------------------------------------------------------------------
@pytest.mark.parametrize("kw, arg", [
    ({"v": "0.1"}, "v"), ({"v": ["a", "b"]}, "v"), ({"v": [1j, 0]}, "v"),
    ({"v": np.zeros((0, 2))}, "v"), ({"u0": "abc"}, "u0"), ({"x": ["x"] * 6}, "x"),
    ({"dt": "0.01"}, "dt"), ({"health": [True] * 4}, "health"),
    ({"v": np.array([0.01, 0.0], dtype=complex)}, "v"),
])
def test_malformed_inputs_name_the_argument(kw, arg):
    alloc = make_allocator("wls", make_vehicle("pvtol"))
    args = {"v": [0.01, 0.0], **kw}
    with pytest.raises(ValueError, match=rf"^{arg}:"):
        alloc.allocate(**args)


@pytest.mark.parametrize("name, options, arg", [
    ("wls", {"max_iter": float("nan")}, "max_iter"), ("wls", {"max_iter": 2.5}, "max_iter"),
    ("wls", {"hold": float("nan")}, "hold"), ("wls", {"hold": [1, 2]}, "hold"),
    ("sqp", {"max_iter": "10"}, "max_iter"), ("sqp", {"xtol": float("nan")}, "xtol"),
    ("sqp", {"time_budget": -1}, "time_budget"), ("qp", {"eps": True}, "eps"),
    ("neural", {"fallback": "bogus"}, "fallback"), ("neural", {"fallback": "neural"},
                                                    "fallback"),
    ("wls", {"gamma": "1e3"}, "gamma"), ("svd", {"refine_steps": -1}, "refine_steps"),
])
def test_bad_options_name_the_option(name, options, arg):
    with pytest.raises(ValueError, match=rf"^{arg}:"):
        make_allocator(name, make_vehicle("pvtol"), **options)


def test_qp_reset_forgets_the_warm_start():
    """After ``reset()`` the answers are those of a fresh allocator, bit for bit."""
    veh = make_vehicle("quadplane")
    rng = np.random.default_rng(0)
    x0, u0 = veh.trim()
    demands = veh.pseudo_control(x0, u0) + rng.normal(size=(20, veh.n_v))
    fresh = make_allocator("qp", veh)
    first = fresh.allocate(demands[0], u0=u0, x=x0).u
    used = make_allocator("qp", veh)
    for d in demands[1:]:
        used.allocate(d, u0=u0, x=x0)
    used.reset()
    np.testing.assert_array_equal(used.allocate(demands[0], u0=u0, x=x0).u, first)


@pytest.mark.parametrize("name", ["wls", "sqp", "piu", "qp"])
def test_batched_equals_single(name):
    """Batch and single calls evaluate the model alike (they mirrored up to 850 rad/s)."""
    veh = make_vehicle("quadplane")
    alloc = make_allocator(name, veh)
    rng = np.random.default_rng(4)
    x0, u0 = veh.trim()
    v = veh.pseudo_control(x0, u0) + rng.normal(size=(8, veh.n_v)) * 3
    v[-2:] *= 50  # far outside the attainable set
    batch = alloc.allocate(v, u0=np.tile(u0, (8, 1)), x=np.tile(x0, (8, 1)))
    for i in range(8):
        alloc.reset()
        one = alloc.allocate(v[i], u0=u0, x=x0)
        np.testing.assert_allclose(batch.u[i], one.u, rtol=0, atol=1e-9)
        assert batch.status[i] == one.status


def test_first_python_solve_warms_up_on_a_twin():
    """Construction compiles nothing; the first Python-path solve warms up once, on a twin.

    The twin keeps this allocator's warm start untouched: the same calls give the same
    answers whether the warm-up ran first or had run before.
    """
    from tiltbench.allocators import base

    veh = make_vehicle("pvtol")
    x0, u0 = veh.trim()
    v = np.asarray(veh.pseudo_control(x0, u0)) + np.array([0.3, -0.2, 0.1, 0.0])[:veh.n_v]
    calls = []
    orig = base.Allocator.warm_up
    try:
        base.Allocator.warm_up = lambda self: (calls.append(1), orig(self))
        alloc = make_allocator("sqp", veh, warm_start="previous", max_iter=7)
        assert calls == []  # nothing at construction
        assert alloc._prev is None
        first = [alloc.allocate(v * s, u0=u0, x=x0, lower=veh.lower).u for s in (1.0, 1.1)]
        assert calls == [1]  # once per instance, before the first solve's clock
        key = (type(alloc), veh.name, veh.params_hash(), repr(alloc.options))
        assert key in base._WARM
        again = make_allocator("sqp", veh, warm_start="previous", max_iter=7)
        second = [again.allocate(v * s, u0=u0, x=x0, lower=veh.lower).u for s in (1.0, 1.1)]
        assert calls == [1, 1]  # the second instance checks, finds it compiled
    finally:
        base.Allocator.warm_up = orig
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)
    assert alloc._prev is not None and np.array_equal(alloc._prev, first[1])


# -- environments --------------------------------------------------------------------------
def test_vector_env_refuses_step_before_reset():
    vec = gym.make_vec("tiltbench/PVTOL-v0", num_envs=2, vectorization_mode="vector_entry_point",
                       action_mode="actuator")
    with pytest.raises(RuntimeError, match="reset"):
        vec.step(np.zeros((2, 4)))


def test_complex_actions_refused():
    env = gym.make("tiltbench/PVTOL-v0", action_mode="actuator")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.array([1j, 0, 0, 0]))


# -- model files -----------------------------------------------------------------------------
def _copy_model(tmp_path: Path, vehicle: str = "quadplane") -> Path:
    """The shipped model's manifest as ``m.json`` and the files it names, in ``tmp_path``."""
    src = shipped_model_path(vehicle)
    meta = json.loads(src.read_text())
    for p, _ in model_files(src, meta).values():
        shutil.copy(p, tmp_path / p.name)
    shutil.copy(src, tmp_path / "m.json")
    return tmp_path / "m.json"


def _edit(path: Path, **changes) -> None:
    meta = json.loads(path.read_text())
    for k, v in changes.items():
        if v is KeyError:
            meta.pop(k)
        else:
            meta[k] = v(meta[k]) if callable(v) else v
    path.write_text(json.dumps(meta))


@pytest.mark.parametrize("changes, message", [
    ({"input_std": KeyError}, "lacks 'input_std'"),
    ({"n_layers": 1}, "n_layers"),
    ({"n_layers": 7}, "n_layers"),
    ({"mid": lambda m: m[:-1]}, "'mid' has"),
    ({"input_min": lambda m: [float("nan")] + m[1:]}, "'input_min'"),
    ({"input_std": lambda m: [0.0] + m[1:]}, "'input_std' must be positive"),
    ({"state_features": lambda f: [99]}, "state_features"),
    ({"state_features": lambda f: [-1]}, "state_features"),
    ({"held": lambda h: [40]}, "held"),
    ({"held": lambda h: [1.5]}, "held"),
    ({"half": lambda m: [-1.0] + m[1:]}, "'half' must be positive"),
    ({"actuators": lambda a: a[:-1]}, "actuators"),
    ({"files": "x"}, "files"),
])
def test_invalid_model_fields_raise(tmp_path, changes, message):
    """Every field is checked: none of these loads, none crashes the numba kernel."""
    path = _copy_model(tmp_path)
    _edit(path, **changes)
    veh = make_vehicle("quadplane")
    with pytest.raises(ValueError, match=message):
        load_model(path, veh)
    with pytest.raises(ValueError, match=message):
        make_allocator("neural", veh, model=str(path))


@pytest.mark.parametrize("suffix", [".pt", ".onnx", ".onnx.data", ".npz"])
def test_corrupt_companion_files_raise(tmp_path, suffix):
    path = _copy_model(tmp_path)
    f = model_files(path, json.loads(path.read_text()))[suffix[1:]][0]
    f.write_bytes(f.read_bytes()[:-10] + b"0123456789")
    with pytest.raises(ValueError, match="corrupted or truncated"):
        load_model(path, make_vehicle("quadplane"))


def test_shipped_models_validate():
    for veh in ("pvtol", "quadplane", "tiltrotor"):
        rt = load_model(shipped_model_path(veh), make_vehicle(veh))
        assert set(json.loads(shipped_model_path(veh).read_text())["files"]) >= {"npz", "pt"}
        assert rt.weights[-1].shape[1] == make_vehicle(veh).n_u


# -- artefact writes ------------------------------------------------------------------------
def test_atomic_write_keeps_the_old_file_on_failure(tmp_path):
    target = tmp_path / "a.json"
    atomic_write(target, "old")

    def crash(tmp):
        Path(tmp).write_text("half")
        raise OSError("disk full")

    with pytest.raises(OSError):
        atomic_write_with(target, crash)
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]  # no temporary left


def test_file_set_is_replaced_as_one_unit(tmp_path):
    """A crash while writing a new version leaves the previous one loadable."""
    manifest = tmp_path / "model.json"

    def npz(value):
        def write(p):
            with open(p, "wb") as f:
                np.savez(f, w=np.full(3, value))
        return write

    write_file_set(manifest, {"npz": npz(1.0), "pt": lambda p: p.write_bytes(b"one")},
                   {"version": 1}, "aaaa")

    def crash(p):
        p.write_bytes(b"partial")
        raise OSError("killed")

    with pytest.raises(OSError):
        write_file_set(manifest, {"npz": npz(2.0), "pt": crash}, {"version": 2}, "bbbb")
    meta = json.loads(manifest.read_text())
    assert meta["version"] == 1
    entry = meta["files"]["npz"]
    assert sha256(tmp_path / entry["name"]) == entry["sha256"]
    with np.load(tmp_path / entry["name"]) as f:
        assert f["w"][0] == 1.0
    write_file_set(manifest, {"npz": npz(3.0), "pt": lambda p: p.write_bytes(b"three")},
                   {"version": 3}, "cccc")
    meta = json.loads(manifest.read_text())
    assert meta["version"] == 3
    names = sorted(p.name for p in tmp_path.iterdir())
    assert "model.aaaa.npz" not in names and "model.cccc.npz" in names  # old version removed


@pytest.mark.parametrize("name", ["piu", "wpi", "rpi"])
def test_pseudo_inverse_without_authority_is_finite(name):
    """Healthy actuators with no effect (found by benchmarks/fuzz.py): the Gram matrix is
    zero; the answer was NaN ('failed'), now the desired point, honestly unmet."""
    veh = make_vehicle("tiltrotor")
    x0, _ = veh.trim()
    u0 = np.array([67.27309656, 0.0, 8.6328, 0.0, -0.14558285, 0.0])
    res = make_allocator(name, veh).allocate(
        np.array([-0.06226511, -3.47606365, 0.0095573]), u0=u0, x=x0, dt=0.005,
        health=np.array([0.5, 0, 0, 0, 0, 0.5]))
    assert res.status != "failed" and np.all(np.isfinite(res.u))
    assert res.status in ("infeasible_demand", "saturated", "approximate")


@pytest.mark.parametrize("n", [3, 4, 6])
@pytest.mark.slow
def test_static_svd_with_more_rotors_meets_small_demands(n):
    """Found by examples/custom_pvtol.py: with n > 2 rotors the static design's fit had many
    exact solutions and picked one far from the trim (6 rotors: saturated, 0.75 N m missed)."""
    veh = make_vehicle("pvtol", n_rotors=n)
    x0, u0 = veh.trim()
    alloc = make_allocator("svd", veh, mode="static")
    for v in ([0.05, 0.02], [-0.03, 0.01], [0.0, -0.02]):
        res = alloc.allocate(np.array(v), u0=u0, x=x0)
        assert res.status == "optimal", (v, res.status, res.residual)
        assert np.all(np.abs(res.residual) <= alloc.residual_tolerance())
