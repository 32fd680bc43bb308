"""tiltbench: control allocation for over-actuated tilt-rotor aircraft.

Vehicle models (:mod:`tiltbench.vehicles`), allocators (:mod:`tiltbench.allocators`),
controllers and the closed loop (:mod:`tiltbench.control`) and Gymnasium environments
(:mod:`tiltbench.envs`, registered on import) for the PVTOL bench, the dual-axis tilting-rotor
quad-plane and the tiltrotor of the seed papers.
"""

__version__ = "0.1.0"

from tiltbench.cache import point_numba_here as _point_numba_here

_point_numba_here()  # before anything imports numba: its kernels cache in the user folder

from tiltbench.envs import register_envs as _register_envs  # noqa: E402

_register_envs()
