"""The neural allocator distilled from the SQP teacher, runtime without torch.

A model is a small MLP trained by :mod:`tiltbench.training.distill`. Its input is the demand the
teacher solved for, the current actuators and the state features the vehicle's pseudo-control
depends on, normalised by the training set's mean and spread; its output ``o`` moves the
actuators in a bounded coordinate:

``s0 = (u0 − m) / h``, ``u = m + h · tanh(artanh(s0) + o)``, with ``m``, ``h`` the centre and
half travel of each actuator — inside the position bounds by construction, ``o = 0`` keeps
``u0``. Held actuators (the tiltrotor's ``T_m``) keep ``u0``; the allocator finally clips to the
problem's bounds (rate limits, failed actuators), so every answer meets the bounds it was given.

Files: ``NAME.json`` (metadata: vehicle, parameter hash, layout, normalisation, input ranges,
training summary, SHA-256 of the weight files), ``NAME.npz`` (weights for this runtime) and
``NAME.pt`` (the torch ``state_dict``). :func:`load_model` checks all of them.

Allocators: ``neural`` (the network, then the demand projection of
:mod:`tiltbench.allocators.projection` — a few damped Gauss–Newton steps in the teacher's
seed 001 eq. 9 weights that remove the demand the network misses; inputs outside the training
ranges get the status ``out_of_range`` and, by default, the ``wls`` answer) and
``neural_refined`` (that answer as the warm start of one or two SQP iterations of
:mod:`tiltbench.allocators.sqp`).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, NamedTuple

import numba
import numpy as np

from tiltbench.allocators.base import Allocator, available_allocators, make_allocator, register
from tiltbench.allocators.eq9 import Eq9
from tiltbench.allocators.problem import Problem
from tiltbench.allocators.projection import project
from tiltbench.allocators.result import STATUSES
from tiltbench.allocators.wls import WLSAllocator, WLSParams, _wls_row
from tiltbench.artefacts import sha256
from tiltbench.vehicles.base import Vehicle

FORMAT = "tiltbench-neural-allocator/1"
DATA_DIR = Path(__file__).resolve().parent.parent / "data"
CLIP = 0.999999  # |s0| cap before artanh (bounds themselves map to ±∞)


def shipped_model_path(vehicle: str) -> Path:
    """Path of the shipped default model's metadata file for a vehicle."""
    return DATA_DIR / f"neural_{vehicle}.json"


@numba.njit(cache=True)
def _forward_one(target, u0, x, fl, il, out):  # pragma: no cover
    """One sample: inputs, range check, MLP (tanh hidden layers), bounded output map.

    Everything constant travels in two flat arrays, so a call unboxes six arguments, not
    fourteen. ``il`` is ``[n_f, n_layers, n_held, features…, (n_in, n_out) per layer…,
    held…]``; ``fl`` is ``[mean, std, lo, hi]`` (``n_in``
    each), ``[mid, half]`` (``n_u`` each), then every layer's row-major weights and bias.
    Returns True when every input lies inside ``[lo, hi]``; ``out`` receives ``u``.
    """
    n_v, n_u = target.shape[0], u0.shape[0]
    n_f, n_layers, n_held = il[0], il[1], il[2]
    n_in = n_v + n_u + n_f
    h = np.empty(n_in)
    inside = True
    for i in range(n_in):
        if i < n_v:
            r = target[i]
        elif i < n_v + n_u:
            r = u0[i - n_v]
        else:
            r = x[il[3 + i - n_v - n_u]]
        if r < fl[2 * n_in + i] or r > fl[3 * n_in + i]:
            inside = False
        h[i] = (r - fl[i]) / fl[n_in + i]
    off = 4 * n_in + 2 * n_u
    for k in range(n_layers):
        n_a, n_b = il[3 + n_f + 2 * k], il[4 + n_f + 2 * k]
        nxt = fl[off + n_a * n_b:off + n_a * n_b + n_b].copy()
        for i in range(n_a):  # row-major: contiguous inner loop
            hv = h[i]
            # a view indexed by the loop counter: numba then skips the negative-index
            # wraparound that ``fl[base + j]`` costs each element, and the loop is vectorised
            # (the runtime call's timings before and after: docs/measurements/bench_neural.md)
            row = fl[off + i * n_b:off + (i + 1) * n_b]
            for j in range(n_b):
                nxt[j] += hv * row[j]
        off += n_a * n_b + n_b
        if k < n_layers - 1:
            for j in range(n_b):
                nxt[j] = np.tanh(nxt[j])
        h = nxt
    mid, half = 4 * n_in, 4 * n_in + n_u
    for j in range(n_u):
        s0 = min(max((u0[j] - fl[mid + j]) / fl[half + j], -CLIP), CLIP)
        th = np.tanh(h[j])
        out[j] = fl[mid + j] + fl[half + j] * (s0 + th) / (1.0 + s0 * th)  # tanh(artanh(s0) + h)
    for k in range(n_held):
        j = il[3 + n_f + 2 * n_layers + k]
        out[j] = u0[j]
    return inside


@dataclass
class NeuralRuntime:
    """A loaded model, evaluated with numpy (batched) or numba (one sample).

    Attributes:
        meta: The metadata (see the module docstring).
        weights: Layer matrices, ``(n_in_k, n_out_k)`` each.
        biases: Layer biases.
    """

    meta: dict[str, Any]
    weights: list[np.ndarray]
    biases: list[np.ndarray]

    def __post_init__(self) -> None:
        m = self.meta
        validate_model(m, self.weights, self.biases)
        self.features = np.asarray(m["state_features"], dtype=np.int64)
        self.in_mean = np.asarray(m["input_mean"], float)
        self.in_std = np.asarray(m["input_std"], float)
        self.in_min = np.asarray(m["input_min"], float)
        self.in_max = np.asarray(m["input_max"], float)
        self.mid = np.asarray(m["mid"], float)
        self.half = np.asarray(m["half"], float)
        self.held = np.asarray(m["held"], dtype=np.int64)
        span = np.maximum(self.in_max - self.in_min, 1e-12)
        self.range_margin = 0.05
        self._lo = self.in_min - self.range_margin * span
        self._hi = self.in_max + self.range_margin * span
        layers = [np.concatenate([w.ravel(), b])
                  for w, b in zip(self.weights, self.biases, strict=True)]
        self._fl = np.concatenate([self.in_mean, self.in_std, self._lo, self._hi, self.mid,
                                   self.half, *layers])
        self._il = np.concatenate([[len(self.features), len(self.weights), len(self.held)],
                                   self.features, np.ravel([w.shape for w in self.weights]),
                                   self.held]).astype(np.int64)

    def __getstate__(self) -> dict[str, Any]:
        return {"meta": self.meta, "weights": self.weights, "biases": self.biases}


    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.__post_init__()

    def _cast(self, dtype: type, k: int) -> tuple[np.ndarray, np.ndarray]:
        if dtype is np.float64:
            return self.weights[k], self.biases[k]
        cache = self.__dict__.setdefault("_cast_cache", {})
        if (dtype, k) not in cache:
            cache[dtype, k] = (self.weights[k].astype(dtype), self.biases[k].astype(dtype))
        return cache[dtype, k]

    def inputs(self, target: np.ndarray, u0: np.ndarray, x: np.ndarray) -> np.ndarray:
        """Raw (un-normalised) network inputs ``[target, u0, x[features]]``, ``(..., n_in)``."""
        return np.concatenate([target, u0, x[..., self.features]], axis=-1)

    def in_range(self, raw: np.ndarray, margin: float = 0.05) -> np.ndarray:
        """True where every input lies within the training range, widened by ``margin``.

        ``margin`` is a fraction of each input's span; the result has shape
        ``raw.shape[:-1]``.
        """
        if margin == self.range_margin:
            lo, hi = self._lo, self._hi
        else:
            span = np.maximum(self.in_max - self.in_min, 1e-12)
            lo, hi = self.in_min - margin * span, self.in_max + margin * span
        return np.all((raw >= lo) & (raw <= hi), axis=-1)

    def __call__(self, target: np.ndarray, u0: np.ndarray, x: np.ndarray,
                 dtype: type = np.float64) -> np.ndarray:
        """Actuators for a batch: ``target (N, n_v)``, ``u0 (N, n_u)``, ``x (N, n_x)``.

        ``dtype=np.float32`` runs the hidden layers in single precision (about twice the
        throughput; the bounded output map stays float64, so the bounds still hold).
        """
        z = ((self.inputs(target, u0, x) - self.in_mean) / self.in_std).astype(dtype)
        h = z
        n = len(self.weights)
        for k in range(n):
            w, b = self._cast(dtype, k)
            h = h @ w
            h += b
            if k < n - 1:
                np.tanh(h, out=h)
        s0 = np.clip((u0 - self.mid) / self.half, -CLIP, CLIP)
        th = np.tanh(h.astype(float))
        # tanh(artanh(s0) + h) by the addition formula: no artanh needed
        u = self.mid + self.half * (s0 + th) / (1.0 + s0 * th)
        if self.held.size:
            u[..., self.held] = u0[..., self.held]
        return u

    def one(self, target: np.ndarray, u0: np.ndarray, x: np.ndarray) -> np.ndarray:
        """One sample (1-D float arrays) through the compiled forward pass; a new array."""
        return self.one_checked(target, u0, x)[0]

    def one_checked(self, target: np.ndarray, u0: np.ndarray,
                    x: np.ndarray) -> tuple[np.ndarray, bool]:
        """:meth:`one`, and whether the inputs were inside the training ranges.

        The ranges are widened by 5 % of each span, as :meth:`in_range`.
        """
        out = np.empty(self.mid.shape[0])
        inside = _forward_one(target, u0, x, self._fl, self._il, out)
        return out, inside


REQUIRED_META: dict[str, type | tuple[type, ...]] = {
    "format": str, "vehicle": str, "params_hash": str, "actuators": list, "n_layers": int,
    "state_features": list, "input_mean": list, "input_std": list, "input_min": list,
    "input_max": list, "mid": list, "half": list, "held": list, "files": dict,
}
"""Metadata keys every model file must have, with their JSON types."""


def model_files(path: Path, meta: dict[str, Any]) -> dict[str, tuple[Path, str]]:
    """The files a model's manifest names: ``key → (path, sha256)``.

    Two layouts: ``{"npz": {"name": …, "sha256": …}}`` (written by
    :func:`tiltbench.artefacts.write_file_set`) and the older ``{"npz": sha256}`` with the
    file ``<stem>.npz`` beside the manifest.
    """
    out = {}
    for key, entry in meta["files"].items():
        if isinstance(entry, dict) and isinstance(entry.get("name"), str) and \
                isinstance(entry.get("sha256"), str) and "/" not in entry["name"]:
            out[key] = (path.parent / entry["name"], entry["sha256"])
        elif isinstance(entry, str):
            out[key] = (path.with_name(f"{path.stem}.{key}"), entry)
        else:
            raise ValueError(f"model: {path}: malformed files entry {key!r}")
    if "npz" not in out:
        raise ValueError(f"model: {path}: the manifest names no .npz weight file")
    return out


def validate_model(meta: dict[str, Any], weights: list[np.ndarray], biases: list[np.ndarray],
                   n_x: int | None = None, where: str = "model") -> None:
    """Check every field of a model against the others (and the vehicle's state size).

    Raises:
        ValueError: naming the field, for a missing key, a wrong type, a NaN, a zero or
            negative scale, an index out of range or layer shapes that do not chain from the
            inputs to the actuators.
    """
    for key, kind in REQUIRED_META.items():
        if key not in meta:
            raise ValueError(f"{where}: metadata lacks {key!r}")
        if not isinstance(meta[key], kind) or (kind is int and isinstance(meta[key], bool)):
            raise ValueError(f"{where}: {key!r} has the wrong type ({type(meta[key]).__name__})")
    n_u = len(meta["actuators"])
    feats, held = meta["state_features"], meta["held"]
    for key, idx, limit in (("state_features", feats, n_x), ("held", held, n_u)):
        if not all(isinstance(k, int) and not isinstance(k, bool) for k in idx):
            raise ValueError(f"{where}: {key!r} must hold integer indices")
        if any(k < 0 or (limit is not None and k >= limit) for k in idx):
            raise ValueError(f"{where}: {key!r} has an index outside [0, {limit})")
        if len(set(idx)) != len(idx):
            raise ValueError(f"{where}: {key!r} repeats an index")
    n_layers = meta["n_layers"]
    if n_layers < 1 or len(weights) != n_layers or len(biases) != n_layers:
        raise ValueError(f"{where}: 'n_layers' is {n_layers} but the weight file has "
                         f"{len(weights)} layers")
    n_in = weights[0].shape[0] if weights[0].ndim == 2 else -1
    n_v = n_in - n_u - len(feats)
    if n_v < 1:
        raise ValueError(f"{where}: the first layer takes {n_in} inputs, fewer than the "
                         f"{n_u} actuators and {len(feats)} state features need")
    sizes = {"input_mean": n_in, "input_std": n_in, "input_min": n_in, "input_max": n_in,
             "mid": n_u, "half": n_u}
    arrays = {}
    for key, n in sizes.items():
        try:
            arr = np.asarray(meta[key], dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{where}: {key!r} must hold numbers") from None
        if arr.shape != (n,):
            raise ValueError(f"{where}: {key!r} has {arr.size} entries, expected {n}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{where}: {key!r} contains NaN or infinite values")
        arrays[key] = arr
    if np.any(arrays["input_std"] <= 0):
        raise ValueError(f"{where}: 'input_std' must be positive")
    if np.any(arrays["half"] <= 0):
        raise ValueError(f"{where}: 'half' must be positive")
    if np.any(arrays["input_min"] > arrays["input_max"]):
        raise ValueError(f"{where}: 'input_min' exceeds 'input_max'")
    prev = n_in
    for k, (w, b) in enumerate(zip(weights, biases, strict=True)):
        if w.ndim != 2 or w.shape[0] != prev or b.shape != (w.shape[1],):
            raise ValueError(f"{where}: layer {k} has shape {w.shape} / bias {b.shape}; "
                             f"expected ({prev}, n) / (n,)")
        if not (np.all(np.isfinite(w)) and np.all(np.isfinite(b))):
            raise ValueError(f"{where}: layer {k} contains NaN or infinite weights")
        prev = w.shape[1]
    if prev != n_u:
        raise ValueError(f"{where}: the last layer gives {prev} outputs for {n_u} actuators")


def load_model(path: str | os.PathLike, vehicle: Vehicle | None = None) -> NeuralRuntime:
    """Load a model's metadata and weights, checking they belong together and to ``vehicle``.

    Every file the manifest names (weights, state dict, ONNX) must match its SHA-256, and
    every metadata field is checked (:func:`validate_model`).

    Args:
        path: The ``.json`` metadata file (its weight files beside it).
        vehicle: When given, the model must have been trained for this vehicle's name and
            parameters (parameter hash, or :meth:`~tiltbench.vehicles.base.Vehicle.airframe_hash`).

    Raises:
        ValueError: for a missing, truncated or corrupted file, a file whose SHA-256
            differs from the metadata, an invalid field, or a vehicle / parameter mismatch.
    """
    path = Path(path)
    try:
        meta = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"model: cannot read {path}: {exc}") from exc
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ValueError(f"model: {path} is not a {FORMAT} file")
    if not isinstance(meta.get("files"), dict):
        raise ValueError(f"model: {path}: metadata lacks 'files'")
    files = model_files(path, meta)
    for key, (p, digest) in files.items():
        if not p.exists():
            raise ValueError(f"model: {key} file {p} is missing")
        if sha256(p) != digest:
            raise ValueError(f"model: {p} is corrupted or truncated (SHA-256 does not match)")
    if vehicle is not None:
        if meta.get("vehicle") != vehicle.name:
            raise ValueError(f"model: trained for the {meta.get('vehicle')}, not the "
                             f"{vehicle.name}")
        # a network trained at altitude flies the same airframe near the ground
        if meta.get("params_hash") not in (vehicle.params_hash(), vehicle.airframe_hash()):
            raise ValueError(f"model: trained for other {vehicle.name} parameters (hash "
                             f"{meta.get('params_hash')}, this vehicle {vehicle.params_hash()})")
        if list(meta.get("actuators", [])) != list(vehicle.actuator_names):
            raise ValueError(f"model: actuators {meta.get('actuators')} are not the "
                             f"{vehicle.name}'s {list(vehicle.actuator_names)}")
    n = meta.get("n_layers")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"model: {path}: 'n_layers' must be a positive integer, got {n!r}")
    try:
        with np.load(files["npz"][0], allow_pickle=False) as f:
            names = set(f.files)
            want = {f"{c}{k}" for k in range(n) for c in "wb"}
            if names != want:
                raise ValueError(f"model: 'n_layers' is {n} but the weight file holds "
                                 f"{sorted(names)}")
            weights = [np.ascontiguousarray(f[f"w{k}"], dtype=float) for k in range(n)]
            biases = [np.ascontiguousarray(f[f"b{k}"], dtype=float) for k in range(n)]
    except (KeyError, OSError) as exc:
        raise ValueError(f"model: {files['npz'][0]}: {exc}") from None
    validate_model(meta, weights, biases, None if vehicle is None else vehicle.n_x,
                   f"model {path.name}")
    return NeuralRuntime(meta, weights, biases)


class NeuralParams(NamedTuple):
    """The configuration of a ``neural`` solve (:func:`neural_fused`, :func:`neural_row`).

    Attributes:
        fl: The network's float data (:class:`NeuralRuntime`'s packed weights and ranges).
        il: Its integer layout.
        wv: Pseudo-control weights ``W_v``, ``(n_v,)``.
        wd: Actuator weights ``γ_u^½ W_u`` of the teacher, ``(n_u,)``.
        ud: Preferred actuators ``u_d``, ``(n_u,)`` (read only where ``has_ud``).
        has_ud: False: the preferred actuators are the row's ``u0``.
        g: The teacher's normalising scale, ``(n_u,)``.
        steps: Projection steps at most (0: the network's answer alone).
        rtol: The projection's stopping share (:mod:`tiltbench.allocators.projection`).
        pull: The projection also pulls toward ``u_d``.
        has_fallback: Out of the training ranges, ``wls`` answers.
        fallback: That ``wls`` configuration (:class:`~tiltbench.allocators.wls.WLSParams`;
            of the right types, unused, without a fallback).
        model: The vehicle's :attr:`~tiltbench.vehicles.compiled.FastModel.handle`.
    """

    fl: np.ndarray
    il: np.ndarray
    wv: np.ndarray
    wd: np.ndarray
    ud: np.ndarray
    has_ud: bool
    g: np.ndarray
    steps: int
    rtol: float
    pull: bool
    has_fallback: bool
    fallback: WLSParams
    model: tuple[int, int]


# inlined into neural_row, its one compiled caller: one layer less to compile on an empty cache
# (about 1 s of the PVTOL neural's 24-26 s first call, fresh processes, two runs each)
@numba.njit(cache=True, inline="always")
def neural_fused(q, target, u0, x, lower, upper, f0, ud, h, out):  # pragma: no cover
    """Network, clip to the problem's bounds and projection in one compiled call.

    ``q``: :class:`NeuralParams`; ``ud`` the preferred actuators of this problem, ``h`` its
    health, ``out`` ``(n_u,)`` receives ``u`` (the unclipped network answer when an input is
    outside the training ranges, and nothing else is done then). Returns ``(inside, steps
    taken, infeasible)``. One call instead of three saves the Python between them (the
    quad-plane's solve median went from 35–37 µs to 29–33 µs, measured before and after on
    the same 1000 draws).
    """
    if not _forward_one(target, u0, x, q.fl, q.il, out):
        return False, 0, False
    for j in range(out.shape[0]):
        out[j] = min(max(out[j], lower[j]), upper[j])
    if q.steps == 0:
        return True, 0, False
    p = Eq9(model=q.model, x=x, u0=u0, g=q.g, h=h, target=target, wv=q.wv, wd=q.wd, ud=ud,
            lower=lower, upper=upper)
    k, _, infeasible = project(p, f0, out, q.steps, q.rtol, q.pull)
    return True, k, infeasible


_OUT_OF_RANGE, _APPROXIMATE, _INFEASIBLE = (STATUSES.index(s) for s in (
    "out_of_range", "approximate", "infeasible_demand"))


@numba.njit(cache=True)
def neural_row(jac, target, f0, lo, hi, u0, health, x, state, init,
               params):  # pragma: no cover
    """:meth:`NeuralAllocator._solve` of one row for ``BatchAllocator``, compiled.

    ``params``: :class:`NeuralParams`; the fallback is ``wls``
    (:func:`~tiltbench.allocators.wls._wls_row`, its working set in the row's ``state``).
    """
    u = np.empty(u0.shape[0])
    inside, k, infeasible = neural_fused(params, target, u0, x, lo, hi, f0,
                                         params.ud if params.has_ud else u0, health, u)
    steps, has_fb, fb = params.steps, params.has_fallback, params.fallback
    if not inside:  # detail: the fallback's status code, -1 without one
        if has_fb:
            u, _, st, _ = _wls_row(jac, target, f0, lo, hi, u0, health, x, state, init, fb)
            return u, 1, _OUT_OF_RANGE, st
        for j in range(u.shape[0]):
            u[j] = min(max(u[j], lo[j]), hi[j])
        return u, 1, _OUT_OF_RANGE, -1
    if steps == 0:
        return u, 1, _APPROXIMATE, 0
    return u, 1 + k, _INFEASIBLE if infeasible else _APPROXIMATE, k


@register
class NeuralAllocator(Allocator):
    """The distilled allocator (module docstring), with the demand projection.

    The network's answer is followed by up to ``project`` damped Gauss–Newton steps of
    :mod:`tiltbench.allocators.projection`, in the teacher's weights, that remove the demand it
    misses. eq. 9 cost over the teacher's, median / p95 (``benchmarks/bench_neural.py``, 5000
    held-out draws): quad-plane network alone 164 / 1580, with the default projection
    1.04 / 1.72; PVTOL 1.00 / 1.01; tiltrotor 1.00 / 1.03. On 1000 quad-plane draws a cap of 2
    steps gave 1.07 / 34, 4 steps 1.04 / 3.9, 6 steps 1.04 / 1.5, 10 steps 1.04 / 1.2 (most
    stop earlier: 3.6 steps on average at the cap of 6).

    Options:
        model: Path of a model's ``.json`` (default: the shipped model of the vehicle in
            ``tiltbench/data/``) or a loaded :class:`NeuralRuntime`.
        project: Projection steps after the network (default 6; 0 = the network's answer as
            it is, status ``approximate``).
        rtol: The projection stops when the missed demand's share of the eq. 9 cost, or a
            step's relative decrease of it, is below this (default 0.01).
        pull: Pull each step toward ``u_d`` as well (Gauss–Newton on the whole eq. 9 cost).
            None (default) pulls where the teacher's ``u_d`` is ``u0`` (a minimum-change
            cost: the tiltrotor), so the loop stays on the teacher's answer — measured over the
            transition: airspeed MSE 1.00× sqp with the pull, 1.34× without. With the
            quad-plane's far ``u_d`` (motors at 100 rad/s) the first-order pull overshoots:
            held-out median 1.38, p95 92 with it.
        fallback: Allocator name used for inputs outside the training ranges (``"wls"``), or
            None to answer with the network anyway (status ``out_of_range`` either way).
        record: Keep every problem's ``(x, u0, target)`` in :attr:`recorded` (DAgger).
    """

    name: ClassVar[str] = "neural"
    WARM_START: ClassVar[bool] = True
    NONLINEAR: ClassVar[bool] = True
    HINT: ClassVar[str] = ": no shipped model; pass model= or run `tiltbench distill`"
    OPTIONS: ClassVar[dict[str, Any]] = {"model": None, "project": 6, "rtol": 0.01, "pull": None,
                                         "fallback": "wls", "record": False}
    TRANSIENT: ClassVar[tuple[str, ...]] = ("model", "runtime", "_fallback", "_weights")

    @classmethod
    def supports(cls, vehicle: Vehicle | str, **options: Any) -> bool:
        """Runs where a model is given, or shipped for the vehicle."""
        name = vehicle if isinstance(vehicle, str) else vehicle.name
        return options.get("model") is not None or shipped_model_path(name).exists()

    def _setup(self) -> None:
        m = self.options["model"]
        if isinstance(m, NeuralRuntime):
            rt = m
            if rt.meta.get("vehicle") != self.vehicle.name:
                raise ValueError(f"model: trained for the {rt.meta.get('vehicle')}")
            validate_model(rt.meta, rt.weights, rt.biases, self.vehicle.n_x)
        else:
            path = shipped_model_path(self.vehicle.name) if m is None else Path(m)
            if m is None and not path.exists():
                raise ValueError(f"model: no shipped model for the {self.vehicle.name}; "
                                 "pass model= or run `tiltbench distill`")
            rt = load_model(path, self.vehicle)
        self.runtime = rt
        steps = self.options["project"]
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
            raise ValueError(f"project: expected a non-negative int, got {steps!r}")
        rtol = self.options["rtol"]
        if not (isinstance(rtol, (int, float)) and 0 < rtol < 1):
            raise ValueError(f"rtol: must be a number in (0, 1), got {rtol!r}")
        fb = self.options["fallback"]
        if fb is not None and (not isinstance(fb, str) or fb not in available_allocators(
                self.vehicle) or fb in ("neural", "neural_refined")):
            raise ValueError(f"fallback: expected None or a classical allocator of the "
                             f"{self.vehicle.name}, got {fb!r}")
        self._fallback = None if fb is None else make_allocator(fb, self.vehicle)
        # the teacher's weights and normalisation: the projection lowers the teacher's cost
        self._weights = make_allocator("sqp", self.vehicle, lower=self.options["lower"],
                                       upper=self.options["upper"])
        pull = self.options["pull"]
        if pull is not None and not isinstance(pull, bool):
            raise ValueError(f"pull: expected None, True or False, got {pull!r}")
        self._pull = self._weights.u_d is None if pull is None else pull
        self.recorded: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def _rebuild(self) -> None:
        self._setup()

    def warm_up(self) -> None:
        """:meth:`Allocator.warm_up`, and the fallback's, which answers inside this solve."""
        super().warm_up()
        if self._fallback is not None:
            self._fallback.warm_up()

    def reset(self) -> None:
        if self._fallback is not None:  # its warm start belongs to the episode too
            self._fallback.reset()

    def row_solver(self) -> tuple[Any, tuple[Any, ...]] | None:
        fb = self._fallback
        if self.options["record"] or type(self) is not NeuralAllocator or (
                fb is not None and type(fb) is not WLSAllocator):
            return None
        return neural_row, self._neural_params()

    def _neural_params(self) -> NeuralParams:
        """This allocator's :class:`NeuralParams`."""
        rt, w, fb = self.runtime, self._weights, self._fallback
        fb_params = fb._params if isinstance(fb, WLSAllocator) else _wls_params_unused(
            self.vehicle)
        ud = np.zeros(self.vehicle.n_u) if w.u_d is None else w.u_d
        return NeuralParams(fl=rt._fl, il=rt._il, wv=w.W_v, wd=w.wus, ud=ud,
                            has_ud=w.u_d is not None, g=w.scale,
                            steps=int(self.options["project"]), rtol=float(self.options["rtol"]),
                            pull=bool(self._pull), has_fallback=fb is not None,
                            fallback=fb_params, model=self.model.handle)

    def row_message(self, status: str, iterations: int, detail: int) -> str:
        if status == "out_of_range":
            if detail < 0:
                return "input outside the training ranges"
            return (f"input outside the training ranges; {self._fallback.name}: "
                    f"{STATUSES[detail]}")
        if not self.options["project"]:
            return "network answer (the result's residual says how close)"
        msg = ("bounds prevent meeting the demand" if status == "infeasible_demand"
               else "near the eq. 9 optimum, not solved to it")
        return f"network + {detail} projection step(s): {msg}"

    def _warm_state(self) -> np.ndarray | None:
        return None if self._fallback is None else self._fallback._warm_state()

    def _keep_warm_state(self, state: np.ndarray) -> None:
        if self._fallback is not None:
            self._fallback._keep_warm_state(state)

    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        if self.options["record"]:
            self.recorded.append((p.x.copy(), p.u0.copy(), p.target.copy()))
        w = self._weights
        u = np.empty(self.vehicle.n_u)
        inside, k, infeasible = neural_fused(self._neural_params(), p.target, p.u0, p.x,
                                             p.lower, p.upper, p.f0, w.desired(p), p.health, u)
        if not inside:
            if self._fallback is not None:
                u, _, st, msg = self._fallback._solve(p)
                return u, 1, "out_of_range", f"input outside the training ranges; " \
                    f"{self._fallback.name}: {st}"
            return np.clip(u, p.lower, p.upper), 1, "out_of_range", \
                "input outside the training ranges"
        if not self.options["project"]:
            return u, 1, "approximate", "network answer (the result's residual says how close)"
        if infeasible:
            st, msg = "infeasible_demand", "bounds prevent meeting the demand"
        else:
            st, msg = "approximate", "near the eq. 9 optimum, not solved to it"
        return u, 1 + int(k), st, f"network + {int(k)} projection step(s): {msg}"


def _wls_params_unused(vehicle: Vehicle) -> WLSParams:
    """A ``wls`` row configuration of the right types, for a network without a fallback."""
    n_u, n_v = vehicle.n_u, vehicle.n_v
    return WLSParams(g=np.ones(n_u), ud=np.zeros(n_u), has_ud=False, wv=np.ones(n_v),
                     wu=np.ones(n_u), gamma=1.0, max_iter=1)


@register
class NeuralRefinedAllocator(NeuralAllocator):
    """The projected network answer as the warm start of a few SQP iterations.

    Options (besides ``neural``'s):
        iterations: SQP iterations after the network (default 2).
        method: ``"newton"`` (default: exact Hessian) or ``"gauss_newton"``. With the seed's
            γ_u = 1e-5 two Gauss–Newton steps from the network's answer made the quad-plane's
            tilt commands vary 24 rad/s over the seed 001 §4.4 manoeuvre (measured; sqp 0.44),
            as the dropped curvature is as large as the kept actuator term.
    """

    name: ClassVar[str] = "neural_refined"
    OPTIONS: ClassVar[dict[str, Any]] = {**NeuralAllocator.OPTIONS, "iterations": 2,
                                         "method": "newton"}
    TRANSIENT: ClassVar[tuple[str, ...]] = (*NeuralAllocator.TRANSIENT, "_sqp")

    def _setup(self) -> None:
        super()._setup()
        it = self.options["iterations"]
        if not isinstance(it, int) or it < 1:
            raise ValueError(f"iterations: expected a positive int, got {it!r}")
        # polishing an answer already near: the exact Hessian from the first iteration
        # (sqp's Gauss–Newton phase is for starts far from the answer)
        self._sqp = make_allocator("sqp", self.vehicle, max_iter=it,
                                   method=self.options["method"], gauss_newton_iterations=0)

    def _solve(self, p: Problem) -> tuple[np.ndarray, int, str, str]:
        u, _, status, msg = super()._solve(p)
        if status == "out_of_range":
            return u, 1, status, msg
        self._sqp.reset()
        ur, it, _, _ = self._sqp._solve(p, start=u)
        st, m = self._sqp._classify(p, ur)
        return ur, 1 + it, st, f"network + {it} SQP iteration(s): {m}"
