"""The batched environment core shared by every vehicle's single and vector environment.

One :class:`VehicleEnvCore` steps ``batch`` independent instances (each with its own random
generator, allocator, outer loop, scenario and actuator state) through the package's one flight
step (:class:`~tiltbench.control.flight.Flight`, also under
:func:`~tiltbench.control.closed_loop.run_closed_loop`): allocator with ``dt`` (pseudo mode) or
raw commands, faults and disturbances, actuator dynamics, the compiled RK4 of the full
dynamics. The vehicle's profile (:class:`~tiltbench.vehicles.profile.EnvProfile`) says what
differs between vehicles; the reward is the declared terms of :mod:`tiltbench.envs.rewards`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numba
import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import VectorEnv
from gymnasium.vector.utils import batch_space

from tiltbench.allocators import Allocator, make_allocator
from tiltbench.allocators.batch import BatchAllocator
from tiltbench.control.flight import Flight
from tiltbench.control.plant import Plant, draw_plant, nominal_plant
from tiltbench.control.registry import make_outer_loop
from tiltbench.envs import rewards
from tiltbench.envs.config import EnvConfig
from tiltbench.envs.period import (
    PERIOD,
    fly_period,
    lookup_references,
    observe_rows,
    post_step,
)
from tiltbench.envs.randomise import EpisodeDraws
from tiltbench.envs.render import close_figure, render_vehicle
from tiltbench.envs.residual import ResidualLoop
from tiltbench.envs.rewards import KERNEL_SIGNALS, RewardTerm, StepSignals, resolve_weights
from tiltbench.vehicles import get_profile, make_vehicle
from tiltbench.vehicles.scenario import Scenario, random_steps


def _store_table(times: np.ndarray, values: np.ndarray, i: int, ts: Any, vs: Any
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Write instance ``i``'s switching times and values into padded ``(batch, n, k)`` tables.

    Times past the last switch are ``inf``; ``k`` grows when needed. Returns the tables.
    """
    k = max((len(t) for t in ts), default=1)
    if k > times.shape[2]:
        grow = k - times.shape[2]
        nb, n = times.shape[:2]
        times = np.concatenate([times, np.full((nb, n, grow), np.inf)], 2)
        values = np.concatenate([values, np.zeros((nb, n, grow))], 2)
    times[i] = np.inf
    values[i] = 0.0
    for c, (t, v) in enumerate(zip(ts, vs, strict=True)):
        times[i, c, :len(t)] = t
        values[i, c, :len(v)] = v
    return times, values


def check_action(action: Any, n: int, batch: int | None = None) -> np.ndarray:
    """Validate an action (``(n,)`` or ``(batch, n)``), clip it to [-1, 1] and return it.

    Raises:
        ValueError: for a wrong shape or a NaN/infinite entry.
    """
    a = np.asarray(action)
    if a.dtype.kind not in "fiu":
        raise ValueError(f"action: expected real numbers, got dtype {a.dtype}")
    a = a.astype(np.float64, copy=False)
    want = (n,) if batch is None else (batch, n)
    if a.shape != want:
        raise ValueError(f"action: expected shape {want}, got {a.shape}")
    out = np.empty(want)
    if not _clip_unit(a.reshape(-1), out.reshape(-1)):
        raise ValueError("action: contains NaN or infinite values")
    return out


_FLOATS = (np.dtype(np.float32), np.dtype(np.float64))


@numba.njit(cache=True)
def _clip_unit(a, out):  # pragma: no cover
    """``out = clip(a, −1, 1)``; False when ``a`` holds a NaN or an infinity."""
    for i in range(a.shape[0]):
        v = a[i]
        if not np.isfinite(v):
            return False
        out[i] = min(max(v, -1.0), 1.0)
    return True


class VehicleEnvCore:
    """Batched simulation behind both the single and the vector environment of a vehicle.

    Every instance has its own random generator, allocator, outer loop and scenario, so a batch
    of ``N`` evolves exactly as ``N`` single environments seeded alike. The flight itself is
    the package's one flight step (:class:`~tiltbench.control.flight.Flight`); what differs
    between vehicles comes from their profile's :class:`~tiltbench.vehicles.profile.EnvProfile`.
    In pseudo mode a batch allocates every instance in one compiled call where the allocator
    has a compiled row solve (``wls``, ``sqp``, ``svd``, ``neural``, …:
    :class:`~tiltbench.allocators.batch.BatchAllocator`, equal to the calls one by one).

    The options are one validated :class:`~tiltbench.envs.config.EnvConfig` (``config``);
    the core builds from it the flight, the reward, the allocators and the buffers of a step
    (each in a method of its own below), then steps.

    Args:
        vehicle: Registered vehicle name.
        batch: Number of instances.
        **options: The fields of :class:`~tiltbench.envs.config.EnvConfig` (the options of
            ``gym.make``), and vehicle parameter overrides (and the profile's trim options).

    Raises:
        ValueError: naming the option, for a bad option.
    """

    def __init__(self, vehicle: str, batch: int, **options: Any) -> None:
        cfg = self.config = EnvConfig.from_options(options)
        self.profile = get_profile(vehicle)
        spec = self.spec = self.profile.env
        overrides = dict(cfg.overrides)
        if isinstance(cfg.scenario, Scenario):  # a scenario's own vehicle, the user's over it
            overrides = {**dict(cfg.scenario.vehicle_overrides), **overrides}
        trim_kw = {k: overrides.pop(k, d) for k, d in spec.trim_options.items()}
        veh = self.vehicle = make_vehicle(self.profile.name, **overrides)
        self.batch = batch
        self.action_mode = cfg.flown_mode  # the residual mode flies its correction's space
        self.mode = cfg.action_mode
        self.dt = veh.control_dt if cfg.control_dt is None else float(cfg.control_dt)
        self._check_scenario(cfg.scenario)
        self.scenario_spec = cfg.scenario
        self.hold_fraction = cfg.hold_fraction
        self.action_repeat = cfg.action_repeat
        self._held_obs: dict[int, np.ndarray] = {}
        self.spread = cfg.randomise_actuators
        self.obs_noise, self.disturbance = cfg.per_axis(len(spec.disturbance_index))
        self.disturbance_std = cfg.disturbance_std
        self._build_flight(cfg, veh)
        self._build_reward(cfg)
        self.x_trim, self.u_trim = veh.trim(**trim_kw)
        self.v_offset = (np.asarray(veh.pseudo_control(self.x_trim, self.u_trim), dtype=float)
                         if spec.pseudo_about_trim else None)
        self.half = 0.5 * (veh.upper - veh.lower)
        self.mid = 0.5 * (veh.upper + veh.lower)
        self.about_trim = bool(cfg.actuator_about_trim)
        self.action_centre = np.asarray(self.u_trim, float).copy() if self.about_trim \
            else self.mid
        self.n_action = veh.n_v if self.action_mode == "pseudo" else veh.n_u
        self._n_outer_obs = spec.outer_observation_size if self.n_outer else 0
        self.n_obs = 2 * len(spec.channels) + len(spec.rate_index) + veh.n_u \
            + self._n_outer_obs
        self._inertia = np.array([getattr(veh.params, nm) for nm in spec.inertia])
        self._build_allocators(cfg)
        # the previous commands, kept only for a weighted action_rate term (its only reader)
        self._track_rate = self.weights["action_rate"] != 0.0
        self._prev_command = np.tile(np.asarray(self.u_trim, float), (batch, 1))
        self.rngs: list[np.random.Generator] = [np.random.default_rng() for _ in range(batch)]
        for i in range(batch):  # a valid state before the first reset, drawing no noise
            self.flight.reset_instance(i, self.x_trim, self.u_trim, measure=False)
        self._build_buffers()

    def _check_scenario(self, scenario: str | Scenario) -> None:
        """Check the scenario against the profile and set ``n_outer`` (outer channels)."""
        spec = self.spec
        if isinstance(scenario, str) and scenario != "random_steps" and \
                scenario not in spec.scenarios:
            raise ValueError(f"scenario: unknown {scenario!r}; use 'random_steps', "
                             f"{sorted(spec.scenarios)} or a Scenario")
        self.n_outer = len(spec.outer_channels) if spec.follows_outer(scenario) else 0
        if self.n_outer and self.action_mode != "pseudo":
            name = scenario if isinstance(scenario, str) else scenario.name
            raise ValueError(f"scenario: {name!r} gives references to the outer loop "
                             f"({', '.join(spec.outer_channels)}), which flies in "
                             f"action_mode='pseudo' only")

    def _build_flight(self, cfg: EnvConfig, veh: Any) -> None:
        """The plant (fixed, or drawn per episode) and the flight step of the batch."""
        plant = cfg.plant
        if plant is not None and not isinstance(plant, Plant):
            plant = draw_plant(veh, np.random.default_rng(cfg.plant_seed), float(plant),
                               dt=self.dt)
        if cfg.wind is not None:
            plant = (nominal_plant(veh) if plant is None else plant).with_wind(cfg.wind)
        self.plant = plant
        options = dict(actuator_dynamics=cfg.actuator_dynamics,
                       incremental=self.spec.incremental, fault=cfg.fault,
                       fault_known=cfg.fault_known)
        self.draws: EpisodeDraws | None = None
        self.plant_index = -1  # the episode's plant in the pool (-1: no randomisation)
        if cfg.randomised:
            if self.batch != 1:
                raise ValueError("randomise_plant: per-episode plants need one instance per "
                                 "core (batch=1); train with vec_env='dummy' or 'subproc'")
            self.draws = EpisodeDraws(veh, self.dt, options, spread=cfg.randomise_plant,
                                      pool=cfg.plant_pool, seeds=cfg.plant_seed,
                                      wind_speed=cfg.randomise_wind,
                                      turbulence=cfg.randomise_turbulence)
        self.flight = Flight(veh, self.batch, self.dt, plant=plant, **options)
        self.fault = self.flight.fault
        self.pseudo_scale = cfg.per_channel(
            "pseudo_scale", self.spec.pseudo_scale if cfg.pseudo_scale is None
            else cfg.pseudo_scale, veh.n_v)

    def _build_reward(self, cfg: EnvConfig) -> None:
        """Reference limits, error scales, the reward's weights and the episode length."""
        spec = self.spec
        n_ch = len(spec.channels)
        limits = spec.random_limits if cfg.random_limits is None else cfg.random_limits
        self.random_limits = cfg.per_channel("random_limits", limits, n_ch)
        if not np.all(np.isfinite(self.random_limits) & (self.random_limits >= 0)):
            raise ValueError("random_limits: must be finite and non-negative")
        scale = spec.error_scale if cfg.error_scale is None else cfg.error_scale
        self.error_scale = cfg.per_channel("error_scale", scale, n_ch)
        if not np.all(np.isfinite(self.error_scale) & (self.error_scale > 0)):
            raise ValueError(f"error_scale: must be finite and positive, got "
                             f"{cfg.error_scale!r}")
        self.weights = resolve_weights(
            cfg.reward_weights, cfg.termination_penalty,
            {"termination": rewards.termination_weight(self.random_limits, self.error_scale)})
        self._neg_w = np.zeros(len(KERNEL_SIGNALS))
        self._kernel_terms: list[tuple[str, int]] = []
        self._other_terms: list[tuple[str, RewardTerm, float]] = []
        for term in rewards.REWARD_TERMS:  # the declaration order is the info order
            if term.signal is not None:
                k = KERNEL_SIGNALS.index(term.signal)
                self._neg_w[k] = -self.weights[term.name]
                self._kernel_terms.append((f"reward_{term.name}", k))
            else:
                self._other_terms.append((f"reward_{term.name}", term,
                                          float(self.weights[term.name])))
        scenario = cfg.scenario
        seconds = spec.episode_seconds if cfg.episode_seconds is None \
            else float(cfg.episode_seconds)
        if isinstance(scenario, Scenario):
            self.max_steps = int(round(scenario.duration / self.dt))
        elif isinstance(scenario, str) and scenario in spec.scenarios:
            self.max_steps = int(round(spec.scenarios[scenario]().duration / self.dt))
        else:
            self.max_steps = int(round(seconds / self.dt))
        if cfg.max_episode_steps is not None:
            self.max_steps = int(cfg.max_episode_steps)

    def _build_allocators(self, cfg: EnvConfig) -> None:
        """Pseudo mode's allocators and outer loops, and the residual mode's classical loop."""
        spec, veh, batch = self.spec, self.vehicle, self.batch
        allocator = spec.default_allocator if cfg.allocator is None else cfg.allocator
        self.outer_loops: list[Any] = []
        if self.action_mode == "pseudo":
            self.allocators = [allocator if isinstance(allocator, Allocator)
                               else make_allocator(allocator, veh) for _ in range(batch)]
            if batch > 1 and isinstance(allocator, Allocator):
                raise ValueError("allocator: pass a name for a vector env (one allocator each)")
            # a batch solves its rows in one compiled call (built on first use, about 3 s);
            # a single env keeps the single-call path, which is as fast for one row
            self.batch_allocator = BatchAllocator(self.allocators, compiled=batch > 1)
            if spec.outer_loop is not None:
                options = {**spec.outer_loop_options,
                           **(spec.outer_reference_options if self.n_outer else {})}
                self.outer_loops = [make_outer_loop(spec.outer_loop, veh, self.dt, **options)
                                    for _ in range(batch)]
        else:
            self.allocators = []
        self.residual = ResidualLoop(self, cfg.residual_scale, allocator if isinstance(
            allocator, str) else None, cfg.residual_channels) if cfg.residual else None

    def _build_buffers(self) -> None:
        """The reference tables, index arrays and reusable buffers of a step."""
        spec, batch, veh = self.spec, self.batch, self.vehicle
        n_ch = len(spec.channels)
        self.scenarios: list[Scenario] = [None] * batch  # type: ignore[list-item]
        # references of every instance as padded step tables (vectorised lookup)
        self._ref_t = np.full((batch, n_ch, 1), np.inf)
        self._ref_v = np.zeros((batch, n_ch, 1))
        self._mask = np.zeros((batch, n_ch), dtype=bool)
        self._linear = np.zeros(batch, dtype=bool)
        self._oref_t = np.full((batch, self.n_outer, 1), np.inf)
        self._oref_v = np.zeros((batch, self.n_outer, 1))
        self._outer_idx = np.array(list(spec.outer_channels.values()), dtype=np.int64)
        # index arrays for the compiled step kernels
        self._state_idx = np.array(spec.state_index, dtype=np.int64)
        self._rate_idx = np.array(spec.rate_index, dtype=np.int64)
        self._dist_idx = list(spec.disturbance_index)
        self._env_idx = np.array(list(spec.envelope), dtype=np.int64)
        self._env_lim = np.array(list(spec.envelope.values()), dtype=float)
        self._ref_now: np.ndarray | None = None  # references after the last step
        self._noisy = bool(np.any(self.obs_noise > 0))
        self._rate_limit = float(spec.rate_limit)
        self._disturbed = bool(self.disturbance_std > 0 or np.any(self.disturbance != 0))
        self._fresh_obs: np.ndarray | None = None  # the last period's, until a reset
        self._float_keys = frozenset(["time"] + [k for k, _ in self._kernel_terms]
                                     + [k for k, *_ in self._other_terms])
        self._lower, self._upper = veh.lower, veh.upper
        self._zero_term = np.zeros(batch)
        self._zero_term.flags.writeable = False
        self._no_obs = np.empty((1, 1), np.float32)
        self._all_active = np.ones(batch, bool)  # every instance steps (read-only)
        self._all_active.flags.writeable = False
        self._all_rows = np.arange(batch)
        self._all_rows.flags.writeable = False
        self._no_status = np.full(batch, "", dtype=object)
        self._no_status.flags.writeable = False
        self._kernel_keys = [key for key, _ in self._kernel_terms]
        if [k for _, k in self._kernel_terms] != list(range(len(KERNEL_SIGNALS))):
            raise RuntimeError("rewards.REWARD_TERMS must declare the kernel's terms in "
                               "KERNEL_SIGNALS order (info takes the kernel's rows in turn)")
        self._unused_terms = ({key: self._zero_term for key, *_ in self._other_terms}
                              if all(w == 0.0 for *_, w in self._other_terms) else None)
        self._period: Any = None  # envs.period.PeriodConstants, built on first use

    def __getstate__(self) -> dict[str, Any]:
        """Pickle without the period's record (rebuilt on use)."""
        return {**self.__dict__, "_period": None}

    # -- the flight's state, for readers of the core -----------------------------------------
    @property
    def x(self) -> np.ndarray:
        """States, ``(batch, n_x)``."""
        return self.flight.x

    @property
    def u(self) -> np.ndarray:
        """Actuator positions, ``(batch, n_u)``."""
        return self.flight.u

    @property
    def steps(self) -> np.ndarray:
        """Steps since each instance's reset, ``(batch,)``."""
        return self.flight.steps

    # -- episodes ----------------------------------------------------------------------
    def reset_instance(self, i: int, start: str = "jittered") -> None:
        """Start a new episode for instance ``i`` with its generator.

        Args:
            i: The instance.
            start: ``"jittered"``: the trim perturbed by the profile's ``start_jitter``
                (uniform, drawn from the instance's generator); ``"trim"``: the trim itself,
                with no draw, so the generator's later draws (the randomised actuators) are
                those of a classical loop seeded alike (:func:`check_start`).
        """
        if start not in RESET_OPTIONS["start"]:
            raise ValueError(f"start: must be one of {list(RESET_OPTIONS['start'])}, "
                             f"got {start!r}")
        veh, rng = self.vehicle, self.rngs[i]
        chosen = self.scenario_spec
        if isinstance(chosen, Scenario):
            self.scenarios[i] = chosen
        elif chosen == "random_steps":
            self.scenarios[i] = random_steps(rng, self.spec.channels,
                                             self.random_limits,
                                             self.max_steps * self.dt,
                                             hold_fraction=self.hold_fraction)
        else:
            self.scenarios[i] = self.spec.scenarios[chosen]()
        self._store_references(i, self.scenarios[i])
        x = self.x_trim.copy()
        if start == "jittered":
            jitter = np.asarray(self.spec.start_jitter, dtype=float)
            x[list(self.spec.state_index)] += rng.uniform(-1, 1, len(jitter)) * jitter
        self._ref_now = None
        self._fresh_obs = None
        self._period = None  # rebuilt on the next period
        self._held_obs.pop(i, None)
        if self.draws is not None:  # domain randomisation: this episode's aircraft
            self.plant_index, self.plant, self.flight = self.draws.draw(rng)
        scales = None
        if self.spread > 0:
            scales = rng.uniform(1 - self.spread, 1 + self.spread, (3, veh.n_u))
        self.flight.reset_instance(i, x, self.u_trim, scales)
        self._prev_command[i] = self.u_trim
        if self.allocators:
            self.batch_allocator.reset(i)
        if self.outer_loops:
            self.outer_loops[i].reset()
        if self.residual is not None:
            self.residual.reset(i)

    def _store_references(self, i: int, sc: Scenario) -> None:
        n_ch = len(self.spec.channels)
        self._check_channels(sc)
        self._ref_t, self._ref_v = _store_table(self._ref_t, self._ref_v, i,
                                                sc.times[:n_ch], sc.values[:n_ch])
        if self.n_outer:
            self._oref_t, self._oref_v = _store_table(self._oref_t, self._oref_v, i,
                                                      sc.times[n_ch:], sc.values[n_ch:])
        self._mask[i] = sc.commanded_mask[:n_ch]
        self._linear[i] = sc.interpolation == "linear"

    def _check_channels(self, sc: Scenario) -> None:
        """A scenario flies the env's channels, then (all or none of) its outer channels."""
        spec = self.spec
        expected = tuple(spec.channels) + (tuple(spec.outer_channels) if self.n_outer else ())
        if tuple(sc.channels) != expected:
            outer = tuple(spec.outer_channels)
            also = f" (or {expected + outer}, the outer loop's too)" if outer and \
                not self.n_outer else ""
            raise ValueError(f"scenario: channels {sc.channels} for an environment of "
                             f"{expected}{also}")

    def outer_references(self) -> np.ndarray:
        """References of the outer channels now, ``(batch, n_outer)`` (empty without them)."""
        out = np.empty(self._oref_t.shape[:2])
        lookup_references(self._oref_t, self._oref_v, self.steps * self.dt, self._linear, out)
        return out

    # -- stepping -------------------------------------------------------------------------
    def references(self) -> np.ndarray:
        """Current references, shape ``(batch, n_channels)``."""
        out = np.empty(self._ref_t.shape[:2])
        lookup_references(self._ref_t, self._ref_v, self.steps * self.dt, self._linear, out)
        return out

    def observe(self) -> np.ndarray:
        """Observations, shape ``(batch, n_obs)``, float32.

        An instance whose episode ended inside a repeated action (``action_repeat``) shows
        the observation of the period it ended in until it is reset.
        """
        out = self._observe_now()
        for i, row in self._held_obs.items():
            out[i] = row
        if self.residual is not None:  # then the classical action the agent corrects
            out = np.concatenate([out, self.residual.classical(self)], axis=1)
        return out

    def _observe_now(self) -> np.ndarray:
        if self._fresh_obs is not None:  # computed by the last period's compiled call
            out, self._fresh_obs = self._fresh_obs, None
            return out
        ref = self._ref_now if self._ref_now is not None else self.references()
        seen = self.flight.x_measured  # the true state without a plant's sensors
        if not self._noisy:
            out = np.empty((self.batch, self.n_obs), dtype=np.float32)
            observe_rows(seen, self.u, ref, self._state_idx, self._rate_idx, self.mid,
                         self.half, out)
        else:
            meas = seen[:, list(self.spec.state_index)].copy()
            rate = seen[:, list(self.spec.rate_index)].copy()
            for i, rng in enumerate(self.rngs):
                meas[i] += rng.normal(0.0, self.obs_noise[0], meas.shape[1])
                rate[i] += rng.normal(0.0, self.obs_noise[1], rate.shape[1])
            act = (self.u - self.mid) / self.half
            out = np.zeros((self.batch, self.n_obs), dtype=np.float32)
            base = np.concatenate([ref - meas, rate, ref, act], axis=1)
            out[:, :base.shape[1]] = base
        if self.n_outer:  # [outer errors, outer references, outer observation]
            oref = self.outer_references()
            out[:, -self._n_outer_obs:] = np.concatenate(
                [oref - seen[:, self._outer_idx], oref,
                 seen[:, list(self.spec.outer_observation)]], axis=1)
        return out

    @property
    def commanded_channels(self) -> np.ndarray:
        """Which channels each instance's episode commands, ``(batch, n_channels)`` bool."""
        return self._mask

    def health(self, i: int) -> np.ndarray | None:
        """Actuator health of instance ``i`` now (None before a fault)."""
        return self.flight.health(i)

    def actuator_command(self, action: np.ndarray) -> np.ndarray:
        """Actuator commands of an actuator-mode action ``(..., n_u)`` in ``[-1, 1]``."""
        cmd = self.action_centre + action * self.half
        if self.about_trim:
            cmd = np.clip(cmd, self.vehicle.lower, self.vehicle.upper)
        return cmd

    def actuator_action(self, u: np.ndarray) -> np.ndarray:
        """The actuator-mode action that commands ``u`` (clipped to ``[-1, 1]``), float32."""
        return np.clip((u - self.action_centre) / self.half, -1.0, 1.0).astype(np.float32)

    def pseudo_demand(self, action: np.ndarray) -> np.ndarray:
        """Pseudo-control of a pseudo-mode action ``(..., n_v)`` (scaled, about the trim)."""
        v = action * self.pseudo_scale
        return v if self.v_offset is None else v + self.v_offset

    def step(self, action: np.ndarray, active: np.ndarray | None = None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """Advance the instances by one agent step with actions ``(batch, n_action)``.

        An agent step is ``action_repeat`` control periods with the action held (the agent
        decides at ``1 / (action_repeat · dt)``; the allocator and the flight still run every
        period, and so does the classical loop of the residual mode, the correction held).
        Rewards and reward terms are summed over the periods; an instance whose episode ends
        inside the step stops counting there, and its ``info`` and observation
        are those of that period. Instances not in ``active`` draw no random numbers and call
        no allocator (their state is about to be reset). Returns ``(reward, terminated,
        truncated, info)``; observe with :meth:`observe` afterwards.
        """
        self._held_obs.clear()
        residual = self.residual
        if self.action_repeat == 1:
            if residual is not None:
                action = residual.command(self, action)
            # a single env observes in the same call; a batch resets instances before it does
            return self._step_period(action, active, observe=self.batch == 1)
        live = np.ones(self.batch, bool) if active is None else np.asarray(active, bool).copy()
        reward = np.zeros(self.batch)
        terminated = np.zeros(self.batch, bool)
        truncated = np.zeros(self.batch, bool)
        out: dict[str, np.ndarray] = {}
        for _ in range(self.action_repeat):
            # the residual mode's classical loop runs every period; the correction is held
            period_action = action if residual is None else residual.command(self, action)
            r, term, trunc, info = self._step_period(period_action, live)
            reward += np.where(live, r, 0.0)
            if not out:
                out = {k: np.array(v, copy=True) for k, v in info.items()}
                for k in out:
                    if k.startswith("reward_"):
                        out[k] = np.where(live, out[k], 0.0)
            else:
                for k, v in info.items():
                    if k.startswith("reward_"):
                        out[k] += np.where(live, v, 0.0)
                    else:
                        out[k][live] = v[live]
            ended = live & (term | trunc)
            terminated |= ended & term
            truncated |= ended & trunc
            if ended.any():
                now = self._observe_now()
                for i in np.flatnonzero(ended):
                    self._held_obs[i] = now[i].copy()
                live &= ~ended
            if not live.any():
                break
        return reward, terminated, truncated, out

    def _step_period(self, action: np.ndarray, active: np.ndarray | None,
                     observe: bool = False
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """One control period (:meth:`step` with ``action_repeat`` 1).

        ``observe``: also compute the observations after the period where the compiled
        period can (:meth:`observe` then returns them, until a reset).
        """
        a = action
        act_mask = active
        if act_mask is None and (self.action_mode == "pseudo" or self.disturbance_std > 0):
            act_mask = self._all_active
        flight = self.flight
        status = self._no_status  # actuator mode: no allocator, no status (read-only)
        if self.action_mode == "pseudo":
            status = np.empty(self.batch, dtype=object)
            status.fill("")
            cmd = flight.u.copy()
            ref_before = (self._ref_now if self._ref_now is not None else self.references()) \
                if self.outer_loops else None
            if self.n_outer and ref_before is not None:
                ref_before = np.concatenate([ref_before, self.outer_references()], axis=1)
            rows = self._all_rows if act_mask is self._all_active else np.flatnonzero(act_mask)
            u0 = None
            if self.outer_loops:  # the outer loops first: they set the rows' scheduled states
                u0 = flight.outer_rows(rows, [self.outer_loops[i] for i in rows],
                                       ref_before[rows])
            if self.batch_allocator.compiled and len(rows):  # every row in one call
                res = flight.allocate_rows(rows, self.batch_allocator,
                                           self.pseudo_demand(a[rows]), u0)
                cmd[rows] = res.u
                status[rows] = res.status
            else:
                for j, i in enumerate(rows):
                    res = flight.allocate(i, self.allocators[i], self.pseudo_demand(a[i]),
                                          None if u0 is None else u0[j])
                    cmd[i] = res.u
                    status[i] = res.status
        else:
            cmd = None
        ref = np.empty(self._ref_t.shape[:2])
        nk = len(KERNEL_SIGNALS)
        sig = np.empty((nk, self.batch)).T  # columns contiguous: each a plain vector
        by_term = np.empty((nk, self.batch))  # a row per kernel signal
        weighted = by_term.T
        reward = np.empty(self.batch)
        terminated = np.empty(self.batch, dtype=bool)
        truncated = np.empty(self.batch, dtype=bool)
        extra = None
        if self._disturbed:  # external moments over the inertia
            extra = np.zeros_like(self.x)
            moment = np.tile(self.disturbance, (self.batch, 1))
            if self.disturbance_std > 0:
                for i in np.flatnonzero(act_mask):
                    moment[i] += self.rngs[i].normal(0.0, self.disturbance_std,
                                                     moment.shape[1])
            extra[:, self._dist_idx] = moment / self._inertia
        k = self._period if self._period is not None else self._period_constants()
        if flight.compiled:  # the whole period in one compiled call
            to_command = cmd is None
            if to_command:
                cmd = np.empty(flight.u.shape)
            observed = observe and not self._noisy and not self.n_outer
            obs = np.empty((self.batch, self.n_obs), np.float32) if observed else self._no_obs
            flight.period_inputs(extra)
            outputs = flight.period_outputs()
            fly_period(k, a, to_command, observed, cmd, flight.u, outputs,
                       (ref, sig, weighted, reward, terminated, truncated), obs)
            flight.commit(outputs)
            self._fresh_obs = obs if observed else None
        else:  # RK4 in numpy
            if cmd is None:
                cmd = self.actuator_command(a)
            flight.advance(cmd, extra)
            post_step(k, flight.x, cmd, ref, sig, weighted, reward, terminated, truncated)
            self._fresh_obs = None
        self._ref_now = ref
        # declared terms on a kernel column come out of the kernel; any other calls its cost
        info = dict(zip(self._kernel_keys, by_term, strict=True))
        if self._unused_terms is not None:  # every other term off (the default)
            info.update(self._unused_terms)
        elif self._other_terms:
            signals = None
            for key, term, w in self._other_terms:
                if w == 0.0:  # an unused term costs nothing to compute (read-only zeros)
                    info[key] = self._zero_term
                    continue
                if signals is None:
                    err = (ref - flight.x[:, self._state_idx]) / self.error_scale
                    rate = np.mean(((cmd - self._prev_command) / self.half) ** 2, axis=1) \
                        if self._track_rate else None
                    signals = StepSignals(tracking=sig[:, 0], cross_coupling=sig[:, 1],
                                          effort=sig[:, 2], terminated=terminated,
                                          steps_left=self.max_steps - flight.steps,
                                          x=flight.x, command=cmd, error=err,
                                          commanded=self._mask, command_rate=rate)
                info[key] = -w * np.asarray(term.cost(signals), float)
                reward = reward + info[key]
        if self._track_rate:
            self._prev_command[:] = cmd
        info.update({"u_command": cmd, "u": flight.u.copy(), "reference": ref,
                     "time": flight.steps * self.dt, "allocator_status": status})
        return reward, terminated, truncated, info

    def _period_constants(self) -> Any:
        """The period's constants (a :data:`~tiltbench.envs.period.PERIOD` record).

        Built after each reset, which may replace some of them; read by every period.
        """
        self._period = PERIOD.make(
            centre=self.action_centre, half=self.half, about_trim=bool(self.about_trim),
            lower=self._lower, upper=self._upper, flight=self.flight.record(),
            ref_t=self._ref_t, ref_v=self._ref_v, linear=self._linear, dt=self.dt,
            max_steps=self.max_steps, mask=self._mask, state_idx=self._state_idx,
            rate_idx=self._rate_idx, err_scale=self.error_scale, u_trim=self.u_trim,
            env_idx=self._env_idx, env_lim=self._env_lim, rate_limit=self._rate_limit,
            neg_w=self._neg_w, mid=self.mid)
        return self._period

    def instance_info(self, info: dict[str, np.ndarray], i: int) -> dict[str, Any]:
        """Instance ``i``'s share of a batched step ``info`` (what a single env returns).

        Reward terms and the time as floats, the rest as that instance's entry.
        """
        floats = self._float_keys
        return {k: v.item(i) if k in floats else v[i] for k, v in info.items()}

    def instance_infos(self, info: dict[str, np.ndarray]) -> list[dict[str, Any]]:
        """:meth:`instance_info` of every instance (each float column converted once)."""
        floats = self._float_keys
        keys = list(info)
        cols = [v.tolist() if k in floats else v for k, v in info.items()]
        return [dict(zip(keys, [c[i] for c in cols], strict=True)) for i in range(self.batch)]

    def observation_space(self) -> spaces.Box:
        """The single-instance observation space.

        The actuator entries are the positions normalised to their range, so ±1, except a
        motor whose range starts above 0: a failed one stops (0), below its lower bound,
        and its entry reaches ``(0 − mid) / half``.
        """
        n_ch, n_r = len(self.spec.channels), len(self.spec.rate_index)
        veh = self.vehicle
        stopped = np.array([unit != "rad" and lo > 0 for unit, lo in
                            zip(veh.actuator_units, veh.lower, strict=True)])
        act = np.where(stopped, np.maximum(1.0, np.abs((0.0 - self.mid) / self.half)), 1.0)
        high = np.concatenate([np.full(n_ch, 100.0), np.full(n_r, 100.0), np.full(n_ch, 100.0),
                               act, np.full(self._n_outer_obs, 1e3),
                               np.ones(self.n_action if self.residual is not None else 0)]
                              ).astype(np.float32)
        return spaces.Box(-high, high, dtype=np.float32)

    def action_space(self) -> spaces.Box:
        """The single-instance action space."""
        return spaces.Box(-1.0, 1.0, shape=(self.n_action,), dtype=np.float32)


RESET_OPTIONS = {"start": ("jittered", "trim")}
"""The options of ``reset(options=...)`` and their values (the first is the default)."""


def check_start(options: dict[str, Any] | None) -> str:
    """The episode start asked for by ``reset``'s ``options`` (:data:`RESET_OPTIONS`).

    ``{"start": "trim"}`` starts at the trim, as the classical loops of the benchmark do
    (``tiltbench.eval.runs.fly_policy``); the default ``"jittered"`` perturbs it by the
    profile's ``start_jitter``, as training does. Later autoresets of a vector environment
    start jittered.

    Raises:
        ValueError: naming ``options`` for an unknown key or value.
    """
    if not options:
        return "jittered"
    if not isinstance(options, dict):
        raise ValueError(f"options: expected a dict, got {type(options).__name__}")
    unknown = sorted(set(options) - set(RESET_OPTIONS))
    if unknown:
        raise ValueError(f"options: unknown reset option(s) {unknown}; known: "
                         f"{sorted(RESET_OPTIONS)}")
    start = options.get("start", "jittered")
    if start not in RESET_OPTIONS["start"]:
        raise ValueError(f"options: 'start' must be one of {list(RESET_OPTIONS['start'])}, "
                         f"got {start!r}")
    return str(start)


class TiltbenchEnv(gym.Env):
    """A vehicle's tracking environment (the vehicle's profile documents it; see ``__doc__``).

    Args:
        vehicle: Registered vehicle name (the env id's registration passes it).
        render_mode: ``"rgb_array"``, ``"human"`` or None.
        **kwargs: Options of :class:`VehicleEnvCore` and vehicle overrides.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 50}

    def __init__(self, vehicle: str, render_mode: str | None = None,
                 **kwargs: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: expected one of {self.metadata['render_modes']}")
        self.render_mode = render_mode
        self.core = VehicleEnvCore(vehicle, 1, **kwargs)
        self.__doc__ = self.core.spec.doc
        self.observation_space = self.core.observation_space()
        self.action_space = self.core.action_space()
        self._last_info: dict[str, Any] = {}
        self._figure = None

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        start = check_start(options)
        super().reset(seed=seed)
        self.core.rngs[0] = self.np_random
        self.core.reset_instance(0, start)
        obs = self.core.observe()[0]
        self._last_info = {}
        return obs, {"reference": self.core.references()[0]}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self.core.scenarios[0] is None:
            raise RuntimeError("reset: call reset() before step()")
        n = self.core.n_action
        if type(action) is np.ndarray and action.shape == (n,) and action.dtype in _FLOATS:
            a = np.empty((1, n))  # check_action's answer, without its conversions
            if not _clip_unit(action, a[0]):
                raise ValueError("action: contains NaN or infinite values")
        else:
            a = check_action(action, n)[None, :]
        rew, term, trunc, info = self.core.step(a)
        obs = self.core.observe()
        out = self.core.instance_info(info, 0)
        self._last_info = out
        if self.render_mode == "human":
            self.render()
        return obs[0], rew.item(0), term.item(0), trunc.item(0), out

    def render(self) -> np.ndarray | None:
        frame, self._figure = render_vehicle(self.core.vehicle, self.core.x[0], self.core.u[0],
                                             self.core.references()[0], self._figure,
                                             human=self.render_mode == "human")
        return frame if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        if self._figure is not None:
            close_figure(self._figure)
            self._figure = None


class TiltbenchVectorEnv(VectorEnv):
    """``num_envs`` instances stepped together in numpy (next-step autoreset).

    Equal step for step to ``num_envs`` single environments seeded ``seed, seed + 1, …``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50,
                "autoreset_mode": gym.vector.AutoresetMode.NEXT_STEP}

    def __init__(self, vehicle: str, num_envs: int = 1,
                 render_mode: str | None = None, **kwargs: Any) -> None:
        if num_envs < 1:
            raise ValueError("num_envs: must be >= 1")
        self.num_envs = num_envs
        self.render_mode = render_mode
        self.core = VehicleEnvCore(vehicle, num_envs, **kwargs)
        self.single_observation_space = self.core.observation_space()
        self.single_action_space = self.core.action_space()
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._done = np.zeros(num_envs, dtype=bool)
        self._started = False  # every instance has had a reset

    def reset(self, *, seed: int | list[int] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        if isinstance(seed, int):
            seeds: list[int | None] = [seed + i for i in range(self.num_envs)]
        elif seed is None:
            seeds = [None] * self.num_envs
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: expected an int or {self.num_envs} seeds (one per "
                                 f"instance), got {len(seeds)}")
        start = check_start(options)
        for i, s in enumerate(seeds):
            self.core.rngs[i], _ = seeding.np_random(s)
            self.core.reset_instance(i, start)
        self._done[:] = False
        return self.core.observe(), {}

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        if not self._started:
            if any(sc is None for sc in self.core.scenarios):
                raise RuntimeError("reset: call reset() before step()")
            self._started = True
        a = check_action(actions, self.core.n_action, self.num_envs)
        done_before = self._done.copy()
        rew, term, trunc, info = self.core.step(a, active=~done_before)
        for i in np.flatnonzero(done_before):  # next-step autoreset: these start over
            self.core.reset_instance(i)
        obs = self.core.observe()
        rew[done_before] = 0.0
        term[done_before] = False
        trunc[done_before] = False
        self._done = term | trunc
        return obs, rew.astype(np.float64), term, trunc, info
