"""The interface every vehicle model exposes, and the backend dispatch behind it.

A subclass writes its physics once, in ``_pseudo_control`` and ``_dynamics``, against an op
namespace (:mod:`tiltbench.vehicles.backend`). This base class turns those into the public,
batched, backend-polymorphic methods:

* numpy arrays in → numpy arrays out (``effectiveness`` by forward-mode dual numbers);
* CasADi ``SX``/``MX``/``DM`` in → the same kind out (through cached ``casadi.Function`` objects
  built once from the same equations, with exact symbolic Jacobians);
* torch tensors in → tensors out, differentiable (``effectiveness`` by ``torch.func.jacfwd``).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np

from tiltbench.vehicles import dual
from tiltbench.vehicles.actuators import ActuatorModel, ChannelSpec
from tiltbench.vehicles.backend import DUAL, NUMPY, backend_of, get_ops


def check_array(name: str, a: Any, n: int) -> np.ndarray:
    """Validate a numpy-like argument of shape ``(..., n)`` and return it as float64.

    Raises:
        ValueError: naming ``name`` when the shape is wrong or a value is not finite.
    """
    try:
        arr = np.asarray(a, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: cannot convert to a float array ({exc})") from None
    if arr.ndim == 0 or arr.shape[-1] != n:
        raise ValueError(f"{name}: expected shape (..., {n}), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains NaN or infinite values")
    return arr


class Vehicle(ABC):
    """Base class of the vehicle models (physics only; no allocator knowledge).

    Attributes:
        params: The vehicle's frozen parameter dataclass.
        name: Registry name (``pvtol``, ``quadplane``, ``tiltrotor``).
    """

    name: ClassVar[str]
    params: Any
    WIND_STATE: ClassVar[tuple[tuple[int, int, int], tuple[int, int, int]] | None] = None
    """``(position, velocity)``: the state elements of the earth-frame (NED) position and
    velocity, where every other use of the velocity is aerodynamic (air-relative), so that
    :meth:`dynamics_in_wind` can fly the vehicle in moving air; None: the vehicle does not
    feel a wind (the PVTOL bench)."""
    SCENE_PARAMETERS: ClassVar[tuple[str, ...]] = ()
    """Parameters that place the aircraft in its surroundings (the ground's height below the
    origin) rather than describe it: :meth:`airframe_hash` leaves them out."""

    def __init__(self, params: Any) -> None:
        self.params = params
        self._ca_funcs: dict[str, Any] = {}

    # -- description -------------------------------------------------------------------
    @property
    @abstractmethod
    def actuator_names(self) -> tuple[str, ...]:
        """Actuator names in allocation order."""

    @property
    @abstractmethod
    def actuator_units(self) -> tuple[str, ...]:
        """SI unit of each actuator."""

    @property
    @abstractmethod
    def pseudo_control_names(self) -> tuple[str, ...]:
        """Names of the pseudo-control elements."""

    @property
    @abstractmethod
    def pseudo_control_units(self) -> tuple[str, ...]:
        """SI unit of each pseudo-control element."""

    @property
    @abstractmethod
    def state_names(self) -> tuple[str, ...]:
        """Names of the state elements."""

    @property
    @abstractmethod
    def lower(self) -> np.ndarray:
        """Actuator position lower bounds, shape ``(n_u,)``, SI units."""

    @property
    @abstractmethod
    def upper(self) -> np.ndarray:
        """Actuator position upper bounds, shape ``(n_u,)``, SI units."""

    @functools.cached_property
    def rate_limit(self) -> np.ndarray:
        """Actuator rate limits, shape ``(n_u,)``, SI units per second (``inf`` = none).

        Taken from :meth:`actuator_channels`, so the allocator and the simulator share them;
        computed once per vehicle (a discretisation per actuator) and read-only.
        """
        out = np.array([ch.rate_limit for ch in self.actuator_channels()])
        out.setflags(write=False)
        return out

    @functools.cached_property
    def n_u(self) -> int:
        """Number of actuators."""
        return len(self.actuator_names)

    @functools.cached_property
    def n_v(self) -> int:
        """Number of pseudo-controls."""
        return len(self.pseudo_control_names)

    @functools.cached_property
    def n_x(self) -> int:
        """Number of states."""
        return len(self.state_names)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_ca_funcs"] = {}  # CasADi functions are rebuilt on demand
        state.pop("_energy_kernel", None)  # compiled: rebuilt on use
        return state

    def params_hash(self) -> str:
        """Short SHA-256 of the vehicle's name and parameters (a trained model's plant).

        Computed once per vehicle (its parameters are frozen).
        """
        cached = self.__dict__.get("_params_hash")
        if cached is None:
            blob = json.dumps({"vehicle": self.name, "params": dataclasses.asdict(self.params)},
                              sort_keys=True, default=str)
            cached = self.__dict__["_params_hash"] = hashlib.sha256(blob.encode()).hexdigest()[:16]
        return cached

    def airframe_hash(self) -> str:
        """:meth:`params_hash` with the :data:`SCENE_PARAMETERS` at their defaults.

        What a distilled network trained at altitude is checked against: a landing scenario's
        ``ground_height`` moves the ground, not the aircraft the network was trained for.
        Caches keyed by the full model (compiled functions) keep :meth:`params_hash`.
        """
        defaults = {f.name: f.default for f in dataclasses.fields(self.params)
                    if f.name in self.SCENE_PARAMETERS}
        if all(getattr(self.params, k) == v for k, v in defaults.items()):
            return self.params_hash()
        return self.replace(**defaults).params_hash()

    def replace(self, **overrides: Any) -> Vehicle:
        """A copy of this vehicle with some parameters replaced (unknown names raise TypeError)."""
        return type(self)(dataclasses.replace(self.params, **overrides))

    # -- physics, written once by subclasses ---------------------------------------------
    @abstractmethod
    def _pseudo_control(self, ops: Any, xs: list, us: list) -> list:
        """Pseudo-control components from state and actuator components."""

    @abstractmethod
    def _dynamics(self, ops: Any, xs: list, us: list, uds: list, udds: list) -> list:
        """State-derivative components; ``uds``/``udds`` are actuator rates/accelerations."""

    @abstractmethod
    def actuator_channels(self) -> list[ChannelSpec]:
        """One actuator dynamics channel per actuator, in allocation order."""

    @property
    def control_dt(self) -> float:
        """Default control period [s]."""
        return float(self.params.control_dt)

    def actuator_model(
        self,
        dt: float | None = None,
        *,
        batch: int = 1,
        rng: np.random.Generator | None = None,
        spread: float = 0.0,
    ) -> ActuatorModel:
        """Batched actuator model at ``dt`` (default :attr:`control_dt`).

        Args:
            dt: Control period [s].
            batch: Number of independent instances.
            rng: Generator for domain randomisation; needed when ``spread > 0``.
            spread: Relative spread of bandwidth, delay and rate limit per instance.
        """
        dt = self.control_dt if dt is None else dt
        if spread > 0:
            if rng is None:
                raise ValueError("rng: a numpy Generator is required when spread > 0")
            return ActuatorModel.randomised(self.actuator_channels(), self.lower, self.upper,
                                            dt, rng, batch=batch, spread=spread)
        return ActuatorModel(self.actuator_channels(), self.lower, self.upper, dt, batch=batch)

    @abstractmethod
    def trim(self, **kwargs: Any) -> tuple[np.ndarray, np.ndarray]:
        """An equilibrium ``(x0, u0)``."""

    # -- public, backend-polymorphic -----------------------------------------------------
    def pseudo_control(self, x: Any, u: Any) -> Any:
        """The nonlinear map the allocators invert.

        Args:
            x: State, shape ``(..., n_x)`` (numpy/torch) or ``(n_x, 1)`` (CasADi).
            u: Actuators, shape ``(..., n_u)`` or ``(n_u, 1)``.

        Returns:
            Pseudo-control, shape ``(..., n_v)`` (or ``(n_v, 1)`` for CasADi), of the input kind.
        """
        if backend_of(x, u) == "casadi":
            return self.casadi_function("pseudo_control")(x, u)
        return self._evaluate(self._pseudo_control, x, u)

    def _evaluate(self, fn: Any, x: Any, u: Any) -> Any:
        """Evaluate a component function ``fn(ops, xs, us)`` on the backend of ``x``, ``u``."""
        kind = backend_of(x, u)
        if kind == "numpy":
            x, u = self._check_xu(x, u)
        ops = get_ops(kind)
        return ops.stack(fn(ops, ops.split(x), ops.split(u)))

    def effectiveness(self, x: Any, u: Any) -> Any:
        """Jacobian of :meth:`pseudo_control` with respect to ``u``.

        Args:
            x: State, shape ``(..., n_x)``.
            u: Actuators, shape ``(..., n_u)``.

        Returns:
            Effectiveness matrix, shape ``(..., n_v, n_u)`` (``(n_v, n_u)`` for CasADi).
        """
        kind = backend_of(x, u)
        if kind == "casadi":
            return self.casadi_function("effectiveness")(x, u)
        if kind == "torch":
            return self._torch_jacobian(x, u)
        xa, ua = self._check_xu(x, u)
        return self._dual_jacobian(xa, ua)

    def pseudo_control_and_effectiveness(self, x: Any, u: Any) -> tuple[np.ndarray, np.ndarray]:
        """Both :meth:`pseudo_control` and :meth:`effectiveness` from one numpy dual pass."""
        xa, ua = self._check_xu(x, u)
        comps = self._pseudo_control(DUAL, DUAL.split(xa), dual.seed(ua))
        return self._assemble_dual(comps, xa, ua)

    def dynamics(self, x: Any, u: Any, u_dot: Any = None, u_ddot: Any = None) -> Any:
        """Full state derivative used by the simulator.

        Args:
            x: State, shape ``(..., n_x)``.
            u: Actuator positions, shape ``(..., n_u)``.
            u_dot: Actuator rates, shape ``(..., n_u)``; zero when omitted.
            u_ddot: Actuator accelerations, shape ``(..., n_u)``; zero when omitted.

        Returns:
            ``dx/dt``, shape ``(..., n_x)``.
        """
        return self._full_dynamics(x, u, u_dot, u_ddot, None)

    def dynamics_in_wind(self, x: Any, u: Any, u_dot: Any, u_ddot: Any, wind: Any) -> Any:
        """:meth:`dynamics` in air that moves with the earth-frame velocity ``wind``.

        The equations are evaluated at the air-relative velocity ``v − wind`` (the velocity
        elements of :attr:`WIND_STATE`), and the position still moves with the ground
        velocity ``v`` (:mod:`tiltbench.control.wind`). The same equations on every backend.

        Args:
            x: State, shape ``(..., n_x)``.
            u: Actuator positions, shape ``(..., n_u)``.
            u_dot: Actuator rates, shape ``(..., n_u)``, or None (zero).
            u_ddot: Actuator accelerations, shape ``(..., n_u)``, or None (zero).
            wind: NED air velocity [m/s], shape ``(..., 3)`` (``(3, 1)`` for CasADi).

        Raises:
            ValueError: for a vehicle without :attr:`WIND_STATE`, or a bad ``wind``.
        """
        if self.WIND_STATE is None:
            raise ValueError(f"wind: the {self.name} does not feel a wind (no WIND_STATE)")
        return self._full_dynamics(x, u, u_dot, u_ddot, wind)

    def _dynamics_in_wind(self, ops: Any, xs: list, us: list, uds: list, udds: list,
                          ws: list | None) -> list:
        """:meth:`_dynamics` at the air-relative velocity, position moving with the ground."""
        if ws is None or self.WIND_STATE is None:
            return self._dynamics(ops, xs, us, uds, udds)
        pos, vel = self.WIND_STATE
        air = list(xs)
        for k, i in enumerate(vel):
            air[i] = xs[i] - ws[k]
        out = list(self._dynamics(ops, air, us, uds, udds))
        for k, i in enumerate(pos):
            out[i] = out[i] + ws[k]
        return out

    def _full_dynamics(self, x: Any, u: Any, u_dot: Any, u_ddot: Any, wind: Any) -> Any:
        kind = backend_of(x, u, u_dot, u_ddot, wind)
        if kind == "casadi":
            import casadi as ca

            z = ca.DM.zeros(self.n_u, 1)
            args = (x, u, z if u_dot is None else u_dot, z if u_ddot is None else u_ddot)
            if wind is None:
                return self.casadi_function("dynamics")(*args)
            return self.casadi_function("dynamics_in_wind")(*args, wind)
        if kind == "torch":
            import torch

            ops = get_ops("torch")
            ud = torch.zeros_like(u) if u_dot is None else u_dot
            udd = torch.zeros_like(u) if u_ddot is None else u_ddot
            return ops.stack(self._dynamics_in_wind(
                ops, ops.split(x), ops.split(u), ops.split(ud), ops.split(udd),
                None if wind is None else ops.split(wind)))
        xa, ua = self._check_xu(x, u)
        uda = None if u_dot is None else check_array("u_dot", u_dot, self.n_u)
        udda = None if u_ddot is None else check_array("u_ddot", u_ddot, self.n_u)
        wa = None if wind is None else check_array("wind", wind, 3)
        return self.dynamics_unchecked(xa, ua, uda, udda, wa)

    def dynamics_unchecked(self, x: np.ndarray, u: np.ndarray, u_dot: np.ndarray | None,
                           u_ddot: np.ndarray | None, wind: np.ndarray | None = None
                           ) -> np.ndarray:
        """:meth:`dynamics` (or, with ``wind``, :meth:`dynamics_in_wind`) without checks.

        The simulator's hot path: float64 numpy arrays, no checks, no copies; ``None`` rates
        mean zero.
        """
        zeros = [0.0] * self.n_u
        ud = zeros if u_dot is None else NUMPY.split(u_dot)
        udd = zeros if u_ddot is None else NUMPY.split(u_ddot)
        ws = None if wind is None else NUMPY.split(wind)
        comps = self._dynamics_in_wind(NUMPY, NUMPY.split(x), NUMPY.split(u), ud, udd, ws)
        return NUMPY.stack(comps)

    def casadi_function(self, name: str) -> Any:
        """Cached ``casadi.Function`` built from the same equations (SX graph).

        Args:
            name: ``pseudo_control`` (x, u → v), ``effectiveness`` (x, u → B),
                ``pseudo_control_and_effectiveness`` (x, u → v, B), ``dynamics``
                (x, u, u_dot, u_ddot → ẋ) or ``dynamics_in_wind`` (x, u, u_dot, u_ddot,
                wind → ẋ; the wind ignored by a vehicle without :attr:`WIND_STATE`).
        """
        if name not in self._ca_funcs:
            import casadi as ca

            ops = get_ops("casadi")
            x = ca.SX.sym("x", self.n_x)
            u = ca.SX.sym("u", self.n_u)
            v = ops.stack(self._pseudo_control(ops, ops.split(x), ops.split(u)))
            jac = ca.jacobian(v, u)
            self._ca_funcs["pseudo_control"] = ca.Function("pseudo_control", [x, u], [v])
            self._ca_funcs["effectiveness"] = ca.Function("effectiveness", [x, u], [jac])
            self._ca_funcs["pseudo_control_and_effectiveness"] = ca.Function(
                "pseudo_control_and_effectiveness", [x, u], [v, jac]
            )
            ud = ca.SX.sym("u_dot", self.n_u)
            udd = ca.SX.sym("u_ddot", self.n_u)
            xdot = ops.stack(
                self._dynamics(ops, ops.split(x), ops.split(u), ops.split(ud), ops.split(udd))
            )
            self._ca_funcs["dynamics"] = ca.Function("dynamics", [x, u, ud, udd], [xdot])
            w = ca.SX.sym("wind", 3)
            xdot_w = ops.stack(self._dynamics_in_wind(
                ops, ops.split(x), ops.split(u), ops.split(ud), ops.split(udd), ops.split(w)))
            self._ca_funcs["dynamics_in_wind"] = ca.Function("dynamics_in_wind",
                                                             [x, u, ud, udd, w], [xdot_w])
        if name not in self._ca_funcs:
            raise ValueError(f"name: unknown CasADi function {name!r}")
        return self._ca_funcs[name]

    # -- helpers -------------------------------------------------------------------------
    def _check_xu(self, x: Any, u: Any) -> tuple[np.ndarray, np.ndarray]:
        xa = check_array("x", x, self.n_x)
        ua = check_array("u", u, self.n_u)
        try:
            np.broadcast_shapes(xa.shape[:-1], ua.shape[:-1])
        except ValueError:
            raise ValueError(
                f"x, u: batch shapes {xa.shape[:-1]} and {ua.shape[:-1]} do not broadcast"
            ) from None
        return xa, ua

    def _dual_jacobian(self, xa: np.ndarray, ua: np.ndarray) -> np.ndarray:
        comps = self._pseudo_control(DUAL, DUAL.split(xa), dual.seed(ua))
        return self._assemble_dual(comps, xa, ua)[1]

    def _assemble_dual(
        self, comps: list, xa: np.ndarray, ua: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        batch = np.broadcast_shapes(xa.shape[:-1], ua.shape[:-1])
        vals = np.stack([np.broadcast_to(dual.value(c), batch) for c in comps], axis=-1)
        jac = np.stack([dual.tangent(c, batch, self.n_u) for c in comps], axis=-2)
        return vals, np.ascontiguousarray(jac)

    def _torch_jacobian(self, x: Any, u: Any) -> Any:
        import torch

        ops = get_ops("torch")
        batch = torch.broadcast_shapes(x.shape[:-1], u.shape[:-1])
        xb = x.expand(*batch, self.n_x).reshape(-1, self.n_x)
        ub = u.expand(*batch, self.n_u).reshape(-1, self.n_u)

        def f(xx: Any, uu: Any) -> Any:
            return ops.stack(self._pseudo_control(ops, ops.split(xx), ops.split(uu)))

        jac = torch.func.vmap(torch.func.jacfwd(f, argnums=1))(xb, ub)
        return jac.reshape(*batch, self.n_v, self.n_u)

    def describe(self) -> str:
        """Human-readable summary: actuators with limits, pseudo-controls, states."""
        lines = [f"{self.name}: {type(self).__doc__.strip().splitlines()[0]}"]
        lines.append(f"  actuators ({self.n_u}):")
        for nm, unit, lo, hi, rl in zip(
            self.actuator_names, self.actuator_units, self.lower, self.upper, self.rate_limit,
            strict=True,
        ):
            rate = "-" if not np.isfinite(rl) else f"{rl:g} {unit}/s"
            lines.append(f"    {nm:<6} [{lo:10.4g}, {hi:10.4g}] {unit:<6} rate limit {rate}")
        pcs = zip(self.pseudo_control_names, self.pseudo_control_units, strict=True)
        names = ", ".join(f"{n} [{u}]" for n, u in pcs)
        lines.append(f"  pseudo-controls ({self.n_v}): {names}")
        lines.append(f"  states ({self.n_x}): {', '.join(self.state_names)}")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.params!r})"
