"""Teacher-labelled datasets for the distilled allocator (seed 001 eq. 9).

Samples ``(x, u0, v)`` over the vehicle's ranges (:mod:`tiltbench.training.sampling`) are
labelled by the ``sqp`` allocator: its solution, status, iterations, residual norm and eq. 9
cost. Solves that did not converge (``max_iterations``, ``failed``, ``time_budget``) are kept
in the file with ``teacher_ok = False`` and counted in the metadata — training leaves them out,
nothing is dropped.

Generation is split in fixed chunks, each drawn from ``default_rng([seed, chunk])`` and
labelled by a fresh teacher with its warm-start memory reset before every sample, so a chunk's
content does not depend on which process or machine made it or when. Chunks are executor tasks
(:mod:`tiltbench.executor`: local processes or Ray); each returns its arrays and the calling
process writes them atomically to a work folder, so a cluster needs no shared file system. An
interrupted generation resumes by skipping the chunks already there, and the assembled file is
identical to an uninterrupted run and to one labelled on another backend (same content hash).
"""

from __future__ import annotations

import hashlib
import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tiltbench.allocators import make_allocator
from tiltbench.allocators.problem import build_problems
from tiltbench.artefacts import atomic_write_with
from tiltbench.executor import Executor, LocalExecutor
from tiltbench.training.sampling import features, ranges, sample
from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.base import Vehicle

ARRAYS = ("x", "u0", "target", "u", "teacher_ok", "iterations", "residual", "cost")
OK_STATUSES = ("optimal", "saturated", "infeasible_demand")
"""Teacher statuses used as labels (a converged solve, whether or not the demand was met)."""


def content_hash(arrays: dict[str, np.ndarray]) -> str:
    """SHA-256 of the arrays' bytes, in :data:`ARRAYS` order."""
    h = hashlib.sha256()
    for k in ARRAYS:
        a = np.ascontiguousarray(arrays[k])
        h.update(k.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


@dataclass
class Dataset:
    """Teacher-labelled samples.

    Attributes:
        x: States, ``(N, n_x)``.
        u0: Current actuators, ``(N, n_u)``.
        target: Demand the teacher solved for, ``(N, n_v)`` (absolute pseudo-control).
        u: Teacher solutions, ``(N, n_u)``.
        teacher_ok: Teacher converged, ``(N,)`` bool.
        iterations: Teacher iterations, ``(N,)``.
        residual: ``|f(x, u) − target|``, ``(N,)``.
        cost: Teacher's eq. 9 cost, ``(N,)``.
        meta: Vehicle, parameter hash, ranges, teacher options, seed, counts, content hash.
    """

    x: np.ndarray
    u0: np.ndarray
    target: np.ndarray
    u: np.ndarray
    teacher_ok: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray
    cost: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.x)

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays by name."""
        return {k: getattr(self, k) for k in ARRAYS}

    def concat(self, other: Dataset) -> Dataset:
        """This dataset followed by ``other`` (metadata of this one, counts updated)."""
        arrs = {k: np.concatenate([getattr(self, k), getattr(other, k)]) for k in ARRAYS}
        meta = dict(self.meta)
        meta.update(_counts(arrs), content_hash=content_hash(arrs))
        return Dataset(**arrs, meta=meta)

    def save(self, path: str | os.PathLike) -> Path:
        """Write the ``.npz`` file (arrays plus the JSON metadata), atomically."""
        meta = np.array(json.dumps(self.meta, sort_keys=True))
        return atomic_write_with(
            path, lambda tmp: np.savez_compressed(tmp, meta=meta, **self.arrays()))

    @classmethod
    def load(cls, path: str | os.PathLike) -> Dataset:
        """Read a dataset file, checking its content hash.

        Raises:
            ValueError: for a file that is not a dataset or whose content does not match.
        """
        try:
            with np.load(path, allow_pickle=False) as f:
                arrs = {k: f[k] for k in ARRAYS}
                meta = json.loads(str(f["meta"]))
        except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            raise ValueError(f"path: {path} is not a readable tiltbench dataset ({exc})") from exc
        if meta.get("content_hash") and meta["content_hash"] != content_hash(arrs):
            raise ValueError(f"path: {path} content hash does not match its metadata")
        return cls(**arrs, meta=meta)


def _counts(arrs: dict[str, np.ndarray]) -> dict[str, int]:
    return {"n_samples": int(len(arrs["x"])), "n_teacher_failed": int((~arrs["teacher_ok"]).sum())}


def teacher(vehicle: Vehicle, **options: Any) -> Any:
    """The ``sqp`` teacher with the seed's options (overridable)."""
    return make_allocator("sqp", vehicle, **options)


def eq9_costs(alloc: Any, x: np.ndarray, u0: np.ndarray, target: np.ndarray,
              u: np.ndarray) -> np.ndarray:
    """Seed 001 eq. 9 cost of actuators ``u`` for each sample, as the teacher defines it.

    Args:
        alloc: The ``sqp`` allocator (its weights, γ_u, normalisation and ``u_d``).
        x: States, ``(N, n_x)``.
        u0: Current actuators, ``(N, n_u)``.
        target: Demands, ``(N, n_v)``.
        u: Actuators to score, ``(N, n_u)``.

    Returns:
        Costs, ``(N,)``.
    """
    problems, _ = build_problems(alloc.vehicle, target, u0, x, None, None, None, alloc.lower,
                                 alloc.upper, held=alloc.held)
    return np.array([alloc.cost(p, ui) for p, ui in zip(problems, u, strict=True)])


def label(vehicle: Vehicle, x: np.ndarray, u0: np.ndarray, target: np.ndarray,
          teacher_options: dict[str, Any] | None = None) -> dict[str, np.ndarray]:
    """Label samples with the teacher (reset before each, so the order does not matter).

    Returns:
        The :data:`ARRAYS` of a dataset.
    """
    alloc = teacher(vehicle, **(teacher_options or {}))
    n = len(x)
    out = {"x": np.asarray(x, float), "u0": np.asarray(u0, float),
           "target": np.asarray(target, float), "u": np.empty((n, vehicle.n_u)),
           "teacher_ok": np.empty(n, bool), "iterations": np.empty(n, np.int64),
           "residual": np.empty(n), "cost": np.empty(n)}
    for i in range(n):
        alloc.reset()
        res = alloc.allocate(target[i], u0=u0[i], x=x[i])
        out["u"][i] = res.u
        out["teacher_ok"][i] = res.status in OK_STATUSES
        out["iterations"][i] = res.iterations
        out["residual"][i] = float(np.linalg.norm(res.residual))
    out["u0"] = np.clip(out["u0"], vehicle.lower, vehicle.upper)
    out["cost"] = eq9_costs(alloc, out["x"], out["u0"], out["target"], out["u"])
    return out


def label_on(executor: Executor | None, vehicle: Vehicle, x: np.ndarray, u0: np.ndarray,
             target: np.ndarray, teacher_options: dict[str, Any] | None = None,
             chunk: int = 500) -> dict[str, np.ndarray]:
    """:func:`label` split into tasks of ``chunk`` samples on an executor (None: here).

    The same arrays as one :func:`label` call: the teacher is reset before every sample.
    """
    if executor is None or len(x) <= chunk:
        return label(vehicle, x, u0, target, teacher_options)
    tasks = [(vehicle, x[a:a + chunk], u0[a:a + chunk], target[a:a + chunk], teacher_options)
             for a in range(0, len(x), chunk)]
    parts = executor.map(label, tasks)
    return {k: np.concatenate([p[k] for p in parts]) for k in ARRAYS}


def label_chunk(vehicle_name: str, seed: int, index: int, size: int,
                teacher_options: dict[str, Any]) -> dict[str, np.ndarray]:
    """Draw chunk ``index`` from ``default_rng([seed, index])`` and label it (an executor task).

    Returns:
        The :data:`ARRAYS` of the chunk's ``size`` samples.
    """
    vehicle = make_vehicle(vehicle_name)
    rng = np.random.default_rng([seed, index])
    x, u0, v = sample(vehicle, rng, size)
    return label(vehicle, x, u0, v, teacher_options)


def _chunk_ok(path: Path) -> bool:
    try:
        with np.load(path) as f:
            return all(k in f for k in ARRAYS)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        return False


def generate(vehicle_name: str, n_samples: int, seed: int = 0, *,
             workdir: str | os.PathLike, chunk_size: int = 500, jobs: int = 1,
             teacher_options: dict[str, Any] | None = None, progress: bool = False,
             max_chunks: int | None = None, executor: Executor | None = None) -> Dataset:
    """Generate (or resume) a teacher-labelled dataset.

    Args:
        vehicle_name: A vehicle whose profile has sampling ranges (default parameters).
        n_samples: Number of samples (rounded up to whole chunks).
        seed: Seed of the sampling.
        workdir: Folder for the chunks (resumable); the assembled dataset is returned.
        chunk_size: Samples per chunk.
        jobs: Local worker processes (when no ``executor`` is given).
        teacher_options: Options for the ``sqp`` teacher.
        progress: Show a progress bar.
        max_chunks: Make at most this many new chunks, then stop (raises ``InterruptedError``;
            used to test resumption).
        executor: Where the chunks are labelled (default local processes, ``jobs``).

    Returns:
        The dataset, with metadata (vehicle, parameter hash, ranges, teacher options, seed,
        counts, content hash).
    """
    if n_samples < 1 or chunk_size < 1:
        raise ValueError("n_samples, chunk_size: must be positive")
    vehicle = make_vehicle(vehicle_name)
    opts = dict(teacher_options or {})
    work = Path(workdir)
    work.mkdir(parents=True, exist_ok=True)
    n_chunks = -(-n_samples // chunk_size)
    # the name pins everything a chunk's content depends on: a changed range or teacher
    # option never reuses stale chunks
    key = hashlib.sha256(json.dumps([dict(ranges(vehicle)), opts, vehicle.params_hash()],
                                    sort_keys=True, default=str).encode()).hexdigest()[:10]
    paths = [work / f"chunk_{vehicle_name}_{key}_{seed}_{i:05d}_{chunk_size}.npz"
             for i in range(n_chunks)]
    todo = [i for i, p in enumerate(paths) if not _chunk_ok(p)]
    interrupted = max_chunks is not None and len(todo) > max_chunks
    if interrupted:
        todo = todo[:max_chunks]
    ex = executor if executor is not None else LocalExecutor(jobs)

    def write(k: int, arrs: dict[str, np.ndarray]) -> None:
        # each chunk is written as soon as it is back: an interruption loses only the
        # chunks in flight
        atomic_write_with(paths[todo[k]], lambda tmp: np.savez(tmp, **arrs))

    try:
        ex.map(label_chunk, [(vehicle_name, seed, i, chunk_size, opts) for i in todo],
               desc=f"labelling {vehicle_name}", progress=progress, unit="chunk",
               on_result=write, keep=False)
    finally:
        if executor is None:
            ex.close()
    if interrupted:
        raise InterruptedError(f"stopped after {max_chunks} new chunks; run again to resume")
    parts = []
    for p in paths:
        with np.load(p) as f:
            parts.append({k: f[k] for k in ARRAYS})
    arrs = {k: np.concatenate([q[k] for q in parts])[:n_samples] for k in ARRAYS}
    meta = {"vehicle": vehicle_name, "params_hash": vehicle.params_hash(),
            "ranges": dict(ranges(vehicle)), "state_features": list(features(vehicle)),
            "teacher": {"name": "sqp", **{k: _plain(v) for k, v in opts.items()}},
            "seed": seed, "chunk_size": chunk_size, **_counts(arrs),
            "content_hash": content_hash(arrs)}
    return Dataset(**arrs, meta=meta)


def _plain(v: Any) -> Any:
    return v.tolist() if isinstance(v, np.ndarray) else v
