"""Gymnasium environment of the PVTOL bench (seed 000), single and vectorised.

``tiltbench/PVTOL-v0``: track pitch and yaw references on the n-rotor PVTOL bench.

Action space (``Box(-1, 1)``):

* ``action_mode="pseudo"`` — shape ``(2,)``: the virtual moments ``[M_des, N_des]`` scaled by
  ``pseudo_scale`` (0.1 N m); an allocator from the registry (default ``svd``) turns them into
  actuator commands at every step;
* ``action_mode="actuator"`` — shape ``(2n,)``: ``[T_1, δ_1, …]`` mapped linearly onto the
  actuator ranges.

Actions outside ``[-1, 1]`` act exactly as the bound; NaN or a wrong shape raises ``ValueError``.

Observation (``float32``, shape ``(6 + 2n,)``): pitch and yaw tracking errors
``θ_ref − θ``, ``ψ_ref − ψ`` [rad]; pitch and yaw rates ``q``, ``r`` [rad/s] (angles and rates
with optional Gaussian noise ``observation_noise`` = (angle std [rad], rate std [rad/s])); the
references ``θ_ref``, ``ψ_ref`` [rad]; the actuator positions normalised to ``[-1, 1]``.

Reward: ``r = tracking + cross_coupling + effort + termination``, each term in ``info``:
``tracking = −w_track Σ_commanded (e / 10°)²``, ``cross_coupling = −w_cc Σ_others (e / 10°)²``
(the axes the scenario does not command, seed 000 Table 5), ``effort = −w_effort ·
mean(((u − u_trim) / half-travel)²)``, and on leaving the envelope ``termination =
−termination_penalty × (steps left in the episode)`` (default 4 per step, a sustained 20°
error), so that ending an episode early never beats flying it badly.

Episodes: the scenario (``"random_steps"`` by default; ``"pitch_steps"``/``"yaw_steps"`` of
seed 000 §3.1 or a :class:`~tiltbench.envs.scenarios.Scenario`) sets the references and the
length; ``truncated`` at its end (or ``max_episode_steps``); ``terminated`` when the bench
leaves its envelope (``|θ| > 45°`` or ``|ψ| > 120°`` or a rate above 20 rad/s) or the state is
not finite.

Also: actuator dynamics at the control rate (``actuator_dynamics``), their per-episode
randomisation (``randomise_actuators`` = relative spread), external moments
(``disturbance`` = constant ``(M, N)`` [N m] plus white ``disturbance_std``), an actuator fault
at a time (``fault={"actuator": j, "time": t, "kind": "failed" | "stuck" | "loss",
"value": h}``, told to the allocator when ``fault_known``) and vehicle overrides
(``n_rotors=4``, ``I_yy=…``).
"""

from __future__ import annotations

import numpy as np

from tiltbench.envs.core import EnvSpec, TiltbenchEnv, TiltbenchVectorEnv
from tiltbench.envs.scenarios import PVTOL_SCENARIOS

PVTOL_SPEC = EnvSpec(
    vehicle="pvtol", channels=("theta", "psi"), state_index=(0, 1), rate_index=(2, 3),
    error_scale=(float(np.radians(10.0)),) * 2,
    random_limits=(float(np.radians(20.0)), float(np.radians(30.0))),
    scenarios=PVTOL_SCENARIOS, pseudo_scale=(0.1, 0.1), default_allocator="svd",
    incremental=False, disturbance_index=(2, 3), inertia=("I_yy", "I_zz"),
    angle_envelope={0: float(np.radians(45.0)), 1: float(np.radians(120.0))}, rate_limit=20.0,
    start_jitter=(float(np.radians(2.0)),) * 2, episode_seconds=20.0)
"""The PVTOL environment's channels, scales, envelope and defaults."""


class PVTOLEnv(TiltbenchEnv):
    """PVTOL bench tracking environment (module docstring for spaces, reward and options)."""

    spec_data = PVTOL_SPEC


class PVTOLVectorEnv(TiltbenchVectorEnv):
    """``num_envs`` PVTOL benches in numpy, equal step for step to as many :class:`PVTOLEnv`."""

    spec_data = PVTOL_SPEC
