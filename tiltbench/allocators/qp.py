"""The WLS cost of seed 001 eq. 8 solved as a QP by OSQP — a reference for ``wls``.

``min γ ||W_v (B du − Δv)||² + ||W_u (du − du_d)||²`` over the box, in the same normalised
increments as :class:`~tiltbench.allocators.wls.WLSAllocator`, written as
``½ duᵀ P du + qᵀ du`` with ``P = 2 AᵀA``, ``q = −2 Aᵀb`` and the bounds as ``l ≤ I du ≤ u``.
The OSQP workspace is set up once; each call updates ``P``, ``q`` and the bounds and
warm-starts from the previous primal solution. Tolerances default to 1e-12, which matches the
active-set solution to better than 1e-6 of each actuator's travel (measured: 2.4e-7 worst case
over 200 random quad-plane problems; 1e-10 gave 2.5e-5).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import osqp
from scipy import sparse

from tiltbench.allocators.base import register
from tiltbench.allocators.problem import Problem, as_number
from tiltbench.allocators.wls import WLSAllocator, _stack, demand_unmet


class OSQPBoxLSQ:
    """Reusable OSQP workspace for ``min ||A du − b||²``, ``lo ≤ du ≤ hi`` with fixed n.

    Args:
        n: Number of variables.
        eps: Absolute and relative tolerance.
        max_iter: OSQP iteration cap.
    """

    def __init__(self, n: int, eps: float = 1e-12, max_iter: int = 50000) -> None:
        self.n = n
        self._triu = np.triu_indices(n)
        pat = sparse.csc_matrix(np.triu(np.ones((n, n))))
        self._solver = osqp.OSQP()
        # The allocation QPs are badly scaled (γ = 1e5 against unit actuator weights): more Ruiz
        # scaling iterations, ρ = 1 and tight tolerances bring OSQP to the active-set solution;
        # OSQP's own polishing fails on them (status_polish = -1), so it is off.
        self._solver.setup(pat, np.zeros(n), sparse.identity(n, format="csc"), -np.ones(n),
                           np.ones(n), eps_abs=eps, eps_rel=eps, polishing=False, verbose=False,
                           max_iter=max_iter, warm_starting=True, scaling=25, rho=1.0,
                           adaptive_rho=True)
        # column-major order of the upper-triangular pattern, as OSQP stores it
        rows, cols = np.nonzero(np.triu(np.ones((n, n))).T)
        self._order = (cols, rows)

    def solve(self, a: np.ndarray, b: np.ndarray, lo: np.ndarray, hi: np.ndarray,
              x0: np.ndarray | None = None) -> tuple[np.ndarray, int, str]:
        """Solve; returns ``(du, iterations, status)`` with OSQP's status name."""
        p_mat = 2.0 * a.T @ a
        q = -2.0 * a.T @ b
        self._solver.update(Px=p_mat[self._order], q=q, l=lo, u=hi)
        if x0 is not None:
            self._solver.warm_start(x=x0)
        res = self._solver.solve(raise_error=False)
        return np.asarray(res.x, dtype=float), int(res.info.iter), str(res.info.status)


@register
class QPAllocator(WLSAllocator):
    """``wls``'s problem (seed 001 eq. 8) solved by OSQP, warm-started.

    Options:
        gamma: γ_v (default as ``wls``).
        eps: OSQP absolute and relative tolerance (default 1e-12).
        max_iter: OSQP iteration cap (default 50000).
    """

    name: ClassVar[str] = "qp"
    OPTIONS: ClassVar[dict[str, Any]] = {"gamma": None, "max_iter": 50000, "eps": 1e-12}

    def _setup(self) -> None:
        super()._setup()
        eps = as_number("eps", self.options["eps"], low=0.0, strict=True)
        self._qp = OSQPBoxLSQ(self.vehicle.n_u, eps, self.max_iter)
        self._prev: np.ndarray | None = None

    TRANSIENT: ClassVar[tuple[str, ...]] = ("model", "_qp")

    def _rebuild(self) -> None:
        self._qp = OSQPBoxLSQ(self.vehicle.n_u, float(self.options["eps"]), self.max_iter)

    def reset(self) -> None:
        """Forget the warm start: a new OSQP workspace.

        OSQP keeps its primal, dual and ρ between solves, so only a fresh workspace answers
        as on the first call.
        """
        self._prev = None
        if hasattr(self, "_qp"):
            self._rebuild()

    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        jac = self._jacobian(p)
        g = self.scale
        bn = jac * (p.health * g)[None, :]
        dv = p.target - p.f0
        u0n = p.u0 / g
        lo_n, hi_n = p.lower / g - u0n, p.upper / g - u0n
        ud_n = self.desired(p) / g - u0n
        wu = self.W_u_floored
        a, b = _stack(bn, dv, self.W_v, wu, ud_n, self.gamma)
        du, it, st = self._qp.solve(a, b, lo_n, hi_n, self._prev)
        if not np.all(np.isfinite(du)):
            return p.u0.copy(), it, "failed", f"OSQP: {st}"
        du = np.clip(du, lo_n, hi_n)
        self._prev = du
        u = (u0n + du) * g
        if st != "solved":
            kind = "max_iterations" if "max_iter" in st else "failed"
            return u, it, kind, f"OSQP: {st}"
        tol = 1e-7 * np.maximum(hi_n - lo_n, 1e-12)
        ws = np.where(du <= lo_n + tol, -1, np.where(du >= hi_n - tol, 1, 0))
        ws[hi_n <= lo_n] = 0
        if demand_unmet(bn, dv, du, self.W_v, wu, ud_n, self.gamma, ws, tol=1e-5):
            return u, it, "infeasible_demand", "OSQP: solved; bounds prevent meeting the demand"
        return u, it, "optimal", "OSQP: solved"
