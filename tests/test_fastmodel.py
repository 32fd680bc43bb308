"""The compiled model paths and their no-compiler fallbacks give the same answers."""

from __future__ import annotations

import numpy as np
import pytest

from tiltbench.allocators import make_allocator
from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.compiled import FastModel


@pytest.mark.parametrize("name", ["pvtol", "quadplane", "tiltrotor"])
def test_compiled_and_casadi_function_paths_agree(name):
    veh = make_vehicle(name)
    x, u = veh.trim()
    u = np.clip(u + 0.01 * (veh.upper - veh.lower), veh.lower, veh.upper)
    fast, slow = FastModel(veh), FastModel(veh, compiled=False)
    assert fast.compiled and not slow.compiled
    for a, b in zip(fast(x, u), slow(x, u), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13)
    lam = np.linspace(-1.0, 1.0, veh.n_v)
    np.testing.assert_allclose(fast.hessian(x, u, lam), slow.hessian(x, u, lam),
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fast(x, u)[1], veh.effectiveness(x, u), rtol=1e-12, atol=1e-12)


def test_sqp_without_a_compiler_gives_the_same_solution():
    """The fallback (C callbacks into the CasADi Function) solves exactly as the compiled model."""
    veh = make_vehicle("quadplane")
    alloc = make_allocator("sqp", veh)
    x, u0 = veh.trim()
    v = veh.pseudo_control(x, u0) + np.array([0.5, -0.3, -1.0, 0.4, -0.2, 0.1])
    compiled = alloc.allocate(v, u0=u0, x=x)
    slow = make_allocator("sqp", veh)
    slow.model = FastModel(veh, compiled=False)
    slow.__dict__.pop("_fused", None)  # built at construction: rebuilt with the new model
    assert not slow.model.compiled
    fallback = slow.allocate(v, u0=u0, x=x)
    assert fallback.status == compiled.status
    np.testing.assert_allclose(fallback.u, compiled.u, rtol=1e-10, atol=1e-9)


def test_compiled_required_raises_without_a_compiler(monkeypatch):
    import tiltbench.vehicles.compiled as fm

    monkeypatch.setattr(fm, "_compiler", lambda: None)
    with pytest.raises(RuntimeError, match="compiled"):
        fm.FastModel(make_vehicle("pvtol"), compiled=True)
    model = fm.FastModel(make_vehicle("pvtol"))  # falls back to the CasADi Function
    assert not model.compiled
    x, u = model.vehicle.trim()
    np.testing.assert_allclose(model(x, u)[0], model.vehicle.pseudo_control(x, u), atol=1e-13)


@pytest.mark.parametrize("name", ["pvtol", "quadplane", "tiltrotor"])
def test_compiled_derivative_and_measured_acceleration(name):
    from tiltbench.vehicles.compiled import FastStepper

    veh = make_vehicle(name)
    st = FastStepper(veh)
    rng = np.random.default_rng(4)
    x0, u0 = veh.trim()
    for _ in range(5):
        x = x0 + 0.1 * rng.normal(size=veh.n_x)
        u = np.clip(u0 + 0.05 * (veh.upper - veh.lower) * rng.normal(size=veh.n_u), veh.lower,
                    veh.upper)
        ud, udd = rng.normal(size=veh.n_u), rng.normal(size=veh.n_u)
        np.testing.assert_allclose(st.derivative(x, u, ud, udd), veh.dynamics(x, u, ud, udd),
                                   rtol=1e-12, atol=1e-10)
        if name == "quadplane":
            np.testing.assert_allclose(st.measured_pseudo_control(x, u, ud, udd),
                                       veh.measured_pseudo_control(x, u, ud, udd),
                                       rtol=1e-12, atol=1e-10)


def test_a_failed_compile_warns_once_and_falls_back(tmp_path, monkeypatch):
    from tiltbench.vehicles import compiled

    monkeypatch.setenv("CC", "false")  # a compiler that always fails
    monkeypatch.setenv("TILTBENCH_CACHE", str(tmp_path))
    monkeypatch.setattr(compiled, "_WARNED", [])
    veh = make_vehicle("pvtol", arm=(0.20513, 0.20513))  # new equations: nothing cached
    with pytest.warns(RuntimeWarning, match="falling back") as record:
        model = FastModel(veh)
        FastModel(veh.replace(arm=(0.20517, 0.20517)))
    assert not model.compiled
    assert len([w for w in record if "falling back" in str(w.message)]) == 1
    x, u = veh.trim()
    np.testing.assert_allclose(model(x, u)[1], veh.effectiveness(x, u), rtol=1e-12)


def test_an_unknown_solver_status_is_an_error_even_under_python_O():
    from tiltbench.allocators.pinv import PIUAllocator

    class Liar(PIUAllocator):
        name = "liar"

        def _solve(self, p):
            u, it, _, msg = super()._solve(p)
            return u, it, "probably_fine", msg

    veh = make_vehicle("pvtol")
    with pytest.raises(RuntimeError, match="probably_fine"):
        Liar(veh).allocate(np.zeros(2))
