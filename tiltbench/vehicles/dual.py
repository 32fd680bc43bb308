"""Forward-mode dual numbers over numpy arrays.

The vehicle equations are written once against a small op namespace (see
:mod:`tiltbench.vehicles.backend`). Evaluating them on :class:`Dual` components gives the
Jacobian with respect to the seeded inputs in the same vectorised numpy pass, which is how
``effectiveness`` is computed for numpy inputs without a second hand-written model.

A :class:`Dual` holds a value ``v`` of shape ``(...)`` and a tangent ``d`` of shape
``(..., n)`` (one column per seeded input). Plain arrays and Python scalars mix freely with
duals and are treated as constants.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class Dual:
    """A value with its derivatives with respect to ``n`` seeded inputs.

    Args:
        v: Value, shape ``(...)``.
        d: Tangent, shape ``(..., n)``.
    """

    __slots__ = ("v", "d")
    __array_priority__ = 1000  # make ndarray (op) Dual defer to Dual's reflected operators

    def __init__(self, v: np.ndarray, d: np.ndarray) -> None:
        self.v = v
        self.d = d

    # -- arithmetic --------------------------------------------------------------------
    def __add__(self, o: Any) -> Dual:
        if isinstance(o, Dual):
            return Dual(self.v + o.v, self.d + o.d)
        return Dual(self.v + o, _bcast_d(self.d, o))

    __radd__ = __add__

    def __sub__(self, o: Any) -> Dual:
        if isinstance(o, Dual):
            return Dual(self.v - o.v, self.d - o.d)
        return Dual(self.v - o, _bcast_d(self.d, o))

    def __rsub__(self, o: Any) -> Dual:
        return Dual(o - self.v, _bcast_d(-self.d, o))

    def __neg__(self) -> Dual:
        return Dual(-self.v, -self.d)

    def __mul__(self, o: Any) -> Dual:
        if isinstance(o, Dual):
            return Dual(self.v * o.v, self.d * o.v[..., None] + o.d * self.v[..., None])
        oa = np.asarray(o)
        return Dual(self.v * oa, self.d * oa[..., None])

    __rmul__ = __mul__

    def __truediv__(self, o: Any) -> Dual:
        if isinstance(o, Dual):
            inv = 1.0 / o.v
            return Dual(
                self.v * inv,
                (self.d - o.d * (self.v * inv)[..., None]) * inv[..., None],
            )
        oa = np.asarray(o)
        return Dual(self.v / oa, self.d / oa[..., None])

    def __rtruediv__(self, o: Any) -> Dual:
        inv = 1.0 / self.v
        val = np.asarray(o) * inv
        return Dual(val, -self.d * (val * inv)[..., None])

    def __pow__(self, p: float) -> Dual:
        if isinstance(p, Dual):
            raise TypeError("Dual ** Dual is not supported; use exp/log")
        if p == 2:
            return Dual(self.v * self.v, 2.0 * self.d * self.v[..., None])
        return Dual(self.v**p, p * self.d * (self.v ** (p - 1))[..., None])


def _bcast_d(d: np.ndarray, o: Any) -> np.ndarray:
    """Broadcast a tangent against a constant operand's batch shape."""
    shape = np.shape(o)
    if not shape:
        return d
    full = np.broadcast_shapes(d.shape[:-1], shape)
    return np.broadcast_to(d, (*full, d.shape[-1]))


def seed(u: np.ndarray) -> list[Dual]:
    """Split ``u`` of shape ``(..., n)`` into ``n`` duals seeded with the identity.

    Args:
        u: Input array, shape ``(..., n)``.

    Returns:
        List of ``n`` duals, the i-th with value ``u[..., i]`` and tangent ``e_i``.
    """
    n = u.shape[-1]
    eye = np.eye(n)
    return [Dual(u[..., i], np.broadcast_to(eye[i], (*u.shape[:-1], n))) for i in range(n)]


def value(a: Any) -> np.ndarray:
    """Value part of a dual (or the array itself)."""
    return a.v if isinstance(a, Dual) else np.asarray(a, dtype=float)


def tangent(a: Any, shape: tuple[int, ...], n: int) -> np.ndarray:
    """Tangent of a dual, or zeros of shape ``shape + (n,)`` for a constant."""
    if isinstance(a, Dual):
        return np.broadcast_to(a.d, (*shape, n))
    return np.zeros((*shape, n))


def _unary(f, df):
    def op(a: Any) -> Any:
        if isinstance(a, Dual):
            return Dual(f(a.v), a.d * df(a.v)[..., None])
        return f(a)

    return op


sin = _unary(np.sin, np.cos)
cos = _unary(np.cos, lambda v: -np.sin(v))
tan = _unary(np.tan, lambda v: 1.0 / np.cos(v) ** 2)
sqrt = _unary(np.sqrt, lambda v: 0.5 / np.sqrt(v))
exp = _unary(np.exp, np.exp)
log = _unary(np.log, lambda v: 1.0 / v)
tanh = _unary(np.tanh, lambda v: 1.0 - np.tanh(v) ** 2)
fabs = _unary(np.abs, np.sign)


def atan2(y: Any, x: Any) -> Any:
    """Two-argument arctangent with derivative ``(x dy - y dx) / (x² + y²)``."""
    if not isinstance(y, Dual) and not isinstance(x, Dual):
        return np.arctan2(y, x)
    yv, xv = value(y), value(x)
    r2 = xv * xv + yv * yv
    shape = np.broadcast_shapes(np.shape(yv), np.shape(xv))
    n = (y if isinstance(y, Dual) else x).d.shape[-1]
    dy, dx = tangent(y, shape, n), tangent(x, shape, n)
    with np.errstate(invalid="ignore", divide="ignore"):
        d = (dy * xv[..., None] - dx * yv[..., None]) / r2[..., None]
    return Dual(np.arctan2(yv, xv), np.where(r2[..., None] > 0, d, 0.0))


def fmax(a: Any, b: Any) -> Any:
    """Elementwise maximum; the derivative follows the larger argument."""
    if not isinstance(a, Dual) and not isinstance(b, Dual):
        return np.maximum(a, b)
    av, bv = value(a), value(b)
    shape = np.broadcast_shapes(np.shape(av), np.shape(bv))
    n = (a if isinstance(a, Dual) else b).d.shape[-1]
    pick = (av >= bv)[..., None]
    return Dual(np.maximum(av, bv), np.where(pick, tangent(a, shape, n), tangent(b, shape, n)))


def fmin(a: Any, b: Any) -> Any:
    """Elementwise minimum; the derivative follows the smaller argument."""
    return -fmax(-a, -b)
