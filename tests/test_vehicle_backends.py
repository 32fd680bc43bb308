"""The equations are written once: numpy, CasADi and torch must agree, and the effectiveness
must be the Jacobian of the pseudo-control."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
import torch
from conftest import random_actuators, random_states

from tiltbench.vehicles import make_vehicle

N = 1000


def _casadi_batch(fn, *args: np.ndarray) -> list[np.ndarray]:
    mapped = fn.map(args[0].shape[0])
    outs = mapped(*[ca.DM(a.T) for a in args])
    outs = outs if isinstance(outs, (list, tuple)) else [outs]
    return [np.array(o) for o in outs]


def _close(a: np.ndarray, b: np.ndarray, tol: float = 1e-9) -> None:
    scale = np.maximum(1.0, np.abs(b))
    assert np.max(np.abs(a - b) / scale) < tol


def test_backends_agree(vehicle):
    rng = np.random.default_rng(1)
    x = random_states(vehicle.name, rng, N)
    u = random_actuators(vehicle, rng, N)
    ud = rng.normal(size=u.shape) * 5
    udd = rng.normal(size=u.shape) * 50

    v_np = vehicle.pseudo_control(x, u)
    j_np = vehicle.effectiveness(x, u)
    d_np = vehicle.dynamics(x, u, ud, udd)
    assert v_np.shape == (N, vehicle.n_v)
    assert j_np.shape == (N, vehicle.n_v, vehicle.n_u)
    assert d_np.shape == (N, vehicle.n_x)

    (v_ca,) = _casadi_batch(vehicle.casadi_function("pseudo_control"), x, u)
    (j_ca,) = _casadi_batch(vehicle.casadi_function("effectiveness"), x, u)
    (d_ca,) = _casadi_batch(vehicle.casadi_function("dynamics"), x, u, ud, udd)
    _close(v_np, v_ca.T)
    _close(j_np, j_ca.T.reshape(N, vehicle.n_u, vehicle.n_v).transpose(0, 2, 1))
    _close(d_np, d_ca.T)

    xt, ut = torch.tensor(x), torch.tensor(u)
    _close(v_np, vehicle.pseudo_control(xt, ut).numpy())
    _close(j_np, vehicle.effectiveness(xt, ut).numpy())
    _close(d_np, vehicle.dynamics(xt, ut, torch.tensor(ud), torch.tensor(udd)).numpy())


def test_single_sample_kinds_round_trip(vehicle):
    x0, u0 = vehicle.trim()
    assert isinstance(vehicle.pseudo_control(ca.DM(x0), ca.DM(u0)), ca.DM)
    sx = ca.SX.sym("u", vehicle.n_u)
    assert isinstance(vehicle.pseudo_control(ca.DM(x0), sx), ca.SX)
    out = vehicle.pseudo_control(torch.tensor(x0), torch.tensor(u0))
    assert isinstance(out, torch.Tensor) and out.shape == (vehicle.n_v,)


def test_torch_pseudo_control_is_differentiable(vehicle):
    x0, u0 = vehicle.trim()
    ut = torch.tensor(u0, requires_grad=True)
    vehicle.pseudo_control(torch.tensor(x0), ut).sum().backward()
    expected = vehicle.effectiveness(x0, u0).sum(axis=0)
    np.testing.assert_allclose(ut.grad.numpy(), expected, rtol=1e-9, atol=1e-12)


def test_effectiveness_matches_central_differences(vehicle):
    rng = np.random.default_rng(2)
    x = random_states(vehicle.name, rng, 50)
    u = random_actuators(vehicle, rng, 50)
    jac = vehicle.effectiveness(x, u)
    span = vehicle.upper - vehicle.lower
    fd = np.empty_like(jac)
    for j in range(vehicle.n_u):
        h = 1e-6 * span[j]
        up, um = u.copy(), u.copy()
        up[:, j] += h
        um[:, j] -= h
        fd[..., j] = (vehicle.pseudo_control(x, up) - vehicle.pseudo_control(x, um)) / (2 * h)
    # relative to the size of each row's effect over the actuator travel
    scale = np.max(np.abs(jac) * span, axis=-1, keepdims=True) / span
    assert np.max(np.abs(jac - fd) / np.maximum(scale, 1e-12)) < 1e-6


def test_pseudo_control_and_effectiveness_in_one_pass(vehicle):
    rng = np.random.default_rng(3)
    x = random_states(vehicle.name, rng, 7)
    u = random_actuators(vehicle, rng, 7)
    v, jac = vehicle.pseudo_control_and_effectiveness(x, u)
    np.testing.assert_allclose(v, vehicle.pseudo_control(x, u), rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(jac, vehicle.effectiveness(x, u), rtol=1e-13, atol=1e-12)


def test_broadcasting_single_state_against_batch(vehicle):
    rng = np.random.default_rng(4)
    x0, _ = vehicle.trim()
    u = random_actuators(vehicle, rng, 5)
    v = vehicle.pseudo_control(x0, u)
    assert v.shape == (5, vehicle.n_v)
    np.testing.assert_allclose(v[2], vehicle.pseudo_control(x0, u[2]))


@pytest.mark.parametrize("arg", ["x", "u"])
def test_bad_shapes_and_nan_name_the_argument(vehicle, arg):
    x0, u0 = vehicle.trim()
    bad_shape = {"x": (np.zeros(vehicle.n_x + 1), u0), "u": (x0, np.zeros(vehicle.n_u - 1))}
    with pytest.raises(ValueError, match=rf"^{arg}:"):
        vehicle.pseudo_control(*bad_shape[arg])
    nan = (x0.copy(), u0.copy())
    nan[0 if arg == "x" else 1][0] = np.nan
    with pytest.raises(ValueError, match=rf"^{arg}: contains NaN"):
        vehicle.effectiveness(*nan)
    with pytest.raises(ValueError, match=rf"^{arg}:"):
        vehicle.dynamics(*nan)


def test_batch_shapes_must_broadcast(vehicle):
    x = np.zeros((3, vehicle.n_x))
    u = np.tile(vehicle.trim()[1], (4, 1))
    with pytest.raises(ValueError, match="x, u"):
        vehicle.pseudo_control(x, u)


@pytest.mark.parametrize("name", ["pvtol", "quadplane", "tiltrotor", "quadrotor"])
def test_unknown_override_is_named(name):
    with pytest.raises(TypeError, match="wingspan_typo"):
        make_vehicle(name, wingspan_typo=1.0)


def test_unknown_vehicle_and_preset():
    with pytest.raises(ValueError, match="name"):
        make_vehicle("helicopter")
    with pytest.raises(ValueError, match="preset"):
        make_vehicle("quadplane", preset="gen9")


def test_invalid_parameter_values():
    with pytest.raises(ValueError, match="mass"):
        make_vehicle("quadplane", mass=-1.0)
    with pytest.raises(ValueError, match="torque_ratio"):
        make_vehicle("pvtol", arm=(0.2, 0.2, 0.2))
    with pytest.raises(ValueError, match="n_rotors"):
        make_vehicle("pvtol", n_rotors=0)


def test_parameters_are_frozen(vehicle):
    with pytest.raises(AttributeError):
        vehicle.params.control_dt = 1.0
