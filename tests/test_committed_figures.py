"""The committed benchmark results re-run: the figures in the README cannot drift unseen.

Each small preset behind a README table is flown again and compared, run by run, with its
committed ``results.json`` (timings aside).

What may differ is measured, not chosen: another CPU rounds the same arithmetic differently
in the last bits, and a closed loop that switches active sets or saturates grows those bits.
``benchmarks/rounding_spread.py`` flew every committed run again with its commands perturbed
at rounding level (:mod:`tiltbench.eval.rounding`) and recorded in
``docs/measurements/rounding_spread.json`` each metric's largest deviation over the repeats.
A re-run then agrees with a committed run when

* everything but the metrics and the error's message (the run's names, its drawn plant's
  parameters) is equal;
* its outcome (success, failure reason, termination, error type) is equal wherever no
  perturbed repeat changed it;
* every metric lies within ``SPREAD_FACTOR`` (4) times its measured deviation, or within
  :data:`RTOL` relative / :data:`ATOL` absolute of the committed number, whichever is wider
  (a metric that rounding made appear or vanish may be missing on either side).

A flight that damps rounding is held at 1e-6; a chaotic one by how far rounding moves it.
A change of physics, a controller or an allocator moves the numbers beyond both, and fails
here until its results (and their spread) are re-measured and committed.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

import tiltbench
from tiltbench.eval.bench import run_bench, without_timings
from tiltbench.eval.rounding import COMMITTED_ATOL, COMMITTED_RTOL, SPREAD_FACTOR, run_differences

ROOT = Path(tiltbench.__file__).parent.parent
MEASURED = ROOT / "docs" / "measurements"
RTOL, ATOL = COMMITTED_RTOL, COMMITTED_ATOL
"""Floors of the comparison: the agreement of re-runs on one machine is bit for bit; these
leave room for a result written with rounding of its own (JSON's 17 digits) and for
quantities at rounding level (a residual of 1e-16)."""


def spread_of(results: str) -> dict[tuple, dict[str, Any]]:
    """The measured rounding spread of each run of a committed results file, by run key."""
    doc = json.loads((MEASURED / "rounding_spread.json").read_text())
    committed = json.loads((MEASURED / results).read_text())
    measured = doc["results"][results]
    assert measured["created"] == committed["created"], \
        f"{results} was re-measured after its rounding spread: run benchmarks/rounding_spread.py"
    return {tuple(s["key"]): s for s in measured["runs"]}


def _compare(fresh: dict, results: str) -> None:
    committed = json.loads((MEASURED / results).read_text())
    spreads = spread_of(results)
    fresh_runs = json.loads(json.dumps([without_timings(r) for r in fresh["runs"]]))
    old_runs = [without_timings(r) for r in committed["runs"]]
    key = lambda r: (r["vehicle"], r["allocator"], r["scenario"], r["seed"])  # noqa: E731
    assert sorted(map(key, fresh_runs)) == sorted(map(key, old_runs))
    assert set(spreads) == set(map(key, old_runs))
    by_key = {key(r): r for r in old_runs}
    diffs = [d for r in fresh_runs
             for d in run_differences(r, by_key[key(r)], spreads[key(r)],
                                      "/".join(map(str, key(r))))]
    assert diffs == [], diffs[:10]


@pytest.mark.slow
@pytest.mark.parametrize("vehicle", ["pvtol", "quadplane", "quadrotor", "tiltrotor"])
def test_the_plant_presets_reproduce_their_committed_results(vehicle, tmp_path):
    """Each vehicle's preset on the model and five drawn plants (seeds 1–5)."""
    results = f"plants/{vehicle}/results.json"
    committed = json.loads((MEASURED / results).read_text())
    preset = committed["preset"]
    assert preset in (f"{vehicle}-paper", vehicle) and committed["seeds"] >= 6
    assert committed["command"].startswith(f"tiltbench bench --preset {preset} --seeds ")
    _compare(run_bench(out=tmp_path, jobs=2, progress=False, plots=False,
                       preset=preset, seeds=committed["seeds"],
                       size=committed["size"]), results)


@pytest.mark.slow
def test_the_default_benchmark_reproduces_its_committed_results(tmp_path):
    """docs/measurements/bench_all.json (the README's quad-plane table): every run."""
    committed = json.loads((MEASURED / "bench_all.json").read_text())
    _compare(run_bench(out=tmp_path, jobs=2, progress=False, plots=False,
                       preset=committed["preset"], seeds=committed["seeds"],
                       size=committed["size"]), "bench_all.json")


def test_every_committed_run_has_its_rounding_spread():
    doc = json.loads((MEASURED / "rounding_spread.json").read_text())
    assert doc["repeats"] >= 3 and doc["command"].startswith("python benchmarks/rounding_spread")
    for results in doc["results"]:
        spread = spread_of(results)
        for s in spread.values():
            assert s["repeats"] == doc["repeats"] and s["deviation"], s["key"]
            assert all(v >= 0 for v in s["deviation"].values())
    assert set(doc["results"]) >= {"bench_all.json", "plants/pvtol/results.json",
                                   "plants/quadplane/results.json",
                                   "plants/quadrotor/results.json",
                                   "plants/tiltrotor/results.json"}


def test_the_comparison_sees_a_moved_number():
    run = {"vehicle": "v", "seed": 1, "plant": {"mass": 2.0}, "error": None,
           "metrics": {"tracking_mse": {"x": 1.0}, "success": True, "failure": None,
                       "terminated": False, "statuses": {"ok": 9}, "residual_max": 1e-16}}
    calm = {"outcome_stable": True, "deviation": {"tracking_mse.x": 1e-14,
                                                  "statuses.ok": 0.0, "residual_max": 1e-16}}
    chaotic = {"outcome_stable": False, "deviation": {"tracking_mse.x": 0.1,
                                                      "statuses.ok": 1.0, "residual_max": 1e-16}}

    def moved(**metrics: object) -> dict:
        return {**run, "metrics": {**run["metrics"], **metrics}}

    assert run_differences(run, run, calm, "r") == []
    # a damped flight: held at the floors
    assert run_differences(moved(tracking_mse={"x": 1.0 + 1e-7}), run, calm, "r") == []
    assert run_differences(moved(tracking_mse={"x": 1.0 + 1e-5}), run, calm, "r") != []
    assert run_differences(moved(residual_max=3e-16), run, calm, "r") == []  # rounding level
    assert run_differences(moved(statuses={"ok": 8}), run, calm, "r") != []
    assert run_differences(moved(success=False), run, calm, "r") != []
    # a chaotic one: within SPREAD_FACTOR of what rounding moved it, its outcome free
    assert run_differences(moved(tracking_mse={"x": 1.0 + 0.9 * SPREAD_FACTOR * 0.1},
                           statuses={"ok": 7}), run, chaotic, "r") == []
    assert run_differences(moved(tracking_mse={"x": 1.0 + 1.1 * SPREAD_FACTOR * 0.1}), run, chaotic,
                     "r") != []
    assert run_differences(moved(success=False), run, chaotic, "r") == []
    # what no flight changes: the drawn plant, a metric's presence where rounding kept it
    assert run_differences({**run, "plant": {"mass": 2.1}}, run, chaotic, "r") != []
    assert run_differences(moved(energy_j=3.0), run, chaotic, "r") != []
    assert run_differences(moved(energy_j=3.0), run, {**chaotic, "deviation": {
        **chaotic["deviation"], "energy_j": math.inf}}, "r") == []
