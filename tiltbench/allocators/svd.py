"""SVD allocation with null-space injection (seed 000 eqs. 28–39).

``P = U S Vᵀ`` (eq. 28); ``u = V [S₁⁻¹ Uᵀ y; y_2N]`` (eq. 32), the first part the Moore–Penrose
pseudo-inverse and ``y_2N`` free coefficients on the null-space basis (the last columns of V).

PVTOL (``mode="static"``, its default): the seed's design. ``P`` is taken at the Table 1
equilibrium, and the free parameters are chosen as the seed does: first the rotors must be level
at zero demand (the tilt rows of the null-space part vanish, eq. 35, ``b = −0.035 a`` for the
bench), then the remaining freedom minimises the nonlinear moment error over a grid of demands
(eqs. 37–38; the seed finds ``a = 5.82``). The result is a static mixer ``u = offset + P⁺ v``
(eq. 39).

Other vehicles (``mode="adaptive"``, the documented generalisation): at every call, the
normalised effectiveness at ``(x0, u0)`` is decomposed; the pseudo-inverse meets the increment
``Δv = v − ẏ0``; the null-space coefficients start at the projection of ``u_d − u0`` (injection
towards the desired actuators) and are then refined by a few Gauss–Newton steps that minimise the
nonlinear pseudo-control error through the vehicle model — the seed's second criterion, applied
online. Bounds are applied by clipping (status ``saturated``).
"""

from __future__ import annotations

from typing import Any, ClassVar, NamedTuple

import numba
import numpy as np
from scipy import optimize

from tiltbench.allocators.base import WeightedAllocator, register, unconstrained_message
from tiltbench.allocators.problem import Problem, as_number
from tiltbench.allocators.rows import OPTIMAL, SATURATED, AffineParams, _outside, affine_row
from tiltbench.vehicles.base import Vehicle
from tiltbench.vehicles.compiled import model_eval
from tiltbench.vehicles.profile import get_profile

_INSIDE = "inside the bounds"
"""The message of an answer inside the bounds (``_solve`` and the row solve alike)."""


def svd_decomposition(P: np.ndarray, rcond: float = 1e-10) -> tuple[np.ndarray, np.ndarray, int]:
    """Pseudo-inverse and null-space basis of ``P`` from its SVD (eqs. 28–32).

    Args:
        P: Matrix, shape ``(n_v, n_u)``.
        rcond: Singular values below ``rcond · s_max`` count as zero.

    Returns:
        ``(P⁺, N, rank)`` with ``P⁺`` shape ``(n_u, n_v)`` and ``N`` shape
        ``(n_u, n_u − rank)`` (orthonormal columns, the last columns of V).
    """
    U, S, Vt = np.linalg.svd(P)
    rank = int(np.sum(S > rcond * S.max())) if S.size else 0
    V = Vt.T
    pinv = V[:, :rank] @ np.diag(1.0 / S[:rank]) @ U[:, :rank].T
    return pinv, V[:, rank:], rank


class SVDParams(NamedTuple):
    """The configuration of the adaptive ``svd`` solve (:func:`adaptive_solve`).

    Attributes:
        g: Normalising scale per actuator, ``(n_u,)``.
        wv: Pseudo-control weights ``W_v``, ``(n_v,)``.
        ud: Preferred actuators ``u_d``, ``(n_u,)`` (read only where ``has_ud``).
        has_ud: False: the preferred actuators are the problem's ``u0``.
        refine_steps: Gauss–Newton refinements of the null-space coefficients.
        model: The vehicle's :attr:`~tiltbench.vehicles.compiled.FastModel.handle`.
    """

    g: np.ndarray
    wv: np.ndarray
    ud: np.ndarray
    has_ud: bool
    refine_steps: int
    model: tuple[int, int]


@numba.njit(cache=True)
def adaptive_solve(jac, target, f0, lo, hi, u0, health, x, params):  # pragma: no cover
    """The adaptive mode's solve of one problem: ``(u, iterations)``.

    The SVD of the normalised, health-weighted effectiveness (failed and fixed actuators
    removed), the pseudo-inverse for ``Δv``, the null-space injection towards ``u_d`` and the
    Gauss–Newton refinement of its coefficients through the model (module docstring);
    ``params``: :class:`SVDParams`. :meth:`SVDAllocator._solve` and the row solve both run it.
    """
    g, wv, ud, has_ud, model = params.g, params.wv, params.ud, params.has_ud, params.model
    refine_steps = params.refine_steps
    n_v, n_u = jac.shape
    free = hi > lo
    hg = health * g
    bn = np.empty((n_v, n_u))
    for i in range(n_v):
        for j in range(n_u):
            bn[i, j] = jac[i, j] * hg[j] if free[j] else 0.0
    uu, sv, vt = np.linalg.svd(bn)
    smax = sv.max() if sv.shape[0] else 0.0
    rank = 0
    for k in range(sv.shape[0]):
        if sv[k] > 1e-10 * smax:
            rank += 1
    v = np.ascontiguousarray(vt.T)
    pinv = np.ascontiguousarray(v[:, :rank]) @ np.diag(1.0 / sv[:rank]) @ \
        np.ascontiguousarray(uu[:, :rank].T)
    null = np.ascontiguousarray(v[:, rank:])
    for j in range(n_u):
        if not free[j]:
            null[j, :] = 0.0
    base = pinv @ (target - f0)
    u0n = u0 / g
    desired = ud if has_ud else u0
    y = np.ascontiguousarray(null.T) @ (desired / g - u0n)
    y_ref = y.copy()
    m = null.shape[1]
    val = np.empty(n_v)
    jt = np.empty((n_u, n_v))
    it = 1
    for k in range(1, refine_steps + 1):
        it = k
        u = (u0n + base + null @ y) * g
        delivered = u0 + health * (u - u0)
        model_eval(model, x, delivered, val, jt)
        r = wv * (val - target)
        a = np.empty((n_v, n_u))
        for i in range(n_v):
            for j in range(n_u):
                a[i, j] = wv[i] * jt[j, i] * hg[j]
        a = a @ null
        at = np.ascontiguousarray(a.T)
        lhs = at @ a + 1e-6 * np.eye(m)
        rhs = -(at @ r) - 1e-6 * (y - y_ref)
        if not (np.all(np.isfinite(lhs)) and np.all(np.isfinite(rhs))):
            break  # the model is not finite here (an extreme state): keep the last y
        try:
            step = np.linalg.solve(lhs, rhs)
        except Exception:  # singular in floating point (entries so large that the
            break          # 1e-6 ridge is lost): keep the last y, the result says how far
        y = y + step
        if np.linalg.norm(step) < 1e-10 * (1 + np.linalg.norm(y)):
            break
    return (u0n + base + null @ y) * g, it


@numba.njit(cache=True)
def adaptive_row(jac, target, f0, lo, hi, u0, health, x, state, init,
                 params):  # pragma: no cover
    """:func:`adaptive_solve` as a row solve.

    ``params``: :class:`SVDParams`.
    """
    u, it = adaptive_solve(jac, target, f0, lo, hi, u0, health, x, params)
    out = _outside(u, lo, hi)
    return u, it, SATURATED if out else OPTIMAL, out


TRIM_PULL = 1e-6
"""Weight of the static design's pull towards the trim thrusts (see ``_design``)."""

_STATIC_MIXERS: dict[tuple[str, float, int], dict[str, Any]] = {}


def pvtol_static_design(vehicle: Vehicle, demand_range: float = 0.05,
                        grid: int = 9) -> dict[str, Any]:
    """The seed's static SVD mixer for a PVTOL (eqs. 33–39), designed once per parameters.

    The design is a least-squares fit; allocators of the same vehicle share it (a vector env
    builds one allocator per instance). Treat the returned arrays as read-only.

    Args:
        vehicle: A PVTOL model.
        demand_range: Half-width of the demand grid for the nonlinear error [N m].
        grid: Points per axis of the grid.

    Returns:
        Dict with ``P`` (eq. 33), ``pinv``, ``null`` (eq. 34's last columns), ``level`` (basis
        of the coefficients keeping the rotors level at zero demand), ``coeff`` (``y_2N``, the
        seed's ``[a, b]`` for n = 2), ``offset`` (``N y_2N``) and ``cost``.
    """
    key = (vehicle.params_hash(), float(demand_range), int(grid))
    if key not in _STATIC_MIXERS:
        _STATIC_MIXERS[key] = _design(vehicle, demand_range, grid)
    return _STATIC_MIXERS[key]


def _design(vehicle: Vehicle, demand_range: float, grid: int) -> dict[str, Any]:
    """:func:`pvtol_static_design`, computed."""
    x0, u0 = vehicle.trim()
    P = vehicle.effectiveness(x0, u0)
    pinv, null, _ = svd_decomposition(P)
    tilt_rows = null[1::2, :]
    # coefficients c with tilt_rows @ c = 0 (eq. 35); SVD null space of that small matrix
    _, s, vt = np.linalg.svd(tilt_rows)
    r = int(np.sum(s > 1e-10 * max(s.max(), 1e-300))) if s.size else 0
    level = vt[r:].T  # (n_null, k)
    m = np.linspace(-demand_range, demand_range, grid)
    demands = np.array(np.meshgrid(m, m)).reshape(2, -1).T

    def err(z: np.ndarray) -> np.ndarray:  # eqs. 37–38 over the grid
        u = demands @ pinv.T + null @ (level @ z)
        fit = (vehicle.pseudo_control(x0, u) - demands).ravel()
        # with more than two rotors many injections fit the grid equally well (the seed's
        # n = 2 has one); a faint pull to the trim thrusts picks the one nearest to them
        return np.concatenate([fit, TRIM_PULL * (null @ (level @ z) - u0)])

    z0 = np.linalg.lstsq(null @ level, u0, rcond=None)[0]  # start at the trim thrusts
    sol = optimize.least_squares(err, z0, xtol=1e-14, ftol=1e-14, gtol=1e-14)
    coeff = level @ sol.x
    return {"P": P, "pinv": pinv, "null": null, "level": level, "coeff": coeff,
            "offset": null @ coeff, "cost": float(np.sum(sol.fun**2))}


@register
class SVDAllocator(WeightedAllocator):
    """SVD allocation with null-space injection (seed 000 eqs. 28–39).

    Options:
        mode: ``"static"`` (the seed's fixed mixer, where the profile allows it: the PVTOL's
            default) or ``"adaptive"`` (re-linearised every call; the profile's ``svd_mode``
            is the default).
        refine_steps: Gauss–Newton steps on the null-space coefficients (adaptive mode).
        demand_range: Half-width of the demand grid of the static design [N m].
    """

    name: ClassVar[str] = "svd"
    OPTIONS: ClassVar[dict[str, Any]] = {"mode": None, "refine_steps": 3, "demand_range": 0.05}

    def _setup(self) -> None:
        super()._setup()
        alloc = get_profile(self.vehicle).allocation
        mode = self.options["mode"] or alloc.svd_mode
        if mode not in ("static", "adaptive"):
            raise ValueError(f"mode: expected 'static' or 'adaptive', got {mode!r}")
        if mode == "static" and not alloc.svd_static:
            raise ValueError(f"mode: 'static' is seed 000's design for the PVTOL bench; the "
                             f"{self.vehicle.name}'s profile does not allow it")
        self.mode = mode
        self.refine_steps = as_number("refine_steps", self.options["refine_steps"],
                                      integer=True, low=0)
        if mode == "static":
            self.design = pvtol_static_design(
                self.vehicle, as_number("demand_range", self.options["demand_range"], low=0.0,
                                        strict=True))

    def row_solver(self) -> tuple[Any, tuple[Any, ...]] | None:
        if type(self) is not SVDAllocator:
            return None
        if self.mode == "adaptive":
            return adaptive_row, self._adaptive_params()
        return affine_row, AffineParams(
            offset=np.ascontiguousarray(self.design["offset"], dtype=float),
            k=np.ascontiguousarray(self.design["pinv"], dtype=float))

    def _adaptive_params(self) -> SVDParams:
        ud = np.zeros(self.vehicle.n_u) if self.u_d is None else self.u_d
        return SVDParams(g=np.ascontiguousarray(self.scale, dtype=float),
                         wv=np.ascontiguousarray(self.W_v, dtype=float),
                         ud=np.ascontiguousarray(ud, float), has_ud=self.u_d is not None,
                         refine_steps=int(self.refine_steps), model=self.model.handle)

    def row_message(self, status: str, iterations: int, detail: int) -> str:
        return unconstrained_message(status, detail, _INSIDE)

    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        if self.mode == "static":
            u = self.design["offset"] + self.design["pinv"] @ p.target
            u = np.where(p.free, u, p.u0)
            it = 1
        else:
            u, it = self._adaptive(p)
        return self._unconstrained_result(p, u, it, inside=_INSIDE)

    def _adaptive(self, p: Problem) -> tuple[np.ndarray, int]:
        u, it = adaptive_solve(
            np.ascontiguousarray(self._jacobian(p), dtype=float), p.target, p.f0, p.lower,
            p.upper, p.u0, p.health, p.x, self._adaptive_params())
        return u, int(it)
