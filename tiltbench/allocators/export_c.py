"""Export a ``wls`` allocator as dependency-free C for a flight controller.

:func:`export_wls_c` writes ``<name>.h`` and ``<name>.c``: one function

.. code-block:: c

    int <name>(const double B[N_V * N_U], const double dv[N_V], const double u0[N_U],
               const double lower[N_U], const double upper[N_U], const double health[N_U],
               double u[N_U]);

that solves seed 001 eq. 8 exactly as :class:`~tiltbench.allocators.wls.WLSAllocator` does
(normalised increments of eq. 25, the allocator's ``W_v``, ``W_u``, ``γ`` and ``u_d`` baked in
as constants): ``B`` is the effectiveness at the current point (row-major), ``dv`` the demanded
pseudo-control increment (``v − ẏ0`` for INDI), ``lower``/``upper`` the bounds that apply
(position ∩ rate), ``health`` the actuator health. It returns the iterations (> 0), or −1 when
the active set did not converge. Fixed sizes, no allocation, no library beyond ``<math.h>``;
the active set is solved by Householder least squares on the free columns. The form
Paparazzi's ``wls_alloc`` and PX4 users drop into a flight controller.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from tiltbench.allocators.wls import WLSAllocator
from tiltbench.artefacts import atomic_write


def check_export(allocator: object, kind: type, name: str) -> None:
    """Refuse an allocator of another type (exactly ``kind``) or a name that is not C.

    Raises:
        ValueError: naming ``allocator`` or ``name``.
    """
    if type(allocator) is not kind:
        raise ValueError(f"allocator: expected a `{kind.name}` allocator, got "
                         f"{getattr(allocator, 'name', type(allocator).__name__)!r}")
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise ValueError(f"name: not a C identifier: {name!r}")


def _c_double(v: float) -> str:
    """A double literal that reads back exactly (``HUGE_VAL`` for an infinite bound)."""
    if np.isinf(v):
        return "HUGE_VAL" if v > 0 else "-HUGE_VAL"
    if np.isnan(v):
        raise ValueError("values: NaN cannot be exported")
    return f"{float(v):.17g}"


def _array(name: str, values: np.ndarray) -> str:
    """``static const double name[n] = {...};`` of the values (row-major)."""
    body = ", ".join(_c_double(v) for v in np.ravel(values))
    return f"static const double {name}[{np.size(values)}] = {{{body}}};"


BVLS_C = r"""/* min ||A[:, F] p - r|| over the free columns F (Householder QR); p[j] = 0 off F. */
static void lsq_free(const double A[NR][NU], const double r[NR], const int *fixed, double *p)
{
    double Q[NR][NU], y[NR];
    int cols[NU], n = 0;
    for (int j = 0; j < NU; ++j) {
        p[j] = 0.0;
        if (!fixed[j]) cols[n++] = j;
    }
    for (int i = 0; i < NR; ++i) {
        y[i] = r[i];
        for (int k = 0; k < n; ++k) Q[i][k] = A[i][cols[k]];
    }
    double diag[NU];
    for (int k = 0; k < n; ++k) {
        double norm = 0.0;
        for (int i = k; i < NR; ++i) norm += Q[i][k] * Q[i][k];
        norm = sqrt(norm);
        if (norm == 0.0) { diag[k] = 0.0; continue; }
        double alpha = Q[k][k] > 0 ? -norm : norm;
        double v0 = Q[k][k] - alpha, vn = v0 * v0;
        for (int i = k + 1; i < NR; ++i) vn += Q[i][k] * Q[i][k];
        diag[k] = alpha;
        if (vn == 0.0) continue;
        Q[k][k] = v0;
        for (int c = k + 1; c < n; ++c) {
            double s = 0.0;
            for (int i = k; i < NR; ++i) s += Q[i][k] * Q[i][c];
            s = 2.0 * s / vn;
            for (int i = k; i < NR; ++i) Q[i][c] -= s * Q[i][k];
        }
        double s = 0.0;
        for (int i = k; i < NR; ++i) s += Q[i][k] * y[i];
        s = 2.0 * s / vn;
        for (int i = k; i < NR; ++i) y[i] -= s * Q[i][k];
    }
    for (int k = n - 1; k >= 0; --k) {
        double s = y[k];
        for (int c = k + 1; c < n; ++c) s -= Q[k][c] * p[cols[c]];
        p[cols[k]] = diag[k] != 0.0 ? s / diag[k] : 0.0;
    }
}

/* min ||A x - b|| over lo <= x <= hi: the primal active set of Harkegard (CDC 2002), least
 * squares on the free columns; from the projection of 0 onto the box. x receives the solution
 * (inside the box); returns the iterations, or -1 when max_iter ran out. */
static int bvls(const double A[NR][NU], const double b[NR], const double lo[NU],
                const double hi[NU], double x[NU], int max_iter)
{
    double r[NR], p[NU];
    int ws[NU]; /* 0 free, -1 at lower, +1 at upper, 2 pinned (lower == upper) */
    for (int j = 0; j < NU; ++j) {
        x[j] = 0.0 < lo[j] ? lo[j] : (0.0 > hi[j] ? hi[j] : 0.0);
        ws[j] = hi[j] <= lo[j] ? 2 : (x[j] <= lo[j] ? -1 : (x[j] >= hi[j] ? 1 : 0));
        if (ws[j] == 2) x[j] = lo[j];
    }
    int it;
    for (it = 1; it <= max_iter; ++it) {
        for (int i = 0; i < NR; ++i) {
            double s = b[i];
            for (int j = 0; j < NU; ++j) s -= A[i][j] * x[j];
            r[i] = s;
        }
        lsq_free(A, r, ws, p);
        double pmax = 0.0, xmax = 1.0;
        for (int j = 0; j < NU; ++j) {
            if (fabs(p[j]) > pmax) pmax = fabs(p[j]);
            if (fabs(x[j]) > xmax) xmax = fabs(x[j]);
        }
        if (pmax > 1e-13 * xmax) {
            double alpha = 1.0;
            int block = -1, side = 0;
            for (int j = 0; j < NU; ++j) {
                if (ws[j] != 0) continue;
                if (p[j] < 0.0 && x[j] + p[j] < lo[j]) {
                    double a = (lo[j] - x[j]) / p[j];
                    if (a < alpha) { alpha = a; block = j; side = -1; }
                } else if (p[j] > 0.0 && x[j] + p[j] > hi[j]) {
                    double a = (hi[j] - x[j]) / p[j];
                    if (a < alpha) { alpha = a; block = j; side = 1; }
                }
            }
            for (int j = 0; j < NU; ++j) x[j] += alpha * p[j];
            if (block >= 0) { /* a bound blocks the step: it joins the working set */
                ws[block] = side;
                x[block] = side < 0 ? lo[block] : hi[block];
                continue;
            }
            /* a full step reaches the optimum on this working set (up to rounding) */
            for (int i = 0; i < NR; ++i) {
                double s = b[i];
                for (int j = 0; j < NU; ++j) s -= A[i][j] * x[j];
                r[i] = s;
            }
        }
        /* the multipliers of the active bounds: release the most negative, or stop */
        double grad[NU], gmax = 0.0;
        for (int j = 0; j < NU; ++j) {
            double g = 0.0; /* gradient of the cost / 2 = -A^T r */
            for (int i = 0; i < NR; ++i) g -= A[i][j] * r[i];
            grad[j] = g;
            if (fabs(g) > gmax) gmax = fabs(g);
        }
        int worst = -1;
        double wval = -1e-10 * (1.0 + gmax); /* above: rounding, not a wrong side */
        for (int j = 0; j < NU; ++j) {
            if (ws[j] != -1 && ws[j] != 1) continue;
            double lam = ws[j] == -1 ? grad[j] : -grad[j];
            if (lam < wval) { wval = lam; worst = j; }
        }
        if (worst < 0) break;
        ws[worst] = 0;
    }
    for (int j = 0; j < NU; ++j) x[j] = x[j] < lo[j] ? lo[j] : (x[j] > hi[j] ? hi[j] : x[j]);
    return it <= max_iter ? it : -1;
}
"""
"""C source of ``bvls``: bounded least squares ``(NR × NU)`` by the primal active set, shared by the
exports (expects ``NR`` and ``NU`` defined)."""


_SOURCE = r"""/* Generated by tiltbench.allocators.export_c from the {vehicle} `wls` allocator.
 * Seed 001 eq. 8 in the normalised increments of eq. 25; see {name}.h. */
#include <math.h>
#include "{name}.h"

#define NV {NAME}_N_V
#define NU {NAME}_N_U
#define NR (NV + NU)

{g}
{wv}
{wu}
{ud}
static const double SQRT_GAMMA = {sqrt_gamma:.17g};
static const int HAS_UD = {has_ud};

{bvls}
int {name}(const double B[NV * NU], const double dv[NV], const double u0[NU],
           const double lower[NU], const double upper[NU], const double health[NU],
           double u[NU])
{{
    double A[NR][NU], b[NR], lo[NU], hi[NU], x[NU];
    for (int i = 0; i < NV; ++i) {{
        for (int j = 0; j < NU; ++j)
            A[i][j] = SQRT_GAMMA * WV[i] * B[i * NU + j] * health[j] * G[j];
        b[i] = SQRT_GAMMA * WV[i] * dv[i];
    }}
    for (int j = 0; j < NU; ++j) {{
        for (int k = 0; k < NU; ++k) A[NV + j][k] = (j == k) ? WU[j] : 0.0;
        double u0n = u0[j] / G[j];
        lo[j] = lower[j] / G[j] - u0n;
        hi[j] = upper[j] / G[j] - u0n;
        b[NV + j] = WU[j] * (HAS_UD ? UD[j] / G[j] - u0n : 0.0);
    }}
    int it = bvls(A, b, lo, hi, x, {max_iter});
    for (int j = 0; j < NU; ++j) u[j] = (u0[j] / G[j] + x[j]) * G[j];
    return it;
}}
"""

_HEADER = r"""/* Generated by tiltbench.allocators.export_c: the {vehicle} `wls` allocator in C. */
#ifndef {NAME}_H
#define {NAME}_H

#define {NAME}_N_V {n_v}
#define {NAME}_N_U {n_u}

/* Seed 001 eq. 8 (WLS) for one demand: B row-major (N_V x N_U) at the current point, dv the
 * demanded pseudo-control increment, u0 the current actuators, lower/upper the bounds that
 * apply, health in [0, 1]. Writes u; returns the iterations, or -1 if not converged. */
int {name}(const double B[{n_v} * {n_u}], const double dv[{n_v}], const double u0[{n_u}],
           const double lower[{n_u}], const double upper[{n_u}], const double health[{n_u}],
           double u[{n_u}]);

#endif
"""


def export_wls_c(allocator: WLSAllocator, folder: str | Path, name: str = "tb_wls"
                 ) -> tuple[Path, Path]:
    """Write ``folder/<name>.h`` and ``folder/<name>.c`` for a ``wls`` allocator.

    Args:
        allocator: A :class:`~tiltbench.allocators.wls.WLSAllocator` (its weights, γ, ``u_d``,
            normalisation and iteration cap are baked in).
        folder: Output folder.
        name: C identifier of the function (and the file stem).

    Returns:
        ``(header, source)`` paths.

    Raises:
        ValueError: for another allocator type or a name that is not a C identifier.
    """
    check_export(allocator, WLSAllocator, name)
    veh = allocator.vehicle
    fields = {
        "name": name, "NAME": name.upper(), "vehicle": veh.name, "n_v": veh.n_v, "n_u": veh.n_u,
        "g": _array("G", allocator.scale), "wv": _array("WV", allocator.W_v),
        "wu": _array("WU", allocator.W_u),
        "ud": _array("UD", np.zeros(veh.n_u) if allocator.u_d is None else allocator.u_d),
        "has_ud": int(allocator.u_d is not None), "sqrt_gamma": float(np.sqrt(allocator.gamma)),
        "max_iter": int(allocator.max_iter), "bvls": BVLS_C,
    }
    folder = Path(folder)
    header = atomic_write(folder / f"{name}.h", _HEADER.format(**fields))
    source = atomic_write(folder / f"{name}.c", _SOURCE.format(**fields))
    return header, source
