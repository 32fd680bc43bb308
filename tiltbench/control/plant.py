"""The aircraft actually flown, when it is not the model the loop was designed on.

Every allocator and controller is built on a vehicle *model*. A :class:`Plant` is what the
flight step (:class:`~tiltbench.control.flight.Flight`) integrates instead: a vehicle whose
parameters differ (mass, inertia, thrust and torque coefficients, arms, CoG, friction — drawn
by :func:`~tiltbench.vehicles.profile.perturbed` from the profile's ``PlantProfile``),
plus what no model parameter describes:

- **sensors**: white noise on every state the loop measures and a delay of whole control
  periods (the controller, the allocator's state and the observations see the measured
  state; the metrics the true one);
- **servos**: a constant zero offset and a backlash dead band on every angle actuator
  (the loop believes the servo sits where its model says; the airframe gets the offset,
  lagging position);
- **wind**: a steady wind plus Dryden turbulence (:mod:`tiltbench.control.wind`) for a
  vehicle that flies in the air (``Vehicle.WIND_STATE``); the loop's model knows nothing of
  it. :func:`draw_plant` draws none: a wind is asked for (``with_wind``, or ``wind=`` of the
  environments).

The INDI measurement (seed 001 eq. 6) is taken on the plant, at the true state and the
physical actuator positions: it is what an IMU would measure. :func:`draw_plant` draws all of
it from one generator; ``spread = 0`` gives the model itself, and flying it reproduces the
nominal loop exactly (tested).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tiltbench.control.wind import Wind
from tiltbench.vehicles.base import Vehicle
from tiltbench.vehicles.profile import perturbed, plant_profile


@dataclass(frozen=True)
class Plant:
    """The aircraft a loop flies (module docstring).

    Attributes:
        vehicle: The physics integrated (parameters possibly off the model's).
        sensor_noise: Standard deviation of each state's measurement noise, ``(n_x,)``.
        sensor_delay: Measurement delay [control periods].
        servo_offset: Constant offset added to each actuator's position [rad], ``(n_u,)``.
        backlash: Dead band of each actuator [rad], ``(n_u,)`` (0: none).
        seed: Seed of the measurement-noise generator.
        spread: The spread it was drawn with (None: built by hand).
        changes: ``parameter → (model value, plant value)`` for every parameter that differs.
        wind: The air the aircraft flies in (:class:`~tiltbench.control.wind.Wind`, or its
            dict; None: still air).
        noise_correlation: Correlation time of each state's measurement error [s], ``(n_x,)``
            (empty or 0: white noise, each period's error independent). A navigation
            estimator's output errs slowly (its error is a first-order Gauss–Markov process of
            standard deviation ``sensor_noise`` and this time constant), a gyro's rate nearly
            white.
        imu_delay: Delay of INDI's measured pseudo-control [control periods]: the IMU's
            accelerations and the actuator feedback reach the incremental law this many
            periods late (their filtering and transport; 0: the airframe's acceleration now).
    """

    vehicle: Vehicle
    sensor_noise: np.ndarray
    sensor_delay: int = 0
    servo_offset: np.ndarray = field(default_factory=lambda: np.zeros(0))
    backlash: np.ndarray = field(default_factory=lambda: np.zeros(0))
    seed: int = 0
    spread: float | None = None
    changes: dict[str, tuple[Any, Any]] = field(default_factory=dict)
    wind: Wind | None = None
    noise_correlation: np.ndarray = field(default_factory=lambda: np.zeros(0))
    imu_delay: int = 0

    def __post_init__(self) -> None:
        veh = self.vehicle
        wind = Wind.parse(self.wind)
        if wind is not None and veh.WIND_STATE is None:
            raise ValueError(f"wind: the {veh.name} does not fly in the air (no WIND_STATE)")
        object.__setattr__(self, "wind", wind)
        for name, n in (("sensor_noise", veh.n_x), ("servo_offset", veh.n_u),
                        ("backlash", veh.n_u), ("noise_correlation", veh.n_x)):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.size == 0:
                arr = np.zeros(n)
            if arr.shape != (n,) or not np.all(np.isfinite(arr)):
                raise ValueError(f"{name}: expected {n} finite values, got shape {arr.shape}")
            object.__setattr__(self, name, arr)
        if np.any(self.sensor_noise < 0) or np.any(self.backlash < 0) or \
                np.any(self.noise_correlation < 0):
            raise ValueError("sensor_noise, backlash, noise_correlation: must be non-negative")
        for name in ("sensor_delay", "imu_delay"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"{name}: expected a whole number of periods >= 0, got "
                                 f"{value!r}")

    @property
    def senses(self) -> bool:
        """Whether the measured state (or INDI's measurement) differs from the true one."""
        return self.sensor_delay > 0 or self.imu_delay > 0 or bool(np.any(self.sensor_noise > 0))

    @property
    def servos(self) -> bool:
        """Whether the airframe's actuator positions differ from the loop's."""
        return bool(np.any(self.servo_offset != 0) or np.any(self.backlash > 0))

    def describe(self) -> dict[str, Any]:
        """JSON-ready description: what differs from the model, and by how much."""
        veh = self.vehicle
        return {
            "spread": self.spread, "seed": self.seed,
            "parameters": {k: {"model": _json(m), "plant": _json(p)}
                           for k, (m, p) in self.changes.items()},
            "sensor_delay_periods": self.sensor_delay,
            **({"imu_delay_periods": self.imu_delay} if self.imu_delay else {}),
            "sensor_noise": {veh.state_names[i]: float(s)
                             for i, s in enumerate(self.sensor_noise) if s > 0},
            **({"noise_correlation_s": {veh.state_names[i]: float(c) for i, c in enumerate(
                self.noise_correlation) if c > 0}} if np.any(self.noise_correlation > 0) else {}),
            "servo_offset_rad": {veh.actuator_names[j]: float(o)
                                 for j, o in enumerate(self.servo_offset) if o != 0},
            "backlash_rad": {veh.actuator_names[j]: float(b)
                             for j, b in enumerate(self.backlash) if b > 0},
            **({} if self.wind is None else {"wind": self.wind.describe()}),
        }

    def with_wind(self, wind: Any) -> Plant:
        """This plant in a wind (a :class:`~tiltbench.control.wind.Wind` or its dict)."""
        return dataclasses.replace(self, wind=Wind.parse(wind))


def _json(value: Any) -> Any:
    """A parameter value as JSON holds it: tuples become lists.

    A record read back from ``results.json`` then equals the one in memory.
    """
    return [_json(v) for v in value] if isinstance(value, (tuple, list)) else value


def nominal_plant(vehicle: Vehicle) -> Plant:
    """The model itself: no parameter, sensor or servo difference."""
    return Plant(vehicle, np.zeros(vehicle.n_x), 0, np.zeros(vehicle.n_u),
                 np.zeros(vehicle.n_u), spread=0.0)


def _changes(model: Vehicle, plant: Vehicle) -> dict[str, tuple[Any, Any]]:
    a, b = dataclasses.asdict(model.params), dataclasses.asdict(plant.params)
    return {k: (a[k], b[k]) for k in a if a[k] != b[k]}


def profile_noise(vehicle: Vehicle, spread: float = 1.0) -> np.ndarray:
    """The measurement-noise standard deviations of the vehicle's profile, ``(n_x,)``.

    ``PlantProfile.sensor_noise`` scaled by ``spread`` (0 where the profile names none).
    """
    noise = np.zeros(vehicle.n_x)
    for i, s in plant_profile(vehicle, spread).sensor_noise.items():
        noise[i] = spread * s
    return noise


def draw_plant(vehicle: Vehicle, rng: np.random.Generator, spread: float = 1.0, *,
               dt: float | None = None, parameters: bool = True, sensors: bool = True,
               servos: bool = True) -> Plant:
    """A plausible real aircraft for a model, from its profile's ``PlantProfile``.

    Args:
        vehicle: The design model.
        rng: Random generator: parameters, servo offsets and the noise seed come from it.
        spread: Scale of the profile's ranges (1: typical; 0: the model).
        dt: Control period [s] the delay is counted in (default the vehicle's).
        parameters: Perturb the physical parameters.
        sensors: Add measurement noise and delay.
        servos: Add servo offsets and backlash.

    Raises:
        ValueError: for a negative spread or a vehicle whose profile has no ``plant``.
    """
    prof = plant_profile(vehicle, spread)
    dt = vehicle.control_dt if dt is None else float(dt)
    phys = perturbed(vehicle, rng, spread) if parameters else vehicle
    noise = profile_noise(vehicle, spread) if sensors else np.zeros(vehicle.n_x)
    delay = int(round(spread * prof.sensor_delay / dt)) if sensors else 0
    angle = np.array([unit == "rad" for unit in vehicle.actuator_units])
    offset = np.zeros(vehicle.n_u)
    backlash = np.zeros(vehicle.n_u)
    if servos:
        draw = rng.uniform(-1.0, 1.0, vehicle.n_u)
        offset = np.where(angle, spread * prof.servo_offset * draw, 0.0)
        backlash = np.where(angle, spread * prof.backlash, 0.0)
    seed = int(rng.integers(2**31))
    return Plant(phys, noise, delay, offset, backlash, seed=seed, spread=float(spread),
                 changes=_changes(vehicle, phys))
