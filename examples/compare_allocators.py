"""Compare allocators on a custom scenario: the quad-plane climbing while it rolls.

    python examples/compare_allocators.py [--seconds 6]

Builds a :class:`~tiltbench.vehicles.scenario.Scenario`, flies it with the vehicle's
classical loop (INDI) and each allocator, and prints tracking, tilt activity and solve time.
"""

from __future__ import annotations

import argparse

import numpy as np

from tiltbench.control.closed_loop import run_closed_loop
from tiltbench.control.registry import classical_controller, classical_outer_loop
from tiltbench.eval import metrics
from tiltbench.eval.runs import build_allocator, tilt_indices
from tiltbench.vehicles import get_profile, make_vehicle
from tiltbench.vehicles.scenario import Scenario


def main() -> None:
    """Run the example (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=6.0)
    a = ap.parse_args()
    veh = make_vehicle("quadplane")
    # roll 15° at 1 s, climb 0.5 m at 2 s; the other channels held
    sc = Scenario("roll_and_climb", ("x", "y", "z", "phi", "theta", "psi"),
                  ((0.0,), (0.0,), (0.0, 2.0), (0.0, 1.0), (0.0,), (0.0,)),
                  ((0.0,), (0.0,), (0.0, -0.5), (0.0, np.radians(15.0)), (0.0,), (0.0,)),
                  a.seconds, commanded=("z", "phi"))
    flight = get_profile(veh).flight
    print(f"{'allocator':<14} {'z RMS [m]':>10} {'phi RMS [deg]':>14} {'tilt var [rad/s]':>17} "
          f"{'solve [µs]':>11}")
    for name in ("piu", "wls", "sqp"):
        log = run_closed_loop(veh, classical_controller(veh), build_allocator(name, veh), sc,
                              envelope=flight.inside, incremental=flight.incremental,
                              outer_loop=classical_outer_loop(veh))
        mse = metrics.tracking_mse(log)
        print(f"{name:<14} {np.sqrt(mse['z']):10.3f} {np.sqrt(mse['phi']):14.2f} "
              f"{metrics.tilt_variation(log, tilt_indices(veh)):17.2f} "
              f"{metrics.solve_time_stats(log)['solve_time_us_median']:11.1f}")


if __name__ == "__main__":
    main()
