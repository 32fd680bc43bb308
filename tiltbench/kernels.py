"""Compiled functions passed to compiled code by name, so that numba can cache the caller.

A numba kernel that calls a function it was handed — an allocator's row solve inside the
shared single-call and batch loops, a vehicle's phase or energy function inside a row solve —
is usually written as a closure over that function, or takes the function as an argument.
Numba caches neither between processes: a closure is keyed by its captured values (a
function pickles with a random identifier) and a function argument is typed by its identity.
So every new process compiled those loops again (2–5 s each).

:class:`Kernel` wraps a module-level numba function; its numba type is named by the
function's module and qualified name, which is the same in every process, and :func:`call`
calls it from compiled code. A kernel that receives a ``Kernel`` instead of a function is
one cacheable function for all of them (``tests/test_kernels.py``).

``call`` is typed and lowered as a direct call of the named function, with no compiled
function of its own between caller and callee: numba re-optimises, for each compiled
function, all the code linked into it, so a wrapper layer cost a solver seconds of its
first, cold compilation (``benchmarks/bench_cold_start.py --cold``; on the PVTOL ``mixer``
9.6 → 6.2 s, ``sqp`` 20.3 → 12.9 s, docs/measurements/cold_start_ab/README.md).

This module imports nothing from the rest of the package, so every layer may use it.
"""

from __future__ import annotations

import importlib
from typing import Any

from numba import types
from numba.core.extending import (
    NativeValue,
    lower_builtin,
    models,
    register_model,
    typeof_impl,
    unbox,
)
from numba.core.typing.templates import AbstractTemplate, infer_global, signature


class KernelType(types.Dummy):
    """The numba type of a :class:`Kernel`: one type per function, named by its path."""

    def __init__(self, path: str) -> None:
        self.path = path
        super().__init__(name=f"Kernel({path})")


register_model(KernelType)(models.OpaqueModel)


def _resolve(path: str) -> Any:
    module, name = path.split(":")
    obj: Any = importlib.import_module(module)
    for part in name.split("."):
        obj = getattr(obj, part)
    return obj


class Kernel:
    """A module-level numba function, passed by name to compiled code.

    Args:
        fn: A numba dispatcher (``@numba.njit``) defined at module level (not in a function),
            so that its path names it in every process.

    Raises:
        ValueError: ``fn`` is not a numba function, or not reachable by its module path.
    """

    __slots__ = ("fn", "path")

    def __init__(self, fn: Any) -> None:
        py = getattr(fn, "py_func", None)
        if py is None:
            raise ValueError(f"fn: expected a numba function, got {fn!r}")
        path = f"{py.__module__}:{py.__qualname__}"
        try:
            found = _resolve(path)
        except (AttributeError, ImportError, ValueError):
            found = None
        if found is not fn:
            raise ValueError(f"fn: {py.__qualname__} is not a module-level function of "
                             f"{py.__module__} (a closure cannot be named in another process)")
        self.fn, self.path = fn, path

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Kernel) and other.fn is self.fn

    def __hash__(self) -> int:
        return hash(self.path)

    def __repr__(self) -> str:
        return f"Kernel({self.path})"

    def __call__(self, *args: Any) -> Any:
        return self.fn(*args)


@typeof_impl.register(Kernel)
def _typeof_kernel(val: Kernel, c: Any) -> KernelType:
    return KernelType(val.path)


@unbox(KernelType)
def _unbox_kernel(typ: KernelType, obj: Any, c: Any) -> NativeValue:
    return NativeValue(c.context.get_dummy_value())


def call(kernel: Kernel, *args: Any) -> Any:
    """``kernel(*args)``; in compiled code, a direct call of the named function."""
    return kernel.fn(*args)


def _named_signature(typing_context: Any, args: tuple) -> tuple[Any, Any]:
    """The named function's numba type and its signature for ``args[1:]``.

    ``args[0]`` is the :class:`KernelType` that names the function.
    """
    fnty = typing_context.resolve_value_type(_resolve(args[0].path))
    return fnty, typing_context.resolve_function_type(fnty, args[1:], {})


@infer_global(call)
class _CallTemplate(AbstractTemplate):
    """Typing of ``call(kernel, *args)``: the named function's signature for ``args``."""

    def generic(self, args: tuple, kws: dict) -> Any:
        if kws or not args or not isinstance(args[0], KernelType):
            return None
        sig = _named_signature(self.context, args)[1]
        return None if sig is None else signature(sig.return_type, *args)


@lower_builtin(call, KernelType, types.VarArg(types.Any))
def _lower_call(context: Any, builder: Any, sig: Any, args: Any) -> Any:
    # a direct call of the named function, no wrapper function between (module docstring)
    fnty, inner = _named_signature(context.typing_context, sig.args)
    return context.get_function(fnty, inner)(builder, args[1:])
