"""The compiled allocation kernels read their constants by name (named tuples), not position."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pytest
from numba.core.errors import TypingError

from tiltbench.allocators import available_allocators, make_allocator
from tiltbench.allocators.fastcall import Contract, Limits
from tiltbench.allocators.wls import WLSParams, _wls_row
from tiltbench.vehicles import make_vehicle


def _named(value: object) -> bool:
    """A named tuple all the way down (arrays, numbers and kernels as leaves)."""
    if isinstance(value, tuple) and not hasattr(value, "_fields"):
        # a plain tuple is a positional record unless it is the model handle or an
        # energy model's argument list (the vehicle's own values, passed on as they are)
        return all(isinstance(v, (int, np.ndarray)) for v in value)
    if hasattr(value, "_fields"):
        return all(_named(getattr(value, f)) for f in value._fields)
    return True


@pytest.mark.parametrize("vehicle", ["pvtol", "quadplane", "tiltrotor", "quadrotor"])
def test_every_row_solve_configuration_is_a_named_tuple(vehicle):
    veh = make_vehicle(vehicle)
    seen = 0
    for name in available_allocators(veh):
        alloc = make_allocator(name, veh)
        row = alloc.row_solver()
        if row is None:
            continue
        seen += 1
        assert hasattr(row[1], "_fields"), f"{name}: its row solve's params are positional"
        assert _named(row[1]), name
        contract = alloc.compiled_call().contract
        assert isinstance(contract, Contract) and isinstance(contract.limits, Limits)
    assert seen >= 5


def test_a_misspelled_field_is_refused_where_it_is_built():
    with pytest.raises(TypeError, match="gama"):
        WLSParams(g=np.ones(2), ud=np.zeros(2), has_ud=False, wv=np.ones(1), wu=np.ones(2),
                  gama=1.0, max_iter=10)


class _Renamed(NamedTuple):
    """``WLSParams`` with ``gamma`` renamed: the kernel must not read it by position."""

    g: np.ndarray
    ud: np.ndarray
    has_ud: bool
    wv: np.ndarray
    wu: np.ndarray
    weight: float
    max_iter: int


def test_a_renamed_field_fails_when_the_kernel_compiles_not_as_a_wrong_number():
    veh = make_vehicle("pvtol")
    alloc = make_allocator("wls", veh)
    good = alloc.row_solver()[1]
    x, u0 = veh.trim()
    f0, jac = (np.asarray(a, dtype=float) for a in alloc.model(x, u0))
    args = (np.ascontiguousarray(jac), f0.copy(), f0, alloc.lower.copy(), alloc.upper.copy(),
            u0.copy(), np.ones(veh.n_u), x, np.zeros(veh.n_u, dtype=np.int64), True)
    u, it, code, _ = _wls_row(*args, good)
    assert np.all(np.isfinite(u)) and it >= 1
    renamed = _Renamed(*good)  # the same values in the same order, one name changed
    with pytest.raises(TypingError, match="gamma"):
        _wls_row(*args, renamed)
