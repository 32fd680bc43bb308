"""Gymnasium environment of the tiltrotor (seed 002) at a chosen flight phase, single and vector.

``tiltbench/Tiltrotor-v0``: track roll, pitch and yaw references at one operating point of
seed 002 Table 3 (``phase="vtol"`` by default; ``"transition_1"``, ``"transition_2"``,
``"transition_3"``, ``"level"``), starting from the trim of that phase. The scheduled
VTOL → level transition of §V.B is not an episode of this environment yet.

Action space (``Box(-1, 1)``):

* ``action_mode="pseudo"`` — shape ``(3,)``: body moments ``[M_x, M_y, M_z]`` scaled by
  ``(30, 15, 10)`` N m (``pseudo_scale``; about the hover authority of ``T_n``, ``T_b`` and
  ``A_b``), allocated by ``nullspace`` (seed 002's chain) or any registry name (``edms``…). The
  synchronous thrust ``T_m`` is the outer loop's, as in the seed (it is in no Table 3 channel):
  the environment holds altitude with it in proportion to ``cos A_rl`` and airspeed in
  proportion to ``sin A_rl``.
* ``action_mode="actuator"`` — shape ``(6,)``: ``[T_m, T_n, T_b, A_b, A_t, A_d]`` on their ranges.

Observation (``float32``, ``(15,)``): attitude errors, body rates, the references, actuator
positions normalised to ``[-1, 1]``. Reward: tracking / cross-coupling / effort as the other
environments (error scale 10°). Terminated past 60° of roll or pitch or a body rate of
20 rad/s; truncated after 10 s (``"random_steps"``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tiltbench.envs.core import EnvSpec, TiltbenchEnv, TiltbenchVectorEnv

_DEG = float(np.radians(1.0))
_K_Z, _K_VZ, _K_V = 1.0, 2.0, 0.5  # collective loop gains [1/s², 1/s, 1/s]


def collective_loop(core: Any, i: int, cmd: np.ndarray) -> np.ndarray:
    """``T_m`` from the trim plus altitude (× cos A_rl) and airspeed (× sin A_rl) feedback."""
    veh, x = core.vehicle, core.x[i]
    p = veh.params
    tilt = x[12]
    dz = x[2] - core.x_trim[2]
    sink = _K_Z * dz + _K_VZ * x[5]  # NED: positive when below or sinking
    speed_err = _K_V * (np.linalg.norm(core.x_trim[3:6]) - np.linalg.norm(x[3:6]))
    correction = p.mass * (sink * np.cos(tilt) + speed_err * np.sin(tilt)) / 2.0
    out = cmd.copy()
    out[0] = np.clip(core.u_trim[0] + correction, veh.lower[0], veh.upper[0])
    return out


TILTROTOR_SPEC = EnvSpec(
    vehicle="tiltrotor", channels=("phi", "theta", "psi"), state_index=(6, 7, 8),
    rate_index=(9, 10, 11), error_scale=(10 * _DEG,) * 3,
    random_limits=(10 * _DEG, 10 * _DEG, 20 * _DEG), scenarios={},
    pseudo_scale=(30.0, 15.0, 10.0), default_allocator="nullspace", incremental=False,
    disturbance_index=(9, 10, 11), inertia=("J_x", "J_y", "J_z"),
    angle_envelope={6: 60 * _DEG, 7: 60 * _DEG}, rate_limit=20.0,
    start_jitter=(1 * _DEG,) * 3, episode_seconds=10.0, outer_loop=collective_loop)
"""The tiltrotor environment's channels, scales, envelope, defaults and collective loop."""


def _with_phase(kwargs: dict[str, Any]) -> dict[str, Any]:
    phase = kwargs.pop("phase", "vtol")
    out = dict(kwargs)
    out["trim"] = {"phase": phase}
    return out


class TiltrotorEnv(TiltbenchEnv):
    """Tiltrotor attitude tracking at a flight phase (module docstring for spaces, options)."""

    spec_data = TILTROTOR_SPEC

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        super().__init__(render_mode=render_mode, **_with_phase(kwargs))


class TiltrotorVectorEnv(TiltbenchVectorEnv):
    """``num_envs`` tiltrotors in numpy, equal step for step to as many :class:`TiltrotorEnv`."""

    spec_data = TILTROTOR_SPEC

    def __init__(self, num_envs: int = 1, render_mode: str | None = None,
                 **kwargs: Any) -> None:
        super().__init__(num_envs=num_envs, render_mode=render_mode, **_with_phase(kwargs))
