"""Where the distilled allocator is trained: each vehicle profile's sampling ranges.

The ranges, the state features and the sampler live in the vehicle's profile
(:class:`~tiltbench.vehicles.profile.SamplingProfile`): the quad-plane's are seed 001 Table 5;
the others are documented beside their models (``tiltbench/vehicles/*_profile.py``). The
dataset's cache key is built from the same ranges the sampler reads.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from tiltbench.vehicles.base import Vehicle
from tiltbench.vehicles.profile import SamplingProfile, get_profile


def sampling_profile(vehicle: Vehicle | str) -> SamplingProfile:
    """The vehicle's sampling profile.

    Raises:
        ValueError: for a vehicle whose profile has none.
    """
    sp = get_profile(vehicle).sampling
    if sp is None:
        name = vehicle if isinstance(vehicle, str) else vehicle.name
        raise ValueError(f"vehicle: no sampling ranges for {name!r}")
    return sp


def ranges(vehicle: Vehicle | str) -> Mapping[str, tuple[float, float]]:
    """Documented sampling ranges of a vehicle (uniform)."""
    return sampling_profile(vehicle).ranges


def features(vehicle: Vehicle | str) -> tuple[int, ...]:
    """State indices the vehicle's sampler varies (the network's state features)."""
    return sampling_profile(vehicle).features


def sample(vehicle: Vehicle, rng: np.random.Generator,
           n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Draw ``n`` (state, actuators, demand) samples over the vehicle's ranges.

    Returns:
        ``(x (n, n_x), u0 (n, n_u), v (n, n_v))``, ``v`` absolute demands ``f(x, u0) + Δ``.

    Raises:
        ValueError: for a vehicle without ranges or ``n < 1``.
    """
    return sampling_profile(vehicle).sample(vehicle, rng, n)
