"""Compiled functions passed by name (tiltbench.kernels): callable, named, cacheable."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numba
import numpy as np
import pytest

from tiltbench.allocators.rows import affine_row
from tiltbench.kernels import Kernel, KernelType, call


@numba.njit(cache=True)
def _add(a, b):
    return a + b


@numba.njit(cache=True)
def _apply(kernel, a, b):
    return call(kernel, a, b)


def test_a_kernel_is_called_from_python_and_from_compiled_code():
    k = Kernel(_add)
    assert k(2.0, 3.0) == 5.0 == call(k, 2.0, 3.0)
    assert _apply(k, 2.0, 3.0) == 5.0


def test_its_type_is_named_by_the_function_path():
    ty = numba.typeof(Kernel(affine_row))
    assert isinstance(ty, KernelType)
    assert ty.path == "tiltbench.allocators.rows:affine_row"
    assert numba.typeof(Kernel(affine_row)) == ty
    assert Kernel(affine_row) == Kernel(affine_row) != Kernel(_add)


def test_closures_and_plain_functions_are_refused():
    def make():
        @numba.njit
        def inner(a):
            return a

        return inner

    with pytest.raises(ValueError, match="fn: .*not a module-level function"):
        Kernel(make())
    with pytest.raises(ValueError, match="fn: expected a numba function"):
        Kernel(np.sum)


_MODULE = '''
import numba
from tiltbench.kernels import call

@numba.njit(cache=True)
def double(a):
    return 2.0 * a

@numba.njit(cache=True)
def square(a):
    return a * a

@numba.njit(cache=True)
def loop(kernel, xs):
    s = 0.0
    for x in xs:
        s += call(kernel, x)
    return s
'''

_SCRIPT = '''
import json, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
import kmod
from tiltbench.kernels import Kernel
out = [kmod.loop(Kernel(f), np.arange(3.0)) for f in (kmod.double, kmod.square)]
print(json.dumps({"values": out, "hits": len(kmod.loop.stats.cache_hits),
                  "misses": len(kmod.loop.stats.cache_misses)}))
'''


def test_a_loop_over_named_kernels_is_loaded_from_the_cache_in_a_new_process(tmp_path):
    (tmp_path / "kmod.py").write_text(textwrap.dedent(_MODULE))
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    runs = [json.loads(subprocess.run([sys.executable, "-c", _SCRIPT, str(tmp_path)],
                                      env=env, check=True, capture_output=True,
                                      text=True).stdout) for _ in range(2)]
    assert runs[0]["values"] == runs[1]["values"] == [6.0, 5.0]
    assert (runs[0]["hits"], runs[0]["misses"]) == (0, 2)  # compiled for each kernel
    assert (runs[1]["hits"], runs[1]["misses"]) == (2, 0)  # then loaded


_COMPILED = '''
import json
import numba
from numba.core import event
from tiltbench.kernels import Kernel, call

@numba.njit
def triple(a):
    return 3.0 * a

@numba.njit
def outer(kernel, a):
    return call(kernel, a) + 1.0

rec = event.RecordingListener()
event.register("numba:compile", rec)
value = outer(Kernel(triple), 2.0)
names = sorted({ev.data["dispatcher"].py_func.__qualname__ for _, ev in rec.buffer})
print(json.dumps({"value": value, "compiled": names}))
'''


def test_a_named_call_compiles_no_function_between_caller_and_callee(tmp_path):
    # each compiled layer re-optimises all the code linked into it (seconds per solver, cold)
    (tmp_path / "kmod2.py").write_text(textwrap.dedent(_COMPILED))
    out = json.loads(subprocess.run([sys.executable, str(tmp_path / "kmod2.py")],
                                    check=True, capture_output=True, text=True).stdout)
    assert out["value"] == 7.0
    assert out["compiled"] == ["outer", "triple"]


@numba.njit
def _apply_kw(kernel, a, b):
    return call(kernel, a, b=b)


def test_a_named_call_refuses_keywords_and_wrong_arguments():
    with pytest.raises(numba.core.errors.TypingError):
        _apply_kw(Kernel(_add), 1.0, 2.0)
    with pytest.raises(numba.core.errors.TypingError):
        _apply(Kernel(affine_row), 1.0, 2.0)
