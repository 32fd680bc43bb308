"""Op namespaces that let one set of vehicle equations run on numpy, CasADi and torch.

Vehicle equations are written against ``ops`` (an :class:`Ops` instance) and work on lists of
per-element *components*: ``xs = ops.split(x)`` gives ``[x_0, x_1, …]`` and ``ops.stack`` puts a
list of components back together along the last axis. For numpy and torch a component has the
batch shape ``(...)``; for CasADi it is a scalar expression. That is all the equations need:
``+ - * / **`` and the functions below.

``backend_of(*arrays)`` picks the namespace from the argument types (CasADi before torch before
numpy), so ``vehicle.pseudo_control(x, u)`` returns the kind it was given.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from tiltbench.vehicles import dual


@dataclass(frozen=True)
class Ops:
    """A backend: elementary functions plus ``split``/``stack`` along the last axis."""

    name: str
    sin: Callable[[Any], Any]
    cos: Callable[[Any], Any]
    tan: Callable[[Any], Any]
    sqrt: Callable[[Any], Any]
    exp: Callable[[Any], Any]
    log: Callable[[Any], Any]
    tanh: Callable[[Any], Any]
    fabs: Callable[[Any], Any]
    atan2: Callable[[Any, Any], Any]
    fmax: Callable[[Any, Any], Any]
    fmin: Callable[[Any, Any], Any]
    split: Callable[[Any], list]
    stack: Callable[[list], Any]


def _np_split(x: np.ndarray) -> list:
    return [x[..., i] for i in range(x.shape[-1])]


def _np_stack(comps: list) -> np.ndarray:
    return np.stack(np.broadcast_arrays(*[np.asarray(c, dtype=float) for c in comps]), axis=-1)


NUMPY = Ops(
    name="numpy",
    sin=np.sin,
    cos=np.cos,
    tan=np.tan,
    sqrt=np.sqrt,
    exp=np.exp,
    log=np.log,
    tanh=np.tanh,
    fabs=np.abs,
    atan2=np.arctan2,
    fmax=np.maximum,
    fmin=np.minimum,
    split=_np_split,
    stack=_np_stack,
)

# Dual numbers: same functions with forward-mode derivatives. ``stack`` is not used on duals
# (the vehicle base class assembles value and tangent itself), so it raises if called.


def _dual_stack(comps: list) -> Any:
    raise TypeError("stack is assembled by Vehicle for dual numbers")


DUAL = Ops(
    name="dual",
    sin=dual.sin,
    cos=dual.cos,
    tan=dual.tan,
    sqrt=dual.sqrt,
    exp=dual.exp,
    log=dual.log,
    tanh=dual.tanh,
    fabs=dual.fabs,
    atan2=dual.atan2,
    fmax=dual.fmax,
    fmin=dual.fmin,
    split=_np_split,
    stack=_dual_stack,
)


def _casadi_ops() -> Ops:
    import casadi as ca

    def split(x: Any) -> list:
        return [x[i] for i in range(x.shape[0])]

    def stack(comps: list) -> Any:
        return ca.vertcat(*comps)

    return Ops(
        name="casadi",
        sin=ca.sin,
        cos=ca.cos,
        tan=ca.tan,
        sqrt=ca.sqrt,
        exp=ca.exp,
        log=ca.log,
        tanh=ca.tanh,
        fabs=ca.fabs,
        atan2=ca.atan2,
        fmax=ca.fmax,
        fmin=ca.fmin,
        split=split,
        stack=stack,
    )


def _torch_ops() -> Ops:
    import torch

    def _t(a: Any, like: Any) -> Any:
        return a if isinstance(a, torch.Tensor) else torch.as_tensor(a, dtype=like.dtype)

    def fmax(a: Any, b: Any) -> Any:
        if not isinstance(a, torch.Tensor) and not isinstance(b, torch.Tensor):
            return max(a, b)
        ref = a if isinstance(a, torch.Tensor) else b
        return torch.maximum(_t(a, ref), _t(b, ref))

    def fmin(a: Any, b: Any) -> Any:
        if not isinstance(a, torch.Tensor) and not isinstance(b, torch.Tensor):
            return min(a, b)
        ref = a if isinstance(a, torch.Tensor) else b
        return torch.minimum(_t(a, ref), _t(b, ref))

    def _unary(f: Callable, scalar: Callable) -> Callable:
        return lambda a: f(a) if isinstance(a, torch.Tensor) else scalar(a)

    def atan2(y: Any, x: Any) -> Any:
        if not isinstance(y, torch.Tensor) and not isinstance(x, torch.Tensor):
            return math.atan2(y, x)
        ref = y if isinstance(y, torch.Tensor) else x
        return torch.atan2(_t(y, ref), _t(x, ref))

    def split(x: Any) -> list:
        return list(torch.unbind(x, dim=-1))

    def stack(comps: list) -> Any:
        ref = next(c for c in comps if isinstance(c, torch.Tensor))
        ts = [c if isinstance(c, torch.Tensor) else torch.as_tensor(c, dtype=ref.dtype)
              for c in comps]
        return torch.stack(torch.broadcast_tensors(*ts), dim=-1)

    return Ops(
        name="torch",
        sin=_unary(torch.sin, math.sin),
        cos=_unary(torch.cos, math.cos),
        tan=_unary(torch.tan, math.tan),
        sqrt=_unary(torch.sqrt, math.sqrt),
        exp=_unary(torch.exp, math.exp),
        log=_unary(torch.log, math.log),
        tanh=_unary(torch.tanh, math.tanh),
        fabs=_unary(torch.abs, abs),
        atan2=atan2,
        fmax=fmax,
        fmin=fmin,
        split=split,
        stack=stack,
    )


_CACHE: dict[str, Ops] = {}


def get_ops(name: str) -> Ops:
    """Return the op namespace called ``name`` (``numpy``, ``dual``, ``casadi``, ``torch``)."""
    if name == "numpy":
        return NUMPY
    if name == "dual":
        return DUAL
    if name not in _CACHE:
        if name == "casadi":
            _CACHE[name] = _casadi_ops()
        elif name == "torch":
            _CACHE[name] = _torch_ops()
        else:
            raise ValueError(f"backend: unknown backend {name!r}")
    return _CACHE[name]


def is_casadi(a: Any) -> bool:
    """True for CasADi SX, MX or DM objects (without importing CasADi needlessly)."""
    mod = type(a).__module__
    return mod.startswith("casadi")


def is_torch(a: Any) -> bool:
    """True for torch tensors (without importing torch when it is not loaded)."""
    if "torch" not in sys.modules:
        return False
    import torch

    return isinstance(a, torch.Tensor)


def backend_of(*arrays: Any) -> str:
    """Name of the backend the arguments belong to: ``casadi``, ``torch`` or ``numpy``."""
    if any(is_casadi(a) for a in arrays if a is not None):
        return "casadi"
    if any(is_torch(a) for a in arrays if a is not None):
        return "torch"
    return "numpy"
