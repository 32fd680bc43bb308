"""INDI error controller of the quad-plane (seed 001 §2.1, §4.2, Figs. 5–6).

A linear error controller turns position and attitude errors into the pseudo-control of
eq. 11, ``v = [ẍ_d, ÿ_d, z̈_d, ṗ_d, q̇_d, ṙ_d]`` (earth-frame linear and body angular
accelerations); the allocator then inverts it incrementally around the measured acceleration
(``ydot0``, eqs. 6–9), which :func:`~tiltbench.control.closed_loop.run_closed_loop` passes with
``incremental=True``. In hover the vehicle is fully actuated, so attitude and position are
controlled independently (§4.2).

Cascades: ``ẍ_d = k_v (k_p (p_ref − p) − v_e)`` per earth axis (clipped to ``max_accel``);
``ω_d = T(φ, θ)⁻¹ k_att (Θ_ref − Θ)`` (eq. 29 inverted), ``ω̇_d = k_rate (ω_d − ω)``. The gains
are not in the seed; the defaults give a ~1 s position and ~0.25 s attitude time constant,
well inside the actuators' bandwidth (Table 1).
"""

from __future__ import annotations

import numpy as np


class QuadPlaneINDI:
    """Position/attitude error controller producing the INDI pseudo-control.

    Args:
        k_p: Position gain [1/s].
        k_v: Velocity gain [1/s].
        k_att: Attitude gain [1/s].
        k_rate: Rate gain [1/s].
        max_accel: Limit on each demanded linear acceleration [m/s²].
        max_ang_accel: Limit on each demanded angular acceleration [rad/s²].
    """

    channels = ("x", "y", "z", "phi", "theta", "psi")

    def __init__(self, k_p: float = 1.0, k_v: float = 2.0, k_att: float = 4.0,
                 k_rate: float = 12.0, max_accel: float = 5.0,
                 max_ang_accel: float = 20.0) -> None:
        for name, val in (("k_p", k_p), ("k_v", k_v), ("k_att", k_att), ("k_rate", k_rate)):
            if not val > 0:
                raise ValueError(f"{name}: must be positive")
        self.k_p, self.k_v, self.k_att, self.k_rate = k_p, k_v, k_att, k_rate
        self.max_accel, self.max_ang_accel = max_accel, max_ang_accel

    def reset(self) -> None:
        """Stateless: nothing to reset."""

    def __call__(self, x: np.ndarray, reference: np.ndarray) -> np.ndarray:
        """Pseudo-control for states ``(batch, 12)`` and references ``(batch, 6)``."""
        pos, vel = x[:, 0:3], x[:, 3:6]
        phi, theta = x[:, 6], x[:, 7]
        att, rates = x[:, 6:9], x[:, 9:12]
        acc = self.k_v * (self.k_p * (reference[:, 0:3] - pos) - vel)
        acc = np.clip(acc, -self.max_accel, self.max_accel)
        err = reference[:, 3:6] - att
        err[:, 2] = (err[:, 2] + np.pi) % (2 * np.pi) - np.pi  # shortest way round in yaw
        euler_rate = self.k_att * err
        # invert eq. 29: ω = T⁻¹ Θ̇
        sf, cf, st, ct = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
        p = euler_rate[:, 0] - st * euler_rate[:, 2]
        q = cf * euler_rate[:, 1] + sf * ct * euler_rate[:, 2]
        r = -sf * euler_rate[:, 1] + cf * ct * euler_rate[:, 2]
        w_d = np.column_stack([p, q, r])
        ang = np.clip(self.k_rate * (w_d - rates), -self.max_ang_accel, self.max_ang_accel)
        return np.column_stack([acc, ang])
