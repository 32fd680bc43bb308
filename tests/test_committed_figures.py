"""The committed benchmark results re-run: the figures in the README cannot drift unseen.

Each small preset behind a README table is flown again and compared, run by run, with its
committed ``results.json`` (timings aside).

Tolerances, measured across two machines (the files were written on one, and an AMD EPYC
without AVX-512 re-ran them; numpy's SIMD kernels and the BLAS differ in the last bits):

* Runs on the design model (seed 0) and every run of the default benchmark: 1e-6 relative,
  with 1e-6 absolute for quantities at rounding level (a residual angle of 1e-7 deg came out
  2e-9 on the other machine). So a change that moves a number at all — physics, a
  controller, an allocator — fails here until its results are re-measured and committed
  with the command in ``results.json``.
* Two design-model metrics are ill-conditioned at rounding level and get 1 % relative, 1e-3
  absolute: ``residual_angle_deg`` (the mean of ``arccos`` of cosines within rounding of 1,
  where ``arccos`` turns an error of 1e-16 into ~1e-8 rad per sample) and ``tilt_variation``
  (the summed size of the tilt's moves, rounding-level for an allocator that holds its tilts).
  Measured: on an AMD EPYC with AVX-512 (2026-12-20) the tiltrotor's ``nullspace`` transition at
  65d096a gave 0.9059° and 0.00809 rad/s against the committed 0.9024° and 0.00749, every other
  number of that run within 1e-6.
* Runs on drawn plants (seeds > 0: sensor noise, delay, backlash): the drawn plant's
  parameters, the outcome (success, failure, termination) and the error type exactly; the
  tracking and cross-coupling MSE within 25 % (0.01 absolute). These closed loops switch
  active sets and saturations, and last-bit differences grow: between the two machines the
  quad-plane's drawn-plant runs differed by up to 16 % in tracking MSE and 9 % in status
  counts, and bit-for-bit agreement is only possible on the machine that wrote the file.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

import tiltbench
from tiltbench.eval.bench import run_bench, without_timings

ROOT = Path(tiltbench.__file__).parent.parent
RTOL, ATOL = 1e-6, 1e-6
PLANT_RTOL, PLANT_ATOL = 0.25, 0.01
ILL_CONDITIONED = ("residual_angle_deg", "tilt_variation")
"""Design-model metrics compared within :data:`ILL_RTOL` / :data:`ILL_ATOL` (module docstring)."""
ILL_RTOL, ILL_ATOL = 1e-2, 1e-3
PLANT_METRICS = ("tracking_mse", "cross_coupling_mse")
"""What a drawn-plant run is held to within the loose tolerance (the rest of its metrics:
not compared; its outcome: exactly)."""


def _close(a, b, where: str, rtol: float = RTOL, atol: float = ATOL) -> list[str]:
    """Where two JSON-like values differ beyond the tolerances (numbers) or at all (the rest)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{where}: keys {sorted(set(a) ^ set(b))}"] if set(a) != set(b) else []
        return out + [d for k in sorted(set(a) & set(b))
                      for d in _close(a[k], b[k], f"{where}.{k}", rtol, atol)]
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        if len(a) != len(b):
            return [f"{where}: lengths {len(a)} != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True))
                for d in _close(x, y, f"{where}[{i}]", rtol, atol)]
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and \
            not isinstance(a, bool) and not isinstance(b, bool):
        ok = math.isclose(a, b, rel_tol=rtol, abs_tol=atol) or (math.isnan(a) and math.isnan(b))
        return [] if ok else [f"{where}: {a} != {b}"]
    return [] if a == b else [f"{where}: {a!r} != {b!r}"]


def _run_diffs(fresh: dict, old: dict, where: str) -> list[str]:
    """:func:`_close` for one run: strict on the design model, loose on a drawn plant.

    Everything but the metrics is compared strictly; of the metrics, the design model's are
    strict except :data:`ILL_CONDITIONED`, a drawn plant's outcome is strict and its
    :data:`PLANT_METRICS` loose (the rest of them not compared).
    """
    fm, om = fresh.get("metrics") or {}, old.get("metrics") or {}
    if fresh.get("seed"):
        strict = ("success", "failure", "terminated")
        loose, rtol, atol = PLANT_METRICS, PLANT_RTOL, PLANT_ATOL
    else:
        strict = tuple(k for k in fm.keys() | om.keys() if k not in ILL_CONDITIONED)
        loose, rtol, atol = ILL_CONDITIONED, ILL_RTOL, ILL_ATOL
    rest = {k: v for k, v in fresh.items() if k != "metrics"}
    out = _close(rest, {k: v for k, v in old.items() if k != "metrics"}, where)
    out += _close({k: fm.get(k) for k in strict}, {k: om.get(k) for k in strict},
                  f"{where}.metrics")
    for k in loose:
        out += _close(fm.get(k), om.get(k), f"{where}.metrics.{k}", rtol, atol)
    return out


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
    diffs = [d for r in fresh_runs
             for d in _run_diffs(r, by_key[key(r)], "/".join(map(str, key(r))))]
    assert diffs == [], diffs[:10]


def test_the_comparison_sees_a_moved_number():
    assert _close({"a": [1.0, 2.0]}, {"a": [1.0, 2.0 * (1 + 1e-9)]}, "r") == []
    assert _close({"a": [1.0, 2.0]}, {"a": [1.0, 2.0 * (1 + 1e-5)]}, "r") != []
    assert _close({"a": 1e-7}, {"a": 2e-9}, "r") == []  # rounding-level quantities
    assert _close({"a": 1e-3}, {"a": 1.1e-3}, "r") != []
    assert _close({"a": "x"}, {"a": "y"}, "r") and _close({"a": 1}, {"b": 1}, "r")
    nominal = {"seed": 0, "plant": None, "metrics": {"tracking_mse": {"x": 1.0},
                                                      "success": True, "statuses": {"ok": 9}}}
    drawn = {**nominal, "seed": 1, "plant": {"mass": 2.0}}

    def moved(run: dict, **metrics: object) -> dict:
        return {**run, "metrics": {**run["metrics"], **metrics}}

    assert _run_diffs(moved(nominal, statuses={"ok": 8}), nominal, "r") != []
    assert _run_diffs(moved(nominal, tilt_variation=1e-4), moved(nominal, tilt_variation=8e-4),
                      "r") == []
    assert _run_diffs(moved(nominal, tilt_variation=21.3), moved(nominal, tilt_variation=21.7),
                      "r") != []
    assert _run_diffs(moved(nominal, residual_angle_deg=0.906),
                      moved(nominal, residual_angle_deg=0.902), "r") == []
    assert _run_diffs(moved(nominal, residual_angle_deg=0.95),
                      moved(nominal, residual_angle_deg=0.90), "r") != []
    assert _run_diffs(moved(nominal, tracking_mse={"x": 1.0 + 1e-5}), nominal, "r") != []
    assert _run_diffs(moved(drawn, statuses={"ok": 8}), drawn, "r") == []
    assert _run_diffs(moved(drawn, tracking_mse={"x": 1.2}), drawn, "r") == []
    assert _run_diffs(moved(drawn, tracking_mse={"x": 1.5}), drawn, "r") != []
    assert _run_diffs(moved(drawn, success=False), drawn, "r") != []
    assert _run_diffs({**drawn, "plant": {"mass": 2.1}}, drawn, "r") != []


@pytest.mark.slow
def test_the_default_benchmark_reproduces_its_committed_results(tmp_path):
    """docs/measurements/bench_all.json (the README's quad-plane table): every run."""
    committed = json.loads((ROOT / "docs" / "measurements" / "bench_all.json").read_text())
    fresh = run_bench(out=tmp_path, jobs=2, progress=False, plots=False,
                      preset=committed["preset"], seeds=committed["seeds"],
                      size=committed["size"])
    fresh_runs = json.loads(json.dumps([without_timings(r) for r in fresh["runs"]]))
    old_runs = [without_timings(r) for r in committed["runs"]]
    assert len(fresh_runs) == len(old_runs)
    diffs = [d for i, (r, o) in enumerate(zip(fresh_runs, old_runs, strict=True))
             for d in _run_diffs(r, o, f"runs[{i}]")]
    assert diffs == [], diffs[:10]
