"""The committed benchmark results re-run: the figures in the README cannot drift unseen.

Each small preset behind a README table is flown again and compared, run by run, with its
committed ``results.json`` (timings aside). Tolerance: 1e-6 relative, so a change that moves a
number at all — physics, a controller, an allocator, the plant draws — fails here until its
results are re-measured and committed with the command in ``results.json``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

import tiltbench
from tiltbench.eval.bench import run_bench, without_timings

ROOT = Path(tiltbench.__file__).parent.parent
RTOL = 1e-6


def _close(a, b, where: str) -> list[str]:
    """Where two JSON-like values differ beyond ``RTOL`` (numbers) or at all (the rest)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{where}: keys {sorted(set(a) ^ set(b))}"] if set(a) != set(b) else []
        return out + [d for k in set(a) & set(b) for d in _close(a[k], b[k], f"{where}.{k}")]
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        if len(a) != len(b):
            return [f"{where}: lengths {len(a)} != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True))
                for d in _close(x, y, f"{where}[{i}]")]
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and \
            not isinstance(a, bool) and not isinstance(b, bool):
        ok = math.isclose(a, b, rel_tol=RTOL, abs_tol=1e-12) or (math.isnan(a) and math.isnan(b))
        return [] if ok else [f"{where}: {a} != {b}"]
    return [] if a == b else [f"{where}: {a!r} != {b!r}"]


@pytest.mark.slow
@pytest.mark.parametrize("vehicle", ["pvtol", "quadplane", "tiltrotor"])
def test_the_plant_presets_reproduce_their_committed_results(vehicle, tmp_path):
    committed = json.loads((ROOT / "docs" / "measurements" / "plants" / vehicle /
                            "results.json").read_text())
    assert committed["command"].startswith(f"tiltbench bench --preset {vehicle}-paper --seeds 5")
    fresh = run_bench(out=tmp_path, jobs=2, progress=False, plots=False,
                      preset=f"{vehicle}-paper", seeds=committed["seeds"],
                      size=committed["size"])
    fresh_runs = json.loads(json.dumps([without_timings(r) for r in fresh["runs"]]))
    old_runs = [without_timings(r) for r in committed["runs"]]
    key = lambda r: (r["allocator"], r["scenario"], r["seed"])  # noqa: E731
    assert sorted(map(key, fresh_runs)) == sorted(map(key, old_runs))
    by_key = {key(r): r for r in old_runs}
    diffs = [d for r in fresh_runs for d in _close(r, by_key[key(r)], "/".join(map(str, key(r))))]
    assert diffs == [], diffs[:10]


def test_the_comparison_sees_a_moved_number():
    assert _close({"a": [1.0, 2.0]}, {"a": [1.0, 2.0 * (1 + 1e-9)]}, "r") == []
    assert _close({"a": [1.0, 2.0]}, {"a": [1.0, 2.0 * (1 + 1e-5)]}, "r") != []
    assert _close({"a": "x"}, {"a": "y"}, "r") and _close({"a": 1}, {"b": 1}, "r")


@pytest.mark.slow
def test_the_default_benchmark_reproduces_its_committed_results(tmp_path):
    """docs/measurements/bench_all.json (the README's quad-plane table): every run."""
    committed = json.loads((ROOT / "docs" / "measurements" / "bench_all.json").read_text())
    fresh = run_bench(out=tmp_path, jobs=2, progress=False, plots=False,
                      preset=committed["preset"], seeds=committed["seeds"],
                      size=committed["size"])
    fresh_runs = json.loads(json.dumps([without_timings(r) for r in fresh["runs"]]))
    old_runs = [without_timings(r) for r in committed["runs"]]
    diffs = _close(fresh_runs, old_runs, "runs")
    assert diffs == [], diffs[:10]
