"""tiltbench: control allocation for over-actuated tilt-rotor aircraft.

Vehicle models (:mod:`tiltbench.vehicles`) and allocators (:mod:`tiltbench.allocators`) for the
PVTOL bench, the dual-axis tilting-rotor quad-plane and the tiltrotor of the seed papers.
"""

__version__ = "0.1.0"
