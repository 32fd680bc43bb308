"""Domain randomisation: a new plant, wind and turbulence drawn for every episode.

A policy trained on the design model alone learns the model's quirks. With
``randomise_plant=spread`` an environment flies, in each episode, one of ``plant_pool``
plants drawn with :func:`~tiltbench.control.plant.draw_plant` from the vehicle's
``PlantProfile`` (parameters, sensor noise and delay, servo offsets and backlash, the
profile's ranges scaled by ``spread``); with ``randomise_wind=speed`` it also meets a steady
horizontal wind of uniform direction and a speed drawn in ``[0, speed]`` [m/s], plus Dryden
turbulence of a ``W_20`` drawn in ``[0, randomise_turbulence]`` [m/s]
(:mod:`tiltbench.control.wind`).

Which plant, and which wind, an episode gets is drawn from the instance's own generator,
so an environment seeded alike flies the same sequence of plants. The pool itself is drawn
from ``default_rng([*plant_seed, TRAINING_STREAM, k])``, a stream no benchmark uses (the
benchmark's drawn plants come from ``default_rng([seed, 7])``,
:func:`tiltbench.eval.runs.plant_seed`): an agent is therefore evaluated on plants it never met in
training. Each plant's dynamics are compiled once (a fraction of a second, then cached on
disk like every model); the pool bounds that cost, and ``plant_pool=1`` trains on one drawn
plant.

Per-episode plants need one instance per environment core (``batch = 1``): the batched core
flies one plant for its whole batch. Train with SB3's ``DummyVecEnv`` or ``SubprocVecEnv``
(``vec_env="dummy"`` / ``"subproc"``; ``tiltbench train`` picks ``dummy`` by itself).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tiltbench.allocators.problem import as_number
from tiltbench.control.flight import Flight
from tiltbench.control.plant import Plant, draw_plant, nominal_plant
from tiltbench.control.wind import INTENSITY, Wind
from tiltbench.vehicles.base import Vehicle

TRAINING_STREAM = 2
"""Entropy word of the training pool's draws (the benchmark's plants use 7)."""

RANDOMISE_KEYS = ("randomise_plant", "plant_pool", "randomise_wind", "randomise_turbulence")
"""The environment options of domain randomisation."""


def turbulence_level(value: Any) -> float:
    """``W_20`` [m/s] of a number or a named level (``"light"``, ``"moderate"``, ``"severe"``).

    Raises:
        ValueError: naming ``randomise_turbulence`` for anything else.
    """
    if isinstance(value, str):
        if value not in INTENSITY:
            raise ValueError(f"randomise_turbulence: expected a W20 in m/s or one of "
                             f"{sorted(INTENSITY)}, got {value!r}")
        return INTENSITY[value]
    return as_number("randomise_turbulence", value, low=0.0)


def check_options(options: Any) -> dict[str, Any]:
    """Validated domain-randomisation options (a mapping of :data:`RANDOMISE_KEYS`).

    Raises:
        ValueError: naming ``randomise`` for a non-mapping or an unknown key, or the option
            for a bad value.
    """
    if not isinstance(options, dict):
        raise ValueError(f"randomise: expected a mapping of {list(RANDOMISE_KEYS)}, got "
                         f"{options!r}")
    unknown = set(options) - set(RANDOMISE_KEYS)
    if unknown:
        raise ValueError(f"randomise: unknown key(s) {sorted(unknown)}; valid: "
                         f"{list(RANDOMISE_KEYS)}")
    for key in ("randomise_plant", "randomise_wind"):
        if key in options:
            as_number(key, options[key], low=0.0)
    if "plant_pool" in options:
        as_number("plant_pool", options["plant_pool"], integer=True, low=1)
    if "randomise_turbulence" in options:
        turbulence_level(options["randomise_turbulence"])
    return dict(options)


class EpisodeDraws:
    """The plant and the wind of each episode (module docstring).

    Args:
        vehicle: The design model.
        dt: Control period [s].
        flight_options: Keyword arguments of every :class:`~tiltbench.control.flight.Flight`
            built (actuator dynamics, incremental, fault).
        spread: Spread of the plant draws (0: the model's parameters, sensors and servos).
        pool: Number of distinct plants.
        seeds: Entropy of the pool's draws (the environment's ``plant_seed``).
        wind_speed: Largest steady horizontal wind [m/s] (0: still air).
        turbulence: Largest ``W_20`` [m/s] (0: none).

    Raises:
        ValueError: naming the option for a negative spread or speed, a pool below 1, or a
            wind for a vehicle that does not fly in the air.
    """

    def __init__(self, vehicle: Vehicle, dt: float, flight_options: dict[str, Any], *,
                 spread: float, pool: int, seeds: list[int], wind_speed: float = 0.0,
                 turbulence: float = 0.0) -> None:
        self.vehicle = vehicle
        self.dt = float(dt)
        self.options = dict(flight_options)
        self.spread = as_number("randomise_plant", spread, low=0.0)
        self.pool = as_number("plant_pool", pool, integer=True, low=1)
        self.wind_speed = as_number("randomise_wind", wind_speed, low=0.0)
        self.turbulence = turbulence_level(turbulence)
        self.windy = self.wind_speed > 0 or self.turbulence > 0
        if self.windy and vehicle.WIND_STATE is None:
            raise ValueError(f"randomise_wind, randomise_turbulence: the {vehicle.name} does "
                             f"not fly in the air (no WIND_STATE)")
        self.plants: list[Plant] = [
            draw_plant(vehicle, np.random.default_rng([*seeds, TRAINING_STREAM, k]),
                       self.spread, dt=self.dt) if self.spread > 0 else nominal_plant(vehicle)
            for k in range(self.pool)]
        self._flights: dict[int, Flight] = {}  # one per plant, in still air (reused)

    def draw(self, rng: np.random.Generator) -> tuple[int, Plant, Flight]:
        """An episode's plant (its index in the pool, the plant with its wind, its flight).

        Draws from ``rng`` the plant's index and, when winds are randomised, the wind's
        direction, speed, turbulence and gust seed, in that order.
        """
        k = int(rng.integers(self.pool))
        plant = self.plants[k]
        if not self.windy:
            flight = self._flights.get(k)
            if flight is None:
                flight = self._flights[k] = Flight(self.vehicle, 1, self.dt, plant=plant,
                                                   **self.options)
            return k, plant, flight
        heading = rng.uniform(0.0, 2.0 * np.pi)
        speed = rng.uniform(0.0, self.wind_speed)
        wind = Wind(mean=[speed * np.cos(heading), speed * np.sin(heading), 0.0],
                    turbulence=float(rng.uniform(0.0, self.turbulence)),
                    seed=int(rng.integers(2**31)))
        plant = plant.with_wind(wind)
        # the compiled dynamics are cached by their code, so a new flight costs milliseconds
        return k, plant, Flight(self.vehicle, 1, self.dt, plant=plant, **self.options)
