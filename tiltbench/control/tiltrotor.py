"""Classical control of the tiltrotor through its flight phases (seed 002 §V).

Two loops, as in the seed's framework (its Fig. 2): an attitude loop producing the three body
moments that the allocator distributes, and an outer loop that owns the effectors no Table 3
channel holds — the synchronous main-rotor thrust ``T_m`` and the main-rotor tilt ``A_rl``.

The outer loop points the main-rotor thrust: from the earth-frame acceleration the altitude and
airspeed references need, less what gravity, the wing and the fan already give, it gets the
force the two main rotors must make; its direction in the vertical plane, plus the pitch
attitude, is the tilt (rate-limited, within 0…90°), its magnitude along the achieved direction
is ``2 T_m``. Lift takes over from thrust as the airspeed grows, so the tilt runs from 0° in
hover to 90° in level flight by itself; no tilt/airspeed schedule is imposed (a schedule built
by straight lines between the Table 3 corners has no trim on this airframe, e.g. at 45° and
16.5 m/s).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

from tiltbench.control.pid import ChannelPID
from tiltbench.vehicles.compiled import FastStepper
from tiltbench.vehicles.tiltrotor import Tiltrotor


class TiltrotorAttitudeController(ChannelPID):
    """Roll/pitch/yaw PID on the Euler-angle errors, inertia-scaled to body moments.

    ``M = J ⊙ (k_p e + k_i ∫e dt − k_d ω)`` (N m), rate damping on the measured body rates: a
    :class:`~tiltbench.control.pid.ChannelPID` with the tiltrotor's three attitude loops
    (references ``(φ, θ, ψ)`` first).

    Args:
        vehicle: The tiltrotor (its inertias scale the output).
        dt: Control period [s] (default the vehicle's).
        k_p: Proportional gain [1/s²].
        k_i: Integral gain [1/s³].
        k_d: Rate gain [1/s].
    """

    def __init__(self, vehicle: Tiltrotor, dt: float | None = None, k_p: float = 16.0,
                 k_i: float = 4.0, k_d: float = 8.0) -> None:
        loops = [{"out": k, "ref": k, "state": 6 + k, "rate": 9 + k, "scale": nm, "k_p": k_p,
                  "k_i": k_i, "k_d": k_d, "wrap": k == 2}
                 for k, nm in enumerate(("J_x", "J_y", "J_z"))]
        super().__init__(vehicle, loops, dt)


class TransitionOuterLoop:
    """Altitude and airspeed through the main-rotor thrust vector: ``T_m`` and the tilt.

    Call it as ``outer(t, x, u, reference) -> (x, u)`` before the attitude loop each period
    (:func:`~tiltbench.control.closed_loop.run_closed_loop`'s ``outer_loop``): it writes the
    tilt state ``x[12]`` and the held actuator ``u[0] = T_m``. ``reference`` holds ``z`` (m,
    down) and ``vx`` (m/s, north) in channels 3 and 4 (:func:`~tiltbench.envs.scenarios.
    tiltrotor_transition`).

    Args:
        vehicle: The tiltrotor.
        dt: Control period [s].
        k_v: Airspeed gain [1/s].
        k_z: Altitude gain [1/s²].
        k_vz: Climb-rate gain [1/s].
        tilt_rate: Tilt rate limit [rad/s] (default 15°/s).
    hold_tilt: Keep the rotor tilt where it is (an environment at one flight phase): then
        only ``T_m`` acts, along the current thrust direction.

    Without ``z`` and ``vx`` references (an environment that commands the attitude only) it
    holds the altitude and airspeed of its first call after :meth:`reset`.
    """

    def __init__(self, vehicle: Tiltrotor, dt: float | None = None, k_v: float = 0.8,
                 k_z: float = 0.6, k_vz: float = 1.5,
                 tilt_rate: float = float(np.radians(15.0)), hold_tilt: bool = False) -> None:
        self.vehicle = vehicle
        self.hold_tilt = bool(hold_tilt)
        self.dt = vehicle.control_dt if dt is None else float(dt)
        self.k_v, self.k_z, self.k_vz, self.tilt_rate = k_v, k_z, k_vz, tilt_rate
        self.reset()

    @functools.cached_property
    def _derivatives(self) -> Any:
        """``f(x, u)`` of every row of a batch, by the compiled model.

        The numpy model without a C compiler; 4 against 130 µs per row, every period.
        """
        return FastStepper(self.vehicle).derivatives

    def reset(self) -> None:
        """Forget the previous reference (used for its rate feed-forward) and the hold point."""
        self._prev: np.ndarray | None = None
        self._hold: tuple[float, float] | None = None

    def _references(self, x: np.ndarray, reference: np.ndarray) -> tuple[float, ...]:
        """``(z_ref, vx_ref, vz_ff, ax_ff)`` of this period; moves the feed-forward's memory."""
        if len(reference) >= 5:
            z_ref, vx_ref = float(reference[3]), float(reference[4])
        else:
            if self._hold is None:
                self._hold = (float(x[2]), float(x[3]))
            z_ref, vx_ref = self._hold
        prev = self._prev if self._prev is not None else np.array([z_ref, vx_ref])
        vz_ff, ax_ff = (np.array([z_ref, vx_ref]) - prev) / self.dt
        self._prev = np.array([z_ref, vx_ref])
        return z_ref, vx_ref, float(vz_ff), float(ax_ff)

    def _thrust_vector(self, x: np.ndarray, u: np.ndarray,
                       refs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The loop's law on rows, the rows' ``(x, u)`` with the tilt and ``T_m`` set.

        ``x (B, 13)``, ``u (B, 6)``, ``refs (B, 4)`` of :meth:`_references`.
        """
        veh, p = self.vehicle, self.vehicle.params
        z_ref, vx_ref, vz_ff, ax_ff = refs.T
        a_des = np.stack([self.k_v * (vx_ref - x[:, 3]) + ax_ff,
                          self.k_z * (z_ref - x[:, 2]) + self.k_vz * (vz_ff - x[:, 5])], axis=1)
        u_free = u.copy()
        u_free[:, 0] = 0.0
        acc0 = self._derivatives(x, u_free)[:, [3, 5]]  # gravity, wing, fan: not the rotors
        force = p.mass * (a_des - acc0)  # what the two main rotors must make (north, down)
        beta = np.arctan2(force[:, 0], -force[:, 1])  # thrust direction from the vertical
        tilt_cmd = np.clip(beta + x[:, 7], 0.0, p.tilt_max)
        step = 0.0 if self.hold_tilt else self.tilt_rate * self.dt
        tilt = np.clip(tilt_cmd, x[:, 12] - step, x[:, 12] + step)
        along_n, along_d = np.sin(tilt - x[:, 7]), -np.cos(tilt - x[:, 7])
        x_out, u_out = x.copy(), u.copy()
        x_out[:, 12] = tilt
        u_out[:, 0] = np.clip(0.5 * (force[:, 0] * along_n + force[:, 1] * along_d),
                              veh.lower[0], veh.upper[0])
        return x_out, u_out

    def _law(self) -> tuple[Any, ...]:
        """What the law depends on besides its memory (loops that agree can share a call)."""
        return (id(self.vehicle), self.dt, self.k_v, self.k_z, self.k_vz, self.tilt_rate,
                self.hold_tilt)

    def __call__(self, t: float, x: np.ndarray, u: np.ndarray,
                 reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        refs = np.array([self._references(x, reference)])
        x_out, u_out = self._thrust_vector(np.asarray(x, float)[None], np.asarray(u, float)[None],
                                           refs)
        return x_out[0], u_out[0]

    @staticmethod
    def rows(loops: list[TransitionOuterLoop], t: np.ndarray, x: np.ndarray, u: np.ndarray,
             reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each loop on its row in one call: ``loops[k](t[k], x[k], u[k], reference[k])``.

        Args:
            loops: One loop per row, each with its own memory.
            t: Times [s], ``(B,)``.
            x: States, ``(B, 13)``.
            u: Actuators, ``(B, 6)``.
            reference: References, ``(B, n_ref)``.

        Returns:
            ``(x, u)``, ``(B, 13)`` and ``(B, 6)``: what the loops return one by one.
        """
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        law = loops[0]._law()
        if any(lp._law() != law for lp in loops):  # differently tuned loops: one by one
            out = [lp(tk, xk, uk, rk)
                   for lp, tk, xk, uk, rk in zip(loops, t, x, u, reference, strict=True)]
            return np.array([o[0] for o in out]), np.array([o[1] for o in out])
        refs = np.array([lp._references(xk, rk)
                         for lp, xk, rk in zip(loops, x, reference, strict=True)])
        return loops[0]._thrust_vector(x, u, refs.reshape(len(loops), 4))
