"""Gymnasium environment of the dual-axis tilting-rotor quad-plane (seed 001), single and vector.

``tiltbench/QuadPlane-v0``: track position and attitude references in hover (the seed's
flight regime, §4.2: fully actuated, attitude and position independent).

Action space (``Box(-1, 1)``):

* ``action_mode="pseudo"`` — shape ``(6,)``: the INDI pseudo-control of seed 001 eq. 11,
  ``[ẍ, ÿ, z̈]`` earth-frame accelerations scaled by 5 m/s² and ``[ṗ, q̇, ṙ]`` body angular
  accelerations scaled by 20 rad/s² (``pseudo_scale``); the allocator (default ``sqp``, the
  seed's nonlinear allocation; any registry name) inverts it incrementally around the measured
  acceleration of the full model (eqs. 6–9). Zero action is hover.
* ``action_mode="actuator"`` — shape ``(12,)``: ``[Ω1..4, b1..4, g1..4]`` mapped onto their
  ranges (seed 001 Table 2).

Observation (``float32``, shape ``(30,)``): tracking errors ``ref − [x, y, z, φ, θ, ψ]`` (m, rad),
earth-frame velocities and body rates (m/s, rad/s), the references, the actuator positions
normalised to ``[-1, 1]``. Reward: tracking on the commanded channels, cross-coupling on the
others (error scales 1 m and 10°), actuator effort, each in ``info``. Terminated when roll or
pitch pass 75°, the vehicle is 50 m away or a speed/rate passes 30; truncated at the
scenario's end (``"random_steps"`` 10 s by default, or ``"manoeuvre"``, seed 001 §4.4).

Actuator dynamics are seed 001 eqs. 22–24 at 500 Hz, so an allocator's commands are followed
as the vehicle's servos follow them — what makes the WLS oscillation of §4.5 appear.
Options as :mod:`tiltbench.envs.pvtol_env` (faults, disturbances as body moments, noise,
randomisation, vehicle overrides such as ``preset="gen1"``).
"""

from __future__ import annotations

import numpy as np

from tiltbench.envs.core import EnvSpec, TiltbenchEnv, TiltbenchVectorEnv
from tiltbench.envs.scenarios import quadplane_manoeuvre

_DEG = float(np.radians(1.0))

QUADPLANE_SPEC = EnvSpec(
    vehicle="quadplane", channels=("x", "y", "z", "phi", "theta", "psi"),
    state_index=(0, 1, 2, 6, 7, 8), rate_index=(3, 4, 5, 9, 10, 11),
    error_scale=(1.0, 1.0, 1.0, 10 * _DEG, 10 * _DEG, 10 * _DEG),
    random_limits=(2.0, 2.0, 2.0, 20 * _DEG, 20 * _DEG, 30 * _DEG),
    scenarios={"manoeuvre": quadplane_manoeuvre}, pseudo_scale=(5.0, 5.0, 5.0, 20.0, 20.0, 20.0),
    default_allocator="sqp", incremental=True, disturbance_index=(9, 10, 11),
    inertia=("I_xx", "I_yy", "I_zz"),
    angle_envelope={6: 75 * _DEG, 7: 75 * _DEG, 0: 50.0, 1: 50.0, 2: 50.0}, rate_limit=30.0,
    start_jitter=(0.1, 0.1, 0.1, 2 * _DEG, 2 * _DEG, 2 * _DEG), episode_seconds=10.0)
"""The quad-plane environment's channels, scales, envelope and defaults."""


class QuadPlaneEnv(TiltbenchEnv):
    """Quad-plane hover tracking environment (module docstring for spaces and options)."""

    spec_data = QUADPLANE_SPEC


class QuadPlaneVectorEnv(TiltbenchVectorEnv):
    """``num_envs`` quad-planes in numpy, equal step for step to as many :class:`QuadPlaneEnv`."""

    spec_data = QUADPLANE_SPEC
