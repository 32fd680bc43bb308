"""The ``wls`` allocator exported as C (tiltbench/allocators/export_c.py) equals the Python one."""

from __future__ import annotations

import ctypes
import shutil
import subprocess

import numpy as np
import pytest

from tiltbench.allocators import make_allocator
from tiltbench.allocators.export_c import export_wls_c
from tiltbench.training.sampling import sample
from tiltbench.vehicles import make_vehicle

CC = shutil.which("cc") or shutil.which("gcc")


@pytest.mark.skipif(CC is None, reason="no C compiler")
@pytest.mark.parametrize("vehicle", ["quadplane", "pvtol", "tiltrotor"])
def test_c_wls_equals_python_on_1000_held_out_demands(vehicle, tmp_path):
    veh = make_vehicle(vehicle)
    alloc = make_allocator("wls", veh, hold=())
    header, source = export_wls_c(alloc, tmp_path)
    assert "#include <math.h>" in source.read_text() and "malloc" not in source.read_text()
    lib_path = tmp_path / "libwls.so"
    subprocess.run([CC, "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-shared", "-fPIC",
                    "-o", str(lib_path), str(source), "-lm"], check=True, capture_output=True)
    fn = ctypes.CDLL(str(lib_path)).tb_wls
    ptr = ctypes.POINTER(ctypes.c_double)
    fn.argtypes, fn.restype = [ptr] * 7, ctypes.c_int
    x, u0, v = sample(veh, np.random.default_rng(2024), 1000)  # draws no model was fitted on
    travel = veh.upper - veh.lower
    rng = np.random.default_rng(7)
    worst = 0.0
    for i in range(1000):
        alloc.reset()  # the C function starts cold, as a fresh allocator
        health = np.ones(veh.n_u) if i % 2 else rng.choice([0.0, 0.5, 1.0], veh.n_u)
        res = alloc.allocate(v[i], u0=u0[i], x=x[i], dt=veh.control_dt, health=health)
        uc = np.clip(u0[i], veh.lower, veh.upper)
        f0, jac = alloc.model(x[i], uc)
        args = [np.ascontiguousarray(a, dtype=float) for a in
                (jac.ravel(), res.demand - f0, uc, res.lower, res.upper, health)]
        out = np.zeros(veh.n_u)
        it = fn(*[a.ctypes.data_as(ptr) for a in args], out.ctypes.data_as(ptr))
        assert it > 0, f"draw {i}: not converged"
        worst = max(worst, float(np.max(np.abs(out - res.u) / travel)))
    assert worst < 1e-9, worst


def test_export_refuses_other_allocators_and_bad_names(tmp_path):
    veh = make_vehicle("pvtol")
    with pytest.raises(ValueError, match="allocator"):
        export_wls_c(make_allocator("sqp", veh), tmp_path)
    with pytest.raises(ValueError, match="name"):
        export_wls_c(make_allocator("wls", veh), tmp_path, name="1bad name")


def test_cli_writes_the_files(tmp_path, capsys):
    from tiltbench.cli import main

    assert main(["export-c", "--vehicle", "quadplane", "--out", str(tmp_path)]) == 0
    assert "wrote" in capsys.readouterr().out
    header = (tmp_path / "tb_wls.h").read_text()
    assert "#define TB_WLS_N_V 6" in header and "#define TB_WLS_N_U 12" in header
