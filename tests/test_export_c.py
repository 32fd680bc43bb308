"""The ``wls`` allocator exported as C (tiltbench/allocators/export_c.py) equals the Python one."""

from __future__ import annotations

import ctypes
import re
import shutil
import subprocess

import numpy as np
import pytest

from tiltbench.allocators import make_allocator
from tiltbench.allocators.export_c import export_wls_c
from tiltbench.training.sampling import sample
from tiltbench.vehicles import make_vehicle

CC = shutil.which("cc") or shutil.which("gcc")


def _compile(source, tmp_path, symbol):
    lib_path = tmp_path / f"lib{symbol}.so"
    subprocess.run([CC, "-O2", "-std=c99", "-Wall", "-Wextra", "-Werror", "-shared", "-fPIC",
                    "-o", str(lib_path), str(source), "-lm"], check=True, capture_output=True)
    return getattr(ctypes.CDLL(str(lib_path)), symbol)


@pytest.mark.skipif(CC is None, reason="no C compiler")
@pytest.mark.parametrize("vehicle", ["quadplane", "pvtol", "tiltrotor"])
def test_c_wls_equals_python_on_1000_held_out_demands(vehicle, tmp_path):
    veh = make_vehicle(vehicle)
    alloc = make_allocator("wls", veh, hold=())
    header, source = export_wls_c(alloc, tmp_path)
    assert "#include <math.h>" in source.read_text() and "malloc" not in source.read_text()
    fn = _compile(source, tmp_path, "tb_wls")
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
    assert worst < 5e-9, worst  # round-off: 1.07e-9 of travel on the calibrated tiltrotor


@pytest.mark.parametrize("kind,other,bad_name", [("wls", "sqp", "1bad name"),
                                                  ("neural", "wls", "x-y")])
def test_export_refuses_other_allocators_and_bad_names(kind, other, bad_name, tmp_path):
    from tiltbench.allocators.export_c_neural import export_neural_c

    export = {"wls": export_wls_c, "neural": export_neural_c}[kind]
    veh = make_vehicle("pvtol")
    with pytest.raises(ValueError, match="allocator"):
        export(make_allocator(other, veh), tmp_path)
    with pytest.raises(ValueError, match="name"):
        export(make_allocator(kind, veh), tmp_path, name=bad_name)


def test_cli_writes_the_files(tmp_path, capsys):
    from tiltbench.cli import main

    assert main(["export-c", "--vehicle", "quadplane", "--out", str(tmp_path)]) == 0
    assert "wrote" in capsys.readouterr().out
    header = (tmp_path / "tb_wls.h").read_text()
    assert "#define TB_WLS_N_V 6" in header and "#define TB_WLS_N_U 12" in header


@pytest.mark.skipif(CC is None, reason="no C compiler")
@pytest.mark.parametrize("vehicle", ["quadplane", "pvtol", "tiltrotor"])
def test_c_neural_with_projection_equals_python_on_1000_held_out_demands(vehicle, tmp_path):
    from tiltbench.allocators.export_c_neural import export_neural_c

    veh = make_vehicle(vehicle)
    alloc = make_allocator("neural", veh, fallback=None)  # out of range: the network, clipped
    teacher = alloc._weights
    _, source = export_neural_c(alloc, tmp_path)
    text = source.read_text()
    assert "malloc" not in text
    assert not re.search(r"static (double|int|casadi_real|casadi_int) \w+\[", text)  # no state
    assert [line for line in text.splitlines() if line.startswith("#include")] == [
        "#include <math.h>", '#include "tb_neural.h"', "#include <math.h>"]
    fn = _compile(source, tmp_path, "tb_neural")
    ptr = ctypes.POINTER(ctypes.c_double)
    fn.argtypes, fn.restype = [ptr] * 7 + [ctypes.POINTER(ctypes.c_int)], ctypes.c_int
    x, u0, v = sample(veh, np.random.default_rng(2024), 1000)  # draws no model was fitted on
    v[:20] *= 50.0  # far outside the training ranges
    travel = veh.upper - veh.lower
    rng = np.random.default_rng(7)
    names = {0: "approximate", 1: "infeasible_demand", 2: "out_of_range"}
    diff, ratio = [], []
    for i in range(1000):
        health = np.ones(veh.n_u) if i % 2 else rng.choice([0.0, 0.5, 1.0], veh.n_u)
        res = alloc.allocate(v[i], u0=u0[i], x=x[i], dt=veh.control_dt, health=health)
        args = [np.ascontiguousarray(a, dtype=float) for a in
                (x[i], u0[i], res.demand, res.lower, res.upper, health)]
        out, status = np.zeros(veh.n_u), ctypes.c_int(-9)
        steps = fn(*[a.ctypes.data_as(ptr) for a in args], out.ctypes.data_as(ptr),
                   ctypes.byref(status))
        assert names[status.value] == res.status, i
        assert (steps == -1) == (res.status == "out_of_range"), i
        assert np.all(out >= res.lower) and np.all(out <= res.upper), i
        uc = np.clip(u0[i], alloc.lower, alloc.upper)

        def cost(u, uc=uc, health=health, i=i, res=res):  # seed 001 eq. 9, teacher's weights
            r = teacher.W_v * (teacher.model.value(x[i], uc + health * (u - uc)) - res.demand)
            s = teacher.wus * (u - (uc if teacher.u_d is None else teacher.u_d)) / teacher.scale
            return r @ r + s @ s

        diff.append(float(np.max(np.abs(out - res.u) / travel)))
        ratio.append(cost(out) / cost(res.u))
    diff, ratio = np.array(diff), np.array(ratio)
    assert np.quantile(diff, 0.99) < 1e-8, np.quantile(diff, 0.99)
    assert np.median(np.abs(ratio - 1.0)) < 1e-12
    # rounding may end a line search one halving apart: never a worse answer than 1e-6
    assert ratio.max() < 1.0 + 1e-6 and ratio.min() > 1.0 - 1e-3, (ratio.min(), ratio.max())


def test_cli_writes_the_neural_files(tmp_path, capsys):
    from tiltbench.cli import main

    assert main(["export-c", "--vehicle", "pvtol", "--allocator", "neural", "--out",
                 str(tmp_path)]) == 0
    assert "wrote" in capsys.readouterr().out
    assert "#define TB_NEURAL_N_X" in (tmp_path / "tb_neural.h").read_text()
    assert "int tb_neural(" in (tmp_path / "tb_neural.c").read_text()
