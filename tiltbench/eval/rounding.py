"""How far a run's numbers move when its arithmetic rounds differently.

Another CPU computes the same flight with other last bits (numpy's SIMD kernels and the
BLAS pick their summation order by the instructions they find), and a closed loop that
switches active sets, saturates or wanders near a bound grows those bits into visible
differences: a committed result can only be compared with a re-run on another machine within
what rounding alone can move it. This module measures that: it flies a run again with the
commands of the part that decides (the classical controller, or a trained policy) multiplied
every period by ``1 + ε z``, ``z = ±1`` drawn per element and ``ε`` a few units in the last
place of the commands' precision (:data:`CONTROLLER_EPS` for float64 controllers,
:data:`POLICY_EPS` for a policy's float32 actions), a few times with different draws, and
records each metric's largest deviation from the unperturbed run. A flight that damps such
differences moves by rounding level; a chaotic one by what it would move on another CPU.

``benchmarks/rounding_spread.py`` measures every committed benchmark result this way into
``docs/measurements/rounding_spread.json``; ``tests/test_committed_figures.py`` compares its
re-runs within a multiple of those deviations.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from functools import partial
from typing import Any

import numpy as np

from tiltbench.eval.bench import without_timings
from tiltbench.eval.runs import RunSpec, execute_run

CONTROLLER_EPS = 4 * 2.0 ** -53
"""Relative size of the perturbation of a classical controller's pseudo-controls (4 half
units in the last place of a float64)."""

POLICY_EPS = 4 * 2.0 ** -24
"""Relative size of the perturbation of a policy's actions (4 half units in the last place of
a float32, the precision torch computes them in)."""

SPREAD_FACTOR = 4.0
"""How many times the largest deviation of the measured repeats a re-run on another machine
may deviate (the repeats sample rounding's effect a few times; another CPU is one more
sample)."""

OUTCOME = ("success", "failure", "terminated")
"""The metrics that say how a run ended (compared exactly where rounding cannot change them)."""


class Rounded:
    """A controller or policy whose outputs are perturbed by ``1 + eps z`` (module docstring).

    Args:
        inner: ``inner(*args) -> array``: the classical controller ``(x, reference) -> v`` or a
            policy ``(obs, env) -> action``.
        eps: Relative size of the perturbation.
        seed: Seed of the signs ``z``.
    """

    def __init__(self, inner: Callable[..., Any], eps: float, seed: int) -> None:
        self.inner, self.eps, self.seed = inner, float(eps), int(seed)
        self.rng = np.random.default_rng(self.seed)

    def __call__(self, *args: Any) -> np.ndarray:
        out = np.asarray(self.inner(*args), dtype=float)
        return out * (1.0 + self.eps * self.rng.choice((-1.0, 1.0), size=out.shape))

    def reset(self) -> None:
        """Reset the inner controller (when it has a ``reset``) and the signs' generator."""
        if hasattr(self.inner, "reset"):
            self.inner.reset()
        self.rng = np.random.default_rng(self.seed)


def numeric_leaves(tree: Any, prefix: str = "") -> dict[str, float]:
    """Every number of a JSON-like tree by its dotted path (booleans and None left out).

    >>> numeric_leaves({"a": {"x": 1.0}, "b": [2, True], "c": None})
    {'a.x': 1.0, 'b[0]': 2.0}
    """
    out: dict[str, float] = {}
    if isinstance(tree, Mapping):
        for k in tree:
            out.update(numeric_leaves(tree[k], f"{prefix}.{k}" if prefix else str(k)))
    elif isinstance(tree, (list, tuple)):
        for i, v in enumerate(tree):
            out.update(numeric_leaves(v, f"{prefix}[{i}]"))
    elif isinstance(tree, (int, float)) and not isinstance(tree, bool):
        out[prefix] = float(tree)
    return out


def outcome(run: Mapping[str, Any]) -> dict[str, Any]:
    """How a run of ``results.json`` ended: :data:`OUTCOME` and its error's type."""
    m = run.get("metrics") or {}
    err = run.get("error")
    return {**{k: m.get(k) for k in OUTCOME},
            "error": None if err is None else str(err).split(":")[0]}


def deviations(runs: list[Mapping[str, Any]], reference: Mapping[str, Any]
               ) -> dict[str, float]:
    """The largest absolute deviation of each metric of ``runs`` from ``reference``'s.

    A metric that one of them lacks (e.g. a run that ended earlier has no later phase) is
    infinite: it may differ arbitrarily.
    """
    ref = numeric_leaves(reference.get("metrics") or {})
    got = [numeric_leaves(r.get("metrics") or {}) for r in runs]
    out: dict[str, float] = {}
    for path in sorted(set(ref).union(*got)):
        devs = [abs(g[path] - ref[path]) if path in g and path in ref else float("inf")
                for g in got]
        nan_alike = all(path in g and path in ref and np.isnan(g[path]) and np.isnan(ref[path])
                        for g in got)
        out[path] = 0.0 if nan_alike else max(devs)
    return out


def within_spread(got: float | None, want: float | None, deviation: float, rtol: float,
                  atol: float) -> bool:
    """Whether a re-measured number agrees with a committed one, given rounding's deviation.

    Within :data:`SPREAD_FACTOR` times ``deviation`` or within ``rtol`` relative / ``atol``
    absolute, whichever is wider; a number missing on one side agrees only where rounding
    made it appear or vanish (an infinite deviation); NaN agrees with NaN.
    """
    if got is None or want is None:
        return math.isinf(deviation)
    if math.isnan(got) or math.isnan(want):
        return math.isnan(got) and math.isnan(want)
    return abs(got - want) <= max(rtol * abs(want), atol, SPREAD_FACTOR * deviation)


COMMITTED_RTOL = COMMITTED_ATOL = 1e-6
"""Floor of the agreement of a re-run with a committed run (a flight that damps rounding)."""


def run_differences(fresh: Mapping[str, Any], old: Mapping[str, Any],
                    spread: Mapping[str, Any], where: str) -> list[str]:
    """How a re-run differs from its committed run beyond what rounding explains.

    Everything but the metrics and the error's message must be equal; the outcome too where
    no perturbed repeat changed it; each metric within :func:`within_spread` of the committed
    one (:data:`COMMITTED_RTOL` / :data:`COMMITTED_ATOL`).

    Args:
        fresh: The re-run (``results.json`` form, timings removed).
        old: The committed run (timings removed).
        spread: Its entry of ``rounding_spread.json`` (``outcome_stable``, ``deviation``).
        where: A label for the messages.

    Returns:
        One message per difference; empty when the two agree.
    """
    strip = lambda r: {k: v for k, v in r.items() if k not in ("metrics", "error")}  # noqa: E731
    out = [] if strip(fresh) == strip(old) else [f"{where}: {strip(fresh)!r} != {strip(old)!r}"]
    if spread["outcome_stable"] and outcome(fresh) != outcome(old):
        out.append(f"{where}.outcome: {outcome(fresh)!r} != {outcome(old)!r}")
    got, want = (numeric_leaves(r.get("metrics") or {}) for r in (fresh, old))
    dev = spread["deviation"]
    for path in sorted(set(got) | set(want)):
        if not within_spread(got.get(path), want.get(path), dev.get(path, 0.0),
                             COMMITTED_RTOL, COMMITTED_ATOL):
            out.append(f"{where}.metrics.{path}: {got.get(path)} != {want.get(path)} "
                       f"(rounding moved it by {dev.get(path, 0.0):.3g})")
    return out


def run_spec(run: Mapping[str, Any]) -> RunSpec:
    """The :class:`~tiltbench.eval.runs.RunSpec` of a run of ``results.json``."""
    return RunSpec(run["vehicle"], run["allocator"], run["scenario"], int(run["seed"]),
                   run["size"], run.get("wind", "calm"))


def rounding_spread(run: Mapping[str, Any], repeats: int = 3) -> dict[str, Any]:
    """Fly a committed run ``repeats`` times rounded differently and say how far it moved.

    Args:
        run: A run of ``results.json`` (an allocator's; a policy's, with ``policy``).
        repeats: Perturbed flights (seeds ``1 … repeats`` of :class:`Rounded`).

    Returns:
        ``{"key": [vehicle, allocator, scenario, seed], "repeats", "outcome_stable": every repeat
        ended as ``run`` did, "deviation": {metric path: largest absolute deviation}}``.
    """
    if not isinstance(repeats, int) or repeats < 1:
        raise ValueError("repeats: need at least 1")
    spec, policy = run_spec(run), run.get("policy")
    eps = CONTROLLER_EPS if policy is None else POLICY_EPS
    flown = [execute_run(spec, policy=policy, perturb=partial(Rounded, eps=eps, seed=s))
             for s in range(1, repeats + 1)]
    flown = [without_timings(r) for r in flown]
    return {"key": [run["vehicle"], run["allocator"], run["scenario"], run["seed"]],
            "repeats": repeats,
            "outcome_stable": all(outcome(r) == outcome(run) for r in flown),
            "deviation": deviations(flown, without_timings(run))}
