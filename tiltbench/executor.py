"""Where parallel work runs: local processes or a Ray cluster, behind one interface.

The benchmark runs, the failure matrix, the local-minimum study, teacher labelling for the
neural allocator and ``tiltbench sweep`` are lists of independent tasks: a module-level
function and its arguments. :func:`make_executor` gives the engine that runs them:

- ``"local"`` (the default): a process pool on the local machine (``jobs`` processes; 1 runs in
  this process). A worker that dies takes the pool with it; the unfinished tasks are resubmitted
  to a fresh pool, up to ``max_retries`` times.
- ``"ray"``: Ray tasks (one CPU each). With an address (``address=`` or ``RAY_ADDRESS``) the
  executor joins that cluster; with neither it starts a private Ray instance with ``jobs`` CPUs
  and stops it on :meth:`Executor.close`. A task whose worker or node dies is retried by Ray
  (``max_retries``); an exception raised by the task itself is not retried.

Either way a task's own exception reaches the caller unchanged, results come back in the order
of the tasks whatever order they finished in, and a :class:`TaskStore` keeps each finished
result on disk (written atomically) so an interrupted command resumes from what finished.
Tasks must not write files the driver reads: on a cluster they run on other machines, so
everything comes back as the return value.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import pickle
import shutil
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from tiltbench import __version__
from tiltbench.artefacts import atomic_write

BACKENDS = ("local", "ray")
"""The executor backends."""

_MISSING = object()

MAX_RETRIES = 3
"""How often a task whose worker died is run again before the command fails."""


class Executor(ABC):
    """Runs a module-level function over a list of argument tuples.

    Attributes:
        backend: ``"local"`` or ``"ray"``.
        cpus: CPUs the executor runs tasks on (the pool size, or the Ray cluster's CPUs).
    """

    backend: str = ""
    cpus: int = 1

    @abstractmethod
    def _run(self, fn: Callable[..., Any], tasks: list[tuple]) -> Iterator[tuple[int, Any]]:
        """Yield ``(index into tasks, result)`` as tasks finish."""

    def map(self, fn: Callable[..., Any], tasks: Sequence[tuple], *, desc: str = "tasks",
            progress: bool = False, store: TaskStore | None = None,
            unit: str = "task", on_result: Callable[[int, Any], None] | None = None,
            keep: bool = True) -> list[Any]:
        """Run ``fn(*task)`` for every task; the results in the order of ``tasks``.

        Args:
            fn: A function importable by name (module level) on every worker.
            tasks: Argument tuples, each picklable.
            desc: Label of the progress bar.
            progress: Show a progress bar.
            store: Results already finished are taken from it; new ones are added as they
                finish (so an interrupted call resumes).
            unit: Unit of the progress bar.
            on_result: Called as ``on_result(index, result)`` in this process as each new
                result arrives (e.g. to write it), in the order they finish.
            keep: Keep the results to return them; False returns Nones, so results handed
                to ``on_result`` (e.g. millions of labelled samples) are not all held in memory.

        Raises:
            Exception: the first exception a task raised (other tasks may be lost with it,
                their finished results stay in ``store``).
        """
        tasks = [tuple(t) for t in tasks]
        results: list[Any] = [None] * len(tasks)
        keys = [store.key(fn, t) for t in tasks] if store is not None else []
        todo = []
        for i in range(len(tasks)):
            found = store.get(keys[i], _MISSING) if store is not None else _MISSING
            if found is _MISSING:
                todo.append(i)
            else:
                results[i] = found
        bar = tqdm(total=len(tasks), initial=len(tasks) - len(todo), desc=desc, unit=unit,
                   disable=not progress)
        try:
            for j, res in self._run(fn, [tasks[i] for i in todo]):
                i = todo[j]
                if keep:
                    results[i] = res
                if store is not None:
                    store.put(keys[i], res)
                if on_result is not None:
                    on_result(i, res)
                bar.update()
        finally:
            bar.close()
        return results

    def close(self) -> None:  # noqa: B027 - most executors hold nothing to release
        """Release the workers (a private Ray instance is shut down)."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def describe(self) -> dict[str, Any]:
        """What ran the tasks, for results files."""
        return {"backend": self.backend, "cpus": self.cpus}


class LocalExecutor(Executor):
    """A process pool on the local machine (``jobs = 1``: in this process, no pool).

    The pool starts on the first call with more than one task and is kept until
    :meth:`close`, so later calls reuse warm workers (their compiled kernels loaded).
    """

    backend = "local"

    def __init__(self, jobs: int = 1, max_retries: int = MAX_RETRIES) -> None:
        if not isinstance(jobs, int) or isinstance(jobs, bool) or jobs < 1:
            raise ValueError(f"jobs: need a positive integer, got {jobs!r}")
        self.cpus = jobs
        self.max_retries = max_retries
        self._pool: ProcessPoolExecutor | None = None

    def _run(self, fn: Callable[..., Any], tasks: list[tuple]) -> Iterator[tuple[int, Any]]:
        if self.cpus == 1 or len(tasks) <= 1:
            for i, t in enumerate(tasks):
                yield i, fn(*t)
            return
        pending = set(range(len(tasks)))
        for attempt in range(self.max_retries + 1):
            if self._pool is None:
                self._pool = ProcessPoolExecutor(max_workers=self.cpus)
            try:
                futures = {self._pool.submit(fn, *tasks[i]): i for i in sorted(pending)}
                waiting = set(futures)
                try:
                    while waiting:
                        done, waiting = wait(waiting, return_when=FIRST_COMPLETED)
                        for fut in done:
                            res = fut.result()  # a task's own exception propagates
                            pending.discard(futures[fut])
                            yield futures[fut], res
                finally:
                    for fut in waiting:  # an error or an interruption: drop the rest
                        fut.cancel()
                return
            except BrokenProcessPool:
                # a worker died (killed, out of memory): a fresh pool runs what did not finish
                self._pool.shutdown(wait=False, cancel_futures=True)
                self._pool = None
                if attempt == self.max_retries:
                    raise

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class RayExecutor(Executor):
    """Ray tasks, on a cluster (``address``) or on a private local instance.

    Args:
        jobs: CPUs of the private instance (ignored when joining a cluster).
        address: ``host:port`` of a running cluster's head (default ``RAY_ADDRESS``).
        max_retries: Retries of a task whose worker died.
        task_cpus: CPUs reserved per task.

    Raises:
        ModuleNotFoundError: when Ray is not installed (the ``cluster`` extra).
    """

    backend = "ray"

    def __init__(self, jobs: int = 1, address: str | None = None,
                 max_retries: int = MAX_RETRIES, task_cpus: float = 1.0) -> None:
        try:
            import ray
        except ModuleNotFoundError as exc:
            raise ModuleNotFoundError(
                "backend 'ray' needs Ray: pip install 'tiltbench[cluster]'", name="ray") from exc
        if not isinstance(jobs, int) or isinstance(jobs, bool) or jobs < 1:
            raise ValueError(f"jobs: need a positive integer, got {jobs!r}")
        self._ray = ray
        self.address = address or os.environ.get("RAY_ADDRESS") or None
        self.max_retries = max_retries
        self.task_cpus = task_cpus
        self._owns = False
        if not ray.is_initialized():
            if self.address:
                ray.init(address=self.address, log_to_driver=False,
                         logging_level=logging.WARNING)
            else:
                ray.init(num_cpus=jobs, include_dashboard=False, log_to_driver=False,
                         logging_level=logging.WARNING)
            self._owns = True
        self.cpus = int(ray.cluster_resources().get("CPU", jobs))
        self._remotes: dict[Callable[..., Any], Any] = {}

    def _remote(self, fn: Callable[..., Any]) -> Any:
        if fn not in self._remotes:
            self._remotes[fn] = self._ray.remote(
                num_cpus=self.task_cpus, max_retries=self.max_retries,
                retry_exceptions=False)(fn)
        return self._remotes[fn]

    def _run(self, fn: Callable[..., Any], tasks: list[tuple]) -> Iterator[tuple[int, Any]]:
        ray = self._ray
        remote = self._remote(fn)
        refs = {remote.remote(*t): i for i, t in enumerate(tasks)}
        waiting = list(refs)
        try:
            while waiting:
                done, waiting = ray.wait(waiting, num_returns=1)
                for ref in done:
                    try:
                        res = ray.get(ref)
                    except ray.exceptions.RayTaskError as exc:
                        raise exc.as_instanceof_cause() from None
                    yield refs[ref], res
        finally:
            for ref in waiting:  # an error or an interruption: stop what is still queued
                ray.cancel(ref)

    def close(self) -> None:
        if self._owns and self._ray.is_initialized():
            self._ray.shutdown()
        self._owns = False

    def describe(self) -> dict[str, Any]:
        return {"backend": self.backend, "cpus": self.cpus,
                "address": self.address or "local instance"}


def make_executor(backend: str = "local", jobs: int = 1, address: str | None = None
                  ) -> Executor:
    """The executor of a command line's ``--backend``, ``--jobs`` and ``--address``.

    Args:
        backend: ``"local"`` or ``"ray"``.
        jobs: Local processes, or the CPUs of a private Ray instance.
        address: A Ray cluster to join (``backend="ray"`` only; default ``RAY_ADDRESS``).

    Raises:
        ValueError: naming the argument for an unknown backend, a bad ``jobs``, or an
            address with the local backend.
    """
    if backend not in BACKENDS:
        raise ValueError(f"backend: expected one of {BACKENDS}, got {backend!r}")
    if backend == "local":
        if address:
            raise ValueError("address: only the 'ray' backend joins a cluster")
        return LocalExecutor(jobs)
    return RayExecutor(jobs, address)


def _canonical(obj: Any) -> Any:
    """A JSON-able identity of a task argument, exact for arrays."""
    if isinstance(obj, np.ndarray):
        data = np.ascontiguousarray(obj)
        return ["ndarray", str(data.dtype), list(data.shape),
                hashlib.sha256(data.tobytes()).hexdigest()]
    if isinstance(obj, (list, tuple)):
        return [type(obj).__name__, [_canonical(o) for o in obj]]
    if isinstance(obj, dict):
        return ["dict", [[repr(k), _canonical(v)] for k, v in sorted(obj.items(), key=repr)]]
    return repr(obj)


class TaskStore:
    """Finished task results in a folder, one file per task, written atomically.

    A task's key hashes the function's qualified name, its arguments and the package version,
    so a changed task never reuses a stale result.

    Args:
        folder: The folder (created on first use).
    """

    def __init__(self, folder: str | os.PathLike) -> None:
        self.folder = Path(folder)

    @staticmethod
    def key(fn: Callable[..., Any], task: tuple) -> str:
        """The file name of a task's result.

        Arrays count by their exact bytes (``repr`` rounds and elides them); other objects by
        ``repr`` (the vehicles' is their parameters).
        """
        ident = [fn.__module__, fn.__qualname__, __version__, _canonical(task)]
        return hashlib.sha256(json.dumps(ident).encode()).hexdigest()[:24]

    def _path(self, key: str) -> Path:
        return self.folder / f"{key}.pkl"

    def get(self, key: str, default: Any = None) -> Any:
        """The stored result (``default`` when missing or unreadable)."""
        try:
            with open(self._path(key), "rb") as f:
                return pickle.load(f)
        except (OSError, EOFError, pickle.UnpicklingError, AttributeError, ImportError):
            return default

    def put(self, key: str, result: Any) -> None:
        """Store a result (atomically: a crash leaves the old file or none)."""
        atomic_write(self._path(key), pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL))

    def count(self) -> int:
        """Stored results."""
        return len(list(self.folder.glob("*.pkl"))) if self.folder.exists() else 0

    def clear(self) -> None:
        """Remove the folder and everything in it."""
        shutil.rmtree(self.folder, ignore_errors=True)
