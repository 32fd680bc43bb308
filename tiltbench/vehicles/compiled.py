"""Compiled evaluation of a vehicle's equations: pseudo-control, effectiveness, RK4 steps.

Allocators evaluate ``v = f(x, u)`` and ``B = ∂f/∂u`` at one point many times per control
step. This module takes the vehicle's CasADi graph (built from the one set of equations, see
:mod:`tiltbench.vehicles.base`), generates C code for it with CasADi's code generator,
compiles it once with the system C compiler into a cache folder and calls it through ctypes
(about a microsecond per call instead of tens for a CasADi ``Function`` called from Python).
Without a compiler it falls back to the CasADi ``Function``, with the same results.

The cache folder is ``$TILTBENCH_CACHE`` or ``~/.cache/tiltbench``; files are keyed by a hash
of the generated code, so a parameter change gives a new library.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path
from typing import Any

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from tiltbench.artefacts import atomic_write
from tiltbench.cache import cache_dir
from tiltbench.vehicles.base import Vehicle

_WRAPPER = """
static casadi_real tb_w[{sz_w}];
static casadi_int tb_iw[{sz_iw}];
void tb_eval(const double* x, const double* u, double* v, double* jac) {{
  const casadi_real* arg[{sz_arg}] = {{0}};
  casadi_real* res[{sz_res}] = {{0}};
  arg[0] = x; arg[1] = u; res[0] = v; res[1] = jac;
  tb_model(arg, res, tb_iw, tb_w, 0);
}}
static casadi_real tb_hw[{hsz_w}];
static casadi_int tb_hiw[{hsz_iw}];
void tb_hess(const double* x, const double* u, const double* lam, double* hess) {{
  const casadi_real* arg[{hsz_arg}] = {{0}};
  casadi_real* res[{hsz_res}] = {{0}};
  arg[0] = x; arg[1] = u; arg[2] = lam; res[0] = hess;
  tb_hessian(arg, res, tb_hiw, tb_hw, 0);
}}
"""

_LIBS: dict[str, ctypes.CDLL] = {}
_WARNED: list[str] = []


def _warn_once(message: str) -> None:
    """Warn about the first failed compile of the process (the slow path is then used)."""
    if not _WARNED:
        _WARNED.append(message)
        warnings.warn(message, RuntimeWarning, stacklevel=3)


def _compiler() -> str | None:
    for cc in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cc and shutil.which(cc):
            return cc
    return None


def model_function(vehicle: Vehicle, name: str) -> Any:
    """CasADi ``name(x (n_x,), u (n_u,)) -> (v (n_v,), B (n_v, n_u) dense)``.

    The graph the compiled library and the C exports
    (:mod:`tiltbench.allocators.export_c_neural`) generate code from; ``B`` is column-major
    in generated code (``B[j * n_v + i] = ∂v_i/∂u_j``).
    """
    import casadi as ca

    fn = vehicle.casadi_function("pseudo_control_and_effectiveness")
    x = ca.SX.sym("x", vehicle.n_x)
    u = ca.SX.sym("u", vehicle.n_u)
    v, jac = fn(x, u)
    return ca.Function(name, [x, u], [v, ca.densify(jac)])


def generate_c(functions: list[Any], file_name: str) -> str:
    """C source of CasADi functions from CasADi's code generator (only ``<math.h>``)."""
    import casadi as ca

    with tempfile.TemporaryDirectory() as tmp:
        gen = ca.CodeGenerator(file_name, {"with_header": False})
        for f in functions:
            gen.add(f)
        return Path(gen.generate(tmp + os.sep)).read_text()


def _build_library(vehicle: Vehicle) -> ctypes.CDLL | None:
    import casadi as ca

    if _compiler() is None:
        return None
    dense = model_function(vehicle, "tb_model")
    x = ca.SX.sym("x", vehicle.n_x)
    u = ca.SX.sym("u", vehicle.n_u)
    _, jac = vehicle.casadi_function("pseudo_control_and_effectiveness")(x, u)
    lam = ca.SX.sym("lam", vehicle.n_v)
    # Σ_i λ_i ∇²f_i: the curvature term the exact-Hessian SQP needs
    hess = ca.Function("tb_hessian", [x, u, lam],
                       [ca.densify(ca.jacobian(ca.mtimes(jac.T, lam), u))])
    code = generate_c([dense, hess], "tb_model.c")
    code += _WRAPPER.format(sz_w=max(dense.sz_w(), 1), sz_iw=max(dense.sz_iw(), 1),
                            sz_arg=max(dense.sz_arg(), 2), sz_res=max(dense.sz_res(), 2),
                            hsz_w=max(hess.sz_w(), 1), hsz_iw=max(hess.sz_iw(), 1),
                            hsz_arg=max(hess.sz_arg(), 3), hsz_res=max(hess.sz_res(), 1))
    lib = _compile(code)
    if lib is not None:
        for name in ("tb_eval", "tb_hess"):
            getattr(lib, name).argtypes = [ctypes.c_void_p] * 4
            getattr(lib, name).restype = None
    return lib


def _hessian_function(vehicle: Vehicle) -> Any:
    """CasADi ``(x, u, λ) → Σ λ_i ∇²f_i`` (the uncompiled fallback of ``tb_hess``)."""
    import casadi as ca

    x = ca.SX.sym("x", vehicle.n_x)
    u = ca.SX.sym("u", vehicle.n_u)
    lam = ca.SX.sym("lam", vehicle.n_v)
    _, jac = vehicle.casadi_function("pseudo_control_and_effectiveness")(x, u)
    return ca.Function("hessian", [x, u, lam], [ca.densify(ca.jacobian(ca.mtimes(jac.T, lam), u))])


class FastModel:
    """``(v, B) = f(x, u), ∂f/∂u`` at one point, compiled when a C compiler is available.

    Args:
        vehicle: The vehicle whose pseudo-control is evaluated.
        compiled: ``None`` (compile if possible), ``True`` (require it) or ``False`` (use the
            CasADi ``Function``).

    Attributes:
        compiled: Whether the compiled C library is used.
    """

    def __init__(self, vehicle: Vehicle, compiled: bool | None = None) -> None:
        self.vehicle = vehicle
        self.n_v, self.n_u, self.n_x = vehicle.n_v, vehicle.n_u, vehicle.n_x
        lib = None if compiled is False else _build_library(vehicle)
        if compiled is True and lib is None:
            raise RuntimeError("compiled: no C compiler found to build the model library")
        self._lib = lib
        self.compiled = lib is not None
        self._fn = vehicle.casadi_function("pseudo_control_and_effectiveness")
        self._hess_fn = _hessian_function(vehicle)
        self._v = np.zeros(self.n_v)
        self._jac = np.zeros((self.n_u, self.n_v))  # CasADi is column-major
        self._x = np.zeros(self.n_x)
        self._u = np.zeros(self.n_u)
        # buffer addresses, taken once (``ndarray.ctypes`` costs microseconds per access)
        self._ptrs = tuple(a.ctypes.data for a in (self._x, self._u, self._v, self._jac))
        self.calls = 0
        self._handle: tuple[int, int] | None = None

    @property
    def handle(self) -> tuple[int, int]:
        """``(address of tb_eval, address of tb_hess)``: the model as data for compiled code.

        :func:`model_eval` and :func:`model_hessian` call through it. Without a compiled
        library the addresses are C callbacks into the CasADi ``Function``.
        """
        if self._handle is None:
            if self._lib is not None:
                fns = (self._lib.tb_eval, self._lib.tb_hess)
            else:
                fns = self._callbacks = _python_callbacks(self)  # kept alive with the model
            self._handle = tuple(ctypes.cast(f, ctypes.c_void_p).value or 0 for f in fns)
        return self._handle

    def hessian(self, x: np.ndarray, u: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """``Σ_i λ_i ∂²f_i/∂u²`` at ``(x, u)``, shape ``(n_u, n_u)``."""
        if self._lib is not None:
            self._x[:] = x
            self._u[:] = u
            lam_c = np.ascontiguousarray(lam, dtype=float)
            out = np.zeros((self.n_u, self.n_u))
            self._lib.tb_hess(self._ptrs[0], self._ptrs[1], lam_c.ctypes.data,
                              out.ctypes.data)
            return out
        return np.array(self._hess_fn(x, u, lam))

    def __call__(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pseudo-control ``(n_v,)`` and effectiveness ``(n_v, n_u)`` at ``(x, u)`` (copies)."""
        self.calls += 1
        if self._lib is not None:
            self._x[:] = x
            self._u[:] = u
            self._lib.tb_eval(*self._ptrs)
            return self._v.copy(), self._jac.T.copy()
        v, jac = self._fn(x, u)
        return np.array(v).ravel(), np.array(jac)

    def value(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Pseudo-control only, shape ``(n_v,)``."""
        return self(x, u)[0]


_STEP_WRAPPER = """
/* n rows: x (n, nx) in place, u, ud, udd (n, nu), extra (n, nx); row-major. The rows are
 * independent: from {parallel_from} rows on they are split over the online CPUs (POSIX
 * threads started and joined in the call: nothing persists, so a fork never inherits a
 * thread pool; TILTBENCH_THREADS caps the count). Each row has its own work arrays, so the
 * result does not depend on the thread count. */
#include <stdlib.h>
static void tb_step_row(int i, double* x, const double* u, const double* ud,
                        const double* udd, const double* extra, double dt,
                        const double* wind) {{
  const casadi_real* arg[{sz_arg}] = {{0}};
  casadi_real* res[{sz_res}] = {{0}};
  casadi_real w[{sz_w}];
  casadi_int iw[{sz_iw}];
  double out[{nx}];
  arg[0] = x + i * {nx}; arg[1] = u + i * {nu}; arg[2] = ud + i * {nu};
  arg[3] = udd + i * {nu}; arg[4] = extra + i * {nx}; arg[5] = &dt; arg[6] = wind + i * 3;
  res[0] = out;
  tb_rk4(arg, res, iw, w, 0);
  for (int k = 0; k < {nx}; ++k) x[i * {nx} + k] = out[k];
}}
typedef struct {{
  int lo, hi; double* x; const double *u, *ud, *udd, *extra, *wind; double dt;
}} tb_rows;
static void* tb_run_rows(void* p) {{
  tb_rows* r = (tb_rows*) p;
  for (int i = r->lo; i < r->hi; ++i)
    tb_step_row(i, r->x, r->u, r->ud, r->udd, r->extra, r->dt, r->wind);
  return 0;
}}
#if defined(_WIN32)
static int tb_threads(void) {{ return 1; }}
#else
#include <pthread.h>
#include <unistd.h>
static int tb_threads(void) {{
  long n = sysconf(_SC_NPROCESSORS_ONLN);
  const char* cap = getenv("TILTBENCH_THREADS");
  if (cap && atoi(cap) > 0 && atoi(cap) < n) n = atoi(cap);
  return n < 1 ? 1 : (n > 64 ? 64 : (int) n);
}}
#endif
void tb_step_batch(int n, double* x, const double* u, const double* ud, const double* udd,
                   const double* extra, double dt, const double* wind) {{
  int t = n >= {parallel_from} ? tb_threads() : 1;
  tb_rows rows[64];
  for (int k = 0; k < t; ++k) {{
    rows[k].lo = (int) ((long long) n * k / t); rows[k].hi = (int) ((long long) n * (k + 1) / t);
    rows[k].x = x; rows[k].u = u; rows[k].ud = ud; rows[k].udd = udd; rows[k].extra = extra;
    rows[k].dt = dt; rows[k].wind = wind;
  }}
#if !defined(_WIN32)
  pthread_t th[64];
  int started[64] = {{0}};
  for (int k = 1; k < t; ++k) started[k] = pthread_create(&th[k], 0, tb_run_rows, &rows[k]) == 0;
  tb_run_rows(&rows[0]);
  for (int k = 1; k < t; ++k) {{
    if (started[k]) pthread_join(th[k], 0);
    else tb_run_rows(&rows[k]);  /* no thread: this one does it */
  }}
#else
  for (int k = 0; k < t; ++k) tb_run_rows(&rows[k]);
#endif
}}
"""


_DYN_WRAPPER = """
static casadi_real tb_dsw[{sz_w}];
static casadi_int tb_dsiw[{sz_iw}];
void tb_dyn_eval(const double* x, const double* u, const double* ud, const double* udd,
                 const double* wind, double* out) {{
  const casadi_real* arg[{sz_arg}] = {{0}};
  casadi_real* res[{sz_res}] = {{0}};
  arg[0] = x; arg[1] = u; arg[2] = ud; arg[3] = udd; arg[4] = wind;
  res[0] = out;
  tb_dyn(arg, res, tb_dsiw, tb_dsw, 0);
}}
/* n rows of tb_dyn_eval: x (n, nx), u, ud, udd (n, nu), wind (n, 3), out (n, nx). */
void tb_dyn_batch(int n, const double* x, const double* u, const double* ud,
                  const double* udd, const double* wind, double* out) {{
  for (int i = 0; i < n; ++i)
    tb_dyn_eval(x + i * {nx}, u + i * {nu}, ud + i * {nu}, udd + i * {nu}, wind + i * 3,
                out + i * {nx});
}}
"""


@intrinsic
def call_step_batch(typingctx: Any, address: Any, n: Any, x: Any, u: Any, u_dot: Any,
                    u_ddot: Any, extra: Any, dt: Any, wind: Any) -> Any:
    """Call the compiled ``tb_step_batch`` at ``address`` from numba code.

    ``void tb_step_batch(int n, double* x, const double* u, const double* ud, const double*
    udd, const double* extra, double dt, const double* wind)``: the address and the
    buffers' ``.ctypes.data`` are integers, ``dt`` a float. A kernel that takes the address
    as an argument is one compiled function for every vehicle (a ctypes function object
    costs about a microsecond to pass, an integer nothing), and numba can cache it.
    """
    ints = (address, n, x, u, u_dot, u_ddot, extra)
    if not all(isinstance(t, types.Integer) for t in (*ints, wind)) or \
            not isinstance(dt, types.Float):
        return None
    sig = types.void(*ints, dt, wind)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        ptr = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [ir.IntType(32)] + [ptr] * 5
                               + [ir.DoubleType(), ptr])
        fn = builder.inttoptr(args[0], fnty.as_pointer())
        dt_value = context.cast(builder, args[7], signature.args[7], types.float64)
        builder.call(fn, [builder.trunc(args[1], ir.IntType(32))]
                     + [builder.inttoptr(a, ptr) for a in args[2:7]]
                     + [dt_value, builder.inttoptr(args[8], ptr)])
        return context.get_dummy_value()

    return sig, codegen


@intrinsic
def call_dyn_eval(typingctx: Any, address: Any, x: Any, u: Any, u_dot: Any, u_ddot: Any,
                  wind: Any, out: Any) -> Any:
    """Call the compiled ``tb_dyn_eval`` at ``address`` from numba code.

    ``void tb_dyn_eval(const double* x, const double* u, const double* ud, const double* udd,
    const double* wind, double* out)``: the address and the buffers' ``.ctypes.data`` are
    integers (as :func:`call_step_batch`).
    """
    return _pointer_call((address, x, u, u_dot, u_ddot, wind, out))


def _pointer_call(args: tuple[Any, ...]) -> Any:
    """Typing and code of a call of ``void f(void*, …)`` at ``args[0]`` with ``args[1:]``.

    Every argument an integer (the address, then the buffers' ``.ctypes.data``); None (no
    match) otherwise. Shared by :func:`call_dyn_eval` and :func:`call_model`.
    """
    if not all(isinstance(t, types.Integer) for t in args):
        return None
    n = len(args) - 1

    def codegen(context: Any, builder: Any, signature: Any, values: Any) -> Any:
        ptr = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [ptr] * n)
        fn = builder.inttoptr(values[0], fnty.as_pointer())
        builder.call(fn, [builder.inttoptr(a, ptr) for a in values[1:]])
        return context.get_dummy_value()

    return types.void(*args), codegen


@numba.njit(cache=True)
def _derivative_row(address, x, u, u_dot, u_ddot, wind, out):  # pragma: no cover
    """``out = f(x, u, u̇, ü, wind)`` ``(n_x,)`` through ``tb_dyn_eval`` (float64 inputs)."""
    xc, uc = np.ascontiguousarray(x), np.ascontiguousarray(u)
    dc, ddc = np.ascontiguousarray(u_dot), np.ascontiguousarray(u_ddot)
    wc = np.ascontiguousarray(wind)
    call_dyn_eval(address, xc.ctypes.data, uc.ctypes.data, dc.ctypes.data, ddc.ctypes.data,
                  wc.ctypes.data, out.ctypes.data)


@numba.njit(cache=True)
def _measured_row(address, x, u, u_dot, u_ddot, wind, idx, full, out):  # pragma: no cover
    """``out = f(x, u, u̇, ü, wind)[idx]`` (``full`` ``(n_x,)`` is scratch)."""
    _derivative_row(address, x, u, u_dot, u_ddot, wind, full)
    for k in range(idx.shape[0]):
        out[k] = full[idx[k]]


_F64 = np.dtype(np.float64)


def _plain_rows(shapes: tuple[tuple[int, ...], ...], *arrays: Any) -> bool:
    """Whether every array is a float64 ndarray of its shape (the compiled row's inputs)."""
    for a, shape in zip(arrays, shapes, strict=True):
        if not (type(a) is np.ndarray and a.dtype is _F64 and a.shape == shape):
            return False
    return True


PARALLEL_FROM = 512
"""Batch size from which the compiled RK4 step runs on every CPU (smaller: one thread)."""


def _compile(code: str) -> ctypes.CDLL | None:
    """Compile C code into the cache (keyed by its hash) and load it; None without a compiler.

    Built with ``-pthread`` (the batch stepper's threads); the flags are part of the key.
    """
    cc = _compiler()
    if cc is None:
        return None
    flags = ["-O2"] + (["-pthread"] if os.name != "nt" else [])
    key = hashlib.sha256((" ".join(flags) + "\n" + code).encode()).hexdigest()[:20]
    if key in _LIBS:
        return _LIBS[key]
    out_dir = cache_dir()
    lib_path = out_dir / f"tb_{key}.so"
    if not lib_path.exists():
        try:
            out_dir.mkdir(parents=True, exist_ok=True)
            c_path = out_dir / f"tb_{key}.c"
            atomic_write(c_path, code)
            tmp_lib = out_dir / f"tb_{key}.{os.getpid()}.so"
            subprocess.run([cc, *flags, "-shared", "-fPIC", "-o", str(tmp_lib), str(c_path),
                            "-lm"], check=True, capture_output=True, timeout=120)
            os.replace(tmp_lib, lib_path)  # atomic: parallel builders never see a partial file
        except (OSError, subprocess.SubprocessError) as exc:
            detail = getattr(exc, "stderr", b"") or b""
            _warn_once(f"tiltbench: compiling the model library with {cc} failed ({exc}; "
                       f"{detail.decode(errors='replace')[:200]}); falling back to the "
                       f"uncompiled CasADi path, which gives the same results more slowly")
            return None
    lib = ctypes.CDLL(str(lib_path))
    _LIBS[key] = lib
    return lib


class FastStepper:
    """One RK4 control period of the full dynamics, compiled from the CasADi graph.

    ``step(x, u, u_dot, u_ddot, extra, dt)`` advances a batch in place (actuators held over
    the period, ``extra`` a constant derivative term), in one C call; without a compiler it
    falls back to :func:`rk4_step` in numpy. Both integrate the
    same equations (tested to 1e-12).

    Args:
        vehicle: The vehicle.
        substeps: RK4 steps per period.
    """

    def __init__(self, vehicle: Vehicle, substeps: int = 1) -> None:
        import casadi as ca

        self.vehicle = vehicle
        self.substeps = int(substeps)
        nx, nu = vehicle.n_x, vehicle.n_u
        x = ca.SX.sym("x", nx)
        u = ca.SX.sym("u", nu)
        ud = ca.SX.sym("ud", nu)
        udd = ca.SX.sym("udd", nu)
        extra = ca.SX.sym("extra", nx)
        dt = ca.SX.sym("dt")
        w = ca.SX.sym("wind", 3)  # the air's NED velocity (ignored without WIND_STATE)
        dyn_w = vehicle.casadi_function("dynamics_in_wind")

        def dyn(x_: Any, u_: Any, ud_: Any, udd_: Any) -> Any:
            return dyn_w(x_, u_, ud_, udd_, w)

        h = dt / self.substeps
        xs = x
        for _ in range(self.substeps):
            k1 = dyn(xs, u, ud, udd) + extra
            k2 = dyn(xs + 0.5 * h * k1, u, ud, udd) + extra
            k3 = dyn(xs + 0.5 * h * k2, u, ud, udd) + extra
            k4 = dyn(xs + h * k3, u, ud, udd) + extra
            xs = xs + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        fn = ca.Function("tb_rk4", [x, u, ud, udd, extra, dt, w], [xs])
        deriv = ca.Function("tb_dyn", [x, u, ud, udd, w], [dyn(x, u, ud, udd)])
        code = generate_c([fn, deriv], "tb_rk4.c")
        code += _STEP_WRAPPER.format(sz_w=max(fn.sz_w(), 1), sz_iw=max(fn.sz_iw(), 1),
                                     sz_arg=max(fn.sz_arg(), 7), sz_res=max(fn.sz_res(), 1),
                                     nx=nx, nu=nu, parallel_from=PARALLEL_FROM)
        code += _DYN_WRAPPER.format(sz_w=max(deriv.sz_w(), 1), sz_iw=max(deriv.sz_iw(), 1),
                                    sz_arg=max(deriv.sz_arg(), 5), sz_res=max(deriv.sz_res(), 1),
                                    nx=nx, nu=nu)
        lib = _compile(code)
        self.compiled = lib is not None
        self._address = 0
        if lib is not None:
            self._fn = lib.tb_step_batch
            self._fn.argtypes = [ctypes.c_int] + [ctypes.c_void_p] * 5 + [ctypes.c_double,
                                                                         ctypes.c_void_p]
            self._fn.restype = None
            self._address = ctypes.cast(self._fn, ctypes.c_void_p).value or 0
            self._dyn = lib.tb_dyn_eval
            self._dyn.argtypes = [ctypes.c_void_p] * 6
            self._dyn.restype = None
            self._dyn_batch = lib.tb_dyn_batch
            self._dyn_batch.argtypes = [ctypes.c_int] + [ctypes.c_void_p] * 6
            self._dyn_batch.restype = None
            self._dbufs = [np.zeros(n) for n in (nx, nu, nu, nu, 3, nx)]
            self._dptrs = tuple(a.ctypes.data for a in self._dbufs)
            self._dyn_address = ctypes.cast(self._dyn, ctypes.c_void_p).value or 0
            self._row_shapes = ((nx,), (nu,), (nu,), (nu,))
            self._zero_u, self._zero_w = np.zeros(nu), np.zeros(3)
            self._full = np.empty(nx)
            idx = getattr(vehicle, "MEASURED_STATE", None)
            self._measured_idx = None if idx is None else np.array(list(idx), dtype=np.int64)

    @property
    def step_address(self) -> int:
        """Address of the compiled ``tb_step_batch`` for :func:`call_step_batch` (or 0)."""
        return self._address

    def step(self, x: np.ndarray, u: np.ndarray, u_dot: np.ndarray | None,
             u_ddot: np.ndarray | None, extra: np.ndarray | None, dt: float,
             wind: np.ndarray | None = None) -> np.ndarray:
        """The state after ``dt`` for a batch (``x`` ``(B, n_x)``, the rest ``(B, n_u)``).

        ``wind``: the air's NED velocity over the period, ``(B, 3)`` (None: still air).
        """
        if not self.compiled:
            return rk4_step(self.vehicle, x, u, dt, u_dot, u_ddot, self.substeps, extra, wind)
        b = x.shape[0]
        bufs, ptrs = self._buffers(b)  # persistent, so their addresses are taken once
        np.copyto(bufs[0], x)  # the C loop writes the state in place
        for k, arr in enumerate((u, u_dot, u_ddot, extra, wind), start=1):
            if arr is None:
                if self._dirty[k]:
                    bufs[k].fill(0.0)
                    self._dirty[k] = False
            else:
                np.copyto(bufs[k], arr)
                self._dirty[k] = True
        self._fn(b, *ptrs[:5], float(dt), ptrs[5])
        return bufs[0].copy()

    def derivative(self, x: np.ndarray, u: np.ndarray, u_dot: np.ndarray | None = None,
                   u_ddot: np.ndarray | None = None, wind: np.ndarray | None = None
                   ) -> np.ndarray:
        """The full state derivative ``ẋ = f(x, u, u̇, ü)`` at one point (``(n_x,)``).

        ``wind``: the air's NED velocity ``(3,)`` (None: still air).
        """
        if not self.compiled:
            if wind is not None and self.vehicle.WIND_STATE is not None:
                return np.asarray(self.vehicle.dynamics_in_wind(x, u, u_dot, u_ddot, wind),
                                  dtype=float)
            return np.asarray(self.vehicle.dynamics(x, u, u_dot, u_ddot), dtype=float)
        ud = self._zero_u if u_dot is None else u_dot
        udd = self._zero_u if u_ddot is None else u_ddot
        if wind is None and self._dyn_address and _plain_rows(self._row_shapes, x, u, ud, udd):
            out = np.empty(self.vehicle.n_x)  # float64 rows: one compiled call, no copies
            _derivative_row(self._dyn_address, x, u, ud, udd, self._zero_w, out)
            return out
        b = self._dbufs
        np.copyto(b[0], x)
        np.copyto(b[1], u)
        for k, arr in ((2, u_dot), (3, u_ddot), (4, wind)):
            if arr is None:
                b[k].fill(0.0)
            else:
                np.copyto(b[k], arr)
        self._dyn(*self._dptrs)
        return b[5].copy()

    def derivatives(self, x: np.ndarray, u: np.ndarray, u_dot: np.ndarray | None = None,
                    u_ddot: np.ndarray | None = None, wind: np.ndarray | None = None
                    ) -> np.ndarray:
        """:meth:`derivative` of every row of a batch in one C call, ``(B, n_x)``.

        ``x`` ``(B, n_x)``; ``u``, ``u_dot``, ``u_ddot`` ``(B, n_u)`` (None: zeros); ``wind``
        ``(B, 3)`` (None: still air).
        """
        x = np.ascontiguousarray(x, dtype=float)
        b = x.shape[0]
        if not self.compiled:
            zero = np.zeros_like(np.asarray(u, float))
            return np.array([self.derivative(x[i], u[i], (zero if u_dot is None else u_dot)[i],
                                             (zero if u_ddot is None else u_ddot)[i],
                                             None if wind is None else wind[i])
                             for i in range(b)]).reshape(b, self.vehicle.n_x)
        n_u = self.vehicle.n_u
        ins = [x] + [np.zeros((b, n)) if a is None else np.ascontiguousarray(a, dtype=float)
                     for a, n in ((u, n_u), (u_dot, n_u), (u_ddot, n_u), (wind, 3))]
        out = np.empty_like(x)
        self._dyn_batch(b, *(a.ctypes.data for a in ins), out.ctypes.data)
        return out

    def measured_pseudo_controls(self, x: np.ndarray, u: np.ndarray, u_dot: np.ndarray,
                                 u_ddot: np.ndarray, wind: np.ndarray | None = None
                                 ) -> np.ndarray:
        """:meth:`measured_pseudo_control` of every row of a batch, ``(B, n_v)``."""
        idx = getattr(self.vehicle, "MEASURED_STATE", None)
        if idx is None or not self.compiled:
            return np.array([self.measured_pseudo_control(
                x[i], u[i], u_dot[i], u_ddot[i], None if wind is None else wind[i])
                for i in range(x.shape[0])]).reshape(x.shape[0], -1)
        return self.derivatives(x, u, u_dot, u_ddot, wind)[:, list(idx)]

    def measured_pseudo_control(self, x: np.ndarray, u: np.ndarray, u_dot: np.ndarray,
                                u_ddot: np.ndarray, wind: np.ndarray | None = None
                                ) -> np.ndarray:
        """The vehicle's ``measured_pseudo_control`` (INDI's ``ẏ0``), compiled.

        The state-derivative elements the vehicle names in ``MEASURED_STATE``, from the
        compiled derivative (the vehicle's own method where it names none). In a ``wind``
        ``(3,)`` it is what an IMU measures there: the true acceleration in the moving air.
        """
        idx = getattr(self.vehicle, "MEASURED_STATE", None)
        if idx is not None and self.compiled and wind is None and self._dyn_address and \
                _plain_rows(self._row_shapes, x, u, u_dot, u_ddot):
            out = np.empty(len(idx))  # float64 rows: one compiled call
            _measured_row(self._dyn_address, x, u, u_dot, u_ddot, self._zero_w,
                          self._measured_idx, self._full, out)
            return out
        if idx is not None and (self.compiled or wind is not None):
            return self.derivative(x, u, u_dot, u_ddot, wind)[list(idx)]
        return self.vehicle.measured_pseudo_control(x, u, u_dot, u_ddot)

    def _buffers(self, b: int) -> tuple[list[np.ndarray], tuple[int, ...]]:
        if getattr(self, "_bufs", None) is None or self._bufs[0].shape[0] != b:
            nx, nu = self.vehicle.n_x, self.vehicle.n_u
            self._bufs = [np.zeros((b, n)) for n in (nx, nu, nu, nu, nx, 3)]
            self._ptrs = tuple(a.ctypes.data for a in self._bufs)
            self._dirty = [True] * 6
        return self._bufs, self._ptrs

    def __getstate__(self) -> dict:
        return {"vehicle": self.vehicle, "substeps": self.substeps}

    def __setstate__(self, state: dict) -> None:
        self.__init__(state["vehicle"], state["substeps"])


_MODELS: dict[int, FastModel] = {}


def fast_model(vehicle: Vehicle) -> FastModel:
    """The (cached) :class:`FastModel` of a vehicle instance."""
    key = id(vehicle)
    model = _MODELS.get(key)
    if model is None or model.vehicle is not vehicle:
        model = FastModel(vehicle)
        _MODELS[key] = model
    return model


@intrinsic
def call_model(typingctx: Any, address: Any, a: Any, b: Any, c: Any, d: Any) -> Any:
    """Call a ``void f(double*, double*, double*, double*)`` at ``address`` from numba code.

    ``tb_eval(x, u, v, jac)`` and ``tb_hess(x, u, lam, hess)`` have this signature; the
    address and the buffers' ``.ctypes.data`` are integers. Kernels that receive the address
    as data (:attr:`FastModel.handle`) are one compiled function for every vehicle, which
    numba caches on disk; a function object or an address baked into the code is not.
    """
    return _pointer_call((address, a, b, c, d))


@numba.njit(cache=True)
def model_eval(model, x, u, v, jt):  # pragma: no cover
    """``v = f(x, u)`` ``(n_v,)`` and ``jt = (∂f/∂u)ᵀ`` ``(n_u, n_v)`` for compiled code.

    ``model``: :attr:`FastModel.handle`. Every array C-contiguous float64.
    """
    call_model(model[0], x.ctypes.data, u.ctypes.data, v.ctypes.data, jt.ctypes.data)


@numba.njit(cache=True)
def model_hessian(model, x, u, lam, out):  # pragma: no cover
    """``out = Σ λ_i ∇²f_i(x, u)`` ``(n_u, n_u)`` for compiled code (``model``: the handle)."""
    call_model(model[1], x.ctypes.data, u.ctypes.data, lam.ctypes.data, out.ctypes.data)


_CALLBACK = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                             ctypes.c_void_p)


def _doubles(address: int, n: int) -> np.ndarray:
    """The ``n`` doubles at ``address`` as an array (no copy)."""
    return np.ctypeslib.as_array(ctypes.cast(address, ctypes.POINTER(ctypes.c_double)),
                                 shape=(n,))


def _python_callbacks(model: FastModel) -> tuple[Any, Any]:
    """``tb_eval``/``tb_hess`` as C callbacks into the CasADi ``Function`` (no compiler).

    Compiled kernels then call the same address-taking code on both paths, slower here.
    """
    n_x, n_u, n_v = model.n_x, model.n_u, model.n_v

    def evaluate(px: int, pu: int, pv: int, pj: int) -> None:
        val, jac = model(_doubles(px, n_x).copy(), _doubles(pu, n_u).copy())
        _doubles(pv, n_v)[:] = val
        _doubles(pj, n_u * n_v)[:] = np.asarray(jac).T.ravel()

    def hessian(px: int, pu: int, pl: int, po: int) -> None:
        out = model.hessian(_doubles(px, n_x).copy(), _doubles(pu, n_u).copy(),
                            _doubles(pl, n_v).copy())
        _doubles(po, n_u * n_u)[:] = np.asarray(out).ravel()

    return _CALLBACK(evaluate), _CALLBACK(hessian)


def rk4_step(vehicle: Vehicle, x: np.ndarray, u: np.ndarray, dt: float,
             u_dot: np.ndarray | None = None, u_ddot: np.ndarray | None = None,
             substeps: int = 1, extra: np.ndarray | None = None,
             wind: np.ndarray | None = None) -> np.ndarray:
    """Advance ``x`` by ``dt`` with classical Runge–Kutta, actuators held over the period.

    Args:
        vehicle: Model whose ``dynamics`` is integrated.
        x: State, shape ``(..., n_x)``.
        u: Actuator positions, shape ``(..., n_u)``.
        dt: Period [s].
        u_dot: Actuator rates for the inertial terms, shape ``(..., n_u)``.
        u_ddot: Actuator accelerations, shape ``(..., n_u)``.
        substeps: RK4 steps per period.
        extra: Constant term added to the state derivative over the period (external
            disturbances, e.g. a moment divided by the inertia), shape ``(..., n_x)``.
        wind: The air's NED velocity over the period [m/s], shape ``(..., 3)``
            (:meth:`~tiltbench.vehicles.base.Vehicle.dynamics_in_wind`; None: still air).

    Returns:
        The state after ``dt``, same shape as ``x``.
    """
    h = dt / substeps
    add = 0.0 if extra is None else extra

    u = np.asarray(u, dtype=float)
    if not (np.all(np.isfinite(u)) and u.shape[-1] == vehicle.n_u):
        raise ValueError("u: expected finite actuator positions of shape (..., n_u)")

    def f(xx: np.ndarray) -> np.ndarray:
        return vehicle.dynamics_unchecked(xx, u, u_dot, u_ddot, wind) + add

    for _ in range(substeps):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x
