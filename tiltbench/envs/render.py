"""Drawing the vehicles for ``render_mode="rgb_array"`` / ``"human"`` (matplotlib).

Two views, chosen by the vehicle's profile (:class:`~tiltbench.vehicles.profile.
RenderProfile`): ``"bench"`` (the PVTOL beam) and ``"body"`` (a rigid body in top and side
views, with the rotors the profile describes). matplotlib is imported on the first frame, so
environments that never render do not pay for it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tiltbench.vehicles import frames as fr
from tiltbench.vehicles.backend import NUMPY
from tiltbench.vehicles.profile import get_profile


def _figure_to_array(fig: Any) -> np.ndarray:
    fig.canvas.draw()
    buf = np.asarray(fig.canvas.buffer_rgba())
    return buf[..., :3].copy()


def _finish(fig: Any, human: bool) -> tuple[np.ndarray, Any]:
    """The frame of a drawn figure (and a screen refresh in human mode)."""
    frame = _figure_to_array(fig)
    if human:
        import matplotlib.pyplot as plt

        plt.pause(0.001)
    return frame, fig


def render_pvtol(vehicle: Any, x: np.ndarray, u: np.ndarray, reference: np.ndarray,
                 fig: Any = None, human: bool = False) -> tuple[np.ndarray, Any]:
    """Side view (pitch) and top view (yaw) of the bench with thrust vectors and tilts.

    Args:
        vehicle: The PVTOL model.
        x: State ``[θ, ψ, q, r]``.
        u: Actuators ``[T_1, δ_1, …]``.
        reference: ``[θ_ref, ψ_ref]``.
        fig: A figure from a previous call (reused).
        human: Show the figure on screen as well.

    Returns:
        ``(frame (H, W, 3) uint8, figure)``.
    """
    import matplotlib

    if not human:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    p = vehicle.params
    if fig is None:
        fig, _ = plt.subplots(1, 2, figsize=(6.4, 3.2), dpi=80)
    ax_side, ax_top = fig.axes
    for ax in fig.axes:
        ax.clear()
        ax.set_xlim(-0.35, 0.35)
        ax.set_ylim(-0.35, 0.35)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    theta, psi = x[0], x[1]
    scale = 0.15 / max(p.thrust_max, 1e-9)
    for ax, ang, ref, title in ((ax_side, theta, reference[0], "pitch θ"),
                                (ax_top, psi, reference[1], "yaw ψ")):
        ax.set_title(f"{title} {np.degrees(ang):5.1f}° (ref {np.degrees(ref):5.1f}°)",
                     fontsize=8)
        d = np.array([np.cos(ang), np.sin(ang)])
        r_ref = np.array([np.cos(ref), np.sin(ref)])
        ax.plot([-0.3 * r_ref[0], 0.3 * r_ref[0]], [-0.3 * r_ref[1], 0.3 * r_ref[1]], "--",
                color="0.7", lw=1)
        ax.plot([-0.3 * d[0], 0.3 * d[0]], [-0.3 * d[1], 0.3 * d[1]], color="k", lw=3)
        for i in range(p.n_rotors):
            s = 1.0 if p.forward[i] else -1.0
            pos = s * p.arm[i] * d
            t_i, delta = u[2 * i], u[2 * i + 1]
            normal = np.array([-d[1], d[0]])
            if ax is ax_side:  # thrust up, out of the beam
                vec = normal * t_i * scale
            else:  # top view: the tilt turns the thrust sideways
                vec = normal * t_i * scale * np.sin(delta) * 4.0
            ax.add_patch(plt.Circle(pos, 0.02, color="tab:blue"))
            ax.arrow(*pos, *vec, width=0.006, color="tab:red", length_includes_head=True)
            if ax is ax_top:
                ax.text(*(pos + 0.04), f"d{i + 1} {np.degrees(delta):.0f} deg", fontsize=6)
    return _finish(fig, human)


def render_body(vehicle: Any, x: np.ndarray, u: np.ndarray, reference: np.ndarray,
                fig: Any = None, human: bool = False) -> tuple[np.ndarray, Any]:
    """Top (x–y) and side (x–z) views of a 6-DOF vehicle with its rotors' thrust vectors.

    Works from geometry alone: the body axes from the Euler angles and, where the profile
    gives them, each rotor's position and thrust vector in body axes.
    """
    import matplotlib

    if not human:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    rotors = get_profile(vehicle).render.rotors

    if fig is None:
        fig, _ = plt.subplots(1, 2, figsize=(6.4, 3.2), dpi=80)
    reb = np.array(fr.r_eb(NUMPY, x[6], x[7], x[8]), dtype=float)
    for ax, (i, j), title in zip(fig.axes, ((1, 0), (0, 2)), ("top (east, north)",
                                                              "side (north, down)"),
                                 strict=True):
        ax.clear()
        ax.set_aspect("equal")
        ax.set_xlim(-1.0, 1.0)
        ax.set_ylim(-1.0, 1.0)
        ax.set_xticks([])
        ax.set_yticks([])
        if j == 2:
            ax.invert_yaxis()
        ax.set_title(f"{title}  φ {np.degrees(x[6]):.0f}° θ {np.degrees(x[7]):.0f}°",
                     fontsize=8)
        err = reference[:3] - x[:3] if reference.shape[0] >= 3 else np.zeros(3)
        ax.plot(err[i], err[j], "x", color="0.5")  # the target, relative to the vehicle
        if rotors is not None:
            positions, thrusts = rotors(vehicle, u)
            for pos, thrust_b in zip(positions, thrusts, strict=True):
                pe = reb @ pos
                thrust = reb @ thrust_b
                ax.plot([0, pe[i]], [0, pe[j]], color="k", lw=2)
                ax.arrow(pe[i], pe[j], thrust[i], thrust[j], width=0.01,
                         color="tab:red", length_includes_head=True)
        else:
            nose = reb @ np.array([0.6, 0.0, 0.0])
            ax.plot([0, nose[i]], [0, nose[j]], color="k", lw=3)
    return _finish(fig, human)


def render_vehicle(vehicle: Any, x: np.ndarray, u: np.ndarray, reference: np.ndarray,
                   fig: Any = None, human: bool = False) -> tuple[np.ndarray, Any]:
    """The renderer the vehicle's profile names."""
    view = get_profile(vehicle).render.view
    if view not in VIEWS:
        raise ValueError(f"view: unknown render view {view!r}; choose from {sorted(VIEWS)}")
    return VIEWS[view](vehicle, x, u, reference, fig, human)


VIEWS = {"bench": render_pvtol, "body": render_body}
"""Render views by name (:attr:`~tiltbench.vehicles.profile.RenderProfile.view`)."""


def close_figure(fig: Any) -> None:
    """Close a figure a renderer made."""
    import matplotlib.pyplot as plt

    plt.close(fig)
