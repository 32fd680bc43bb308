"""Property-based fuzzing of the allocator and environment contracts (issue 15).

The default profile draws a few examples per property; ``-m slow`` runs the large profile
(``TILTBENCH_FUZZ_EXAMPLES`` sets it, default 300). ``benchmarks/fuzz.py`` runs the same
checks by the million and prints the counts by outcome.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tiltbench.control.flight import FAULT_KINDS
from tiltbench.eval import fuzz

PAIRS = fuzz.pairs()
FAST = settings(max_examples=6, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])
LARGE = settings(max_examples=int(os.environ.get("TILTBENCH_FUZZ_EXAMPLES", "300")),
                 deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])


def _allocation_property(pair, seed):
    alloc = fuzz.allocator(*pair)
    kw = fuzz.random_problem(alloc, np.random.default_rng(seed))
    assert fuzz.check_allocation(alloc, kw) == "ok", (pair, seed)


@pytest.mark.parametrize("pair", PAIRS, ids=[f"{v}-{a}" for v, a in PAIRS])
@FAST
@given(seed=st.integers(0, 2**32 - 1))
def test_allocator_contract(pair, seed):
    _allocation_property(pair, seed)


@pytest.mark.slow
@LARGE
@given(index=st.integers(0, len(PAIRS) - 1), seed=st.integers(0, 2**32 - 1))
def test_allocator_contract_large(index, seed):
    _allocation_property(PAIRS[index], seed)


@pytest.mark.parametrize("arg, make", fuzz.MALFORMED,
                         ids=[f"{a}-{i}" for i, (a, _) in enumerate(fuzz.MALFORMED)])
def test_malformed_input_names_the_argument(arg, make):
    for pair in PAIRS:
        alloc = fuzz.allocator(*pair)
        n = alloc.vehicle.n_v if arg == "v" else alloc.vehicle.n_u
        assert fuzz.check_malformed(alloc, arg, make(n)) == "ok", (pair, arg)


CASES = fuzz.env_cases()


def _env_property(case, seed):
    env_id, mode = case
    fault = fuzz.random_fault(env_id, np.random.default_rng(seed))
    outcome, _ = fuzz.check_episode(env_id, mode, fault, seed, max_steps=30)
    assert outcome == "ok", (case, fault, seed)


@pytest.mark.parametrize("case", CASES, ids=[f"{e}-{m}" for e, m in CASES])
@FAST
@given(seed=st.integers(0, 2**31 - 1))
def test_env_contract_under_faults(case, seed):
    _env_property(case, seed)


@pytest.mark.slow
@LARGE
@given(index=st.integers(0, len(CASES) - 1), seed=st.integers(0, 2**31 - 1))
def test_env_contract_under_faults_large(index, seed):
    _env_property(CASES[index], seed)


@pytest.mark.parametrize("kind", FAULT_KINDS)
def test_every_fault_on_every_actuator_stays_in_the_space(kind):
    """Exhaustive over actuators (the fuzz draws them at random)."""
    for env_id, mode in CASES:
        n_u = fuzz._env(env_id, "actuator", None).unwrapped.core.vehicle.n_u
        for j in range(n_u):
            fault = (j, 0.0, kind, 0.3 if kind == "loss" else 0.0)
            outcome, _ = fuzz.check_episode(env_id, mode, fault, seed=j, max_steps=8)
            assert outcome == "ok", (env_id, mode, fault)


def test_checks_can_fail():
    """The judges catch what they exist for."""
    alloc = fuzz.allocator("pvtol", "wls")

    class Liar:
        vehicle = alloc.vehicle
        authority = alloc.authority
        residual_tolerance = alloc.residual_tolerance
        NONLINEAR = False

        def allocate(self, **kw):
            res = alloc.allocate(**kw)
            return dataclasses.replace(res, status="optimal")

    kw = fuzz.random_problem(alloc, np.random.default_rng(0))
    kw["health"] = np.zeros(alloc.vehicle.n_u)
    kw["v"] = kw["v"] + 1.0
    assert fuzz.check_allocation(Liar(), kw) == "dishonest_status"
    assert fuzz.check_malformed(alloc, "v", [0.0, 0.0]) == "bad_error"  # a valid value


@pytest.mark.slow
def test_the_fuzz_benchmark_counts_every_call(tmp_path):
    """``benchmarks/fuzz.py`` end to end (through the executor), small."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "benchmarks" / "fuzz.py"
    out = tmp_path / "fuzz.json"
    res = subprocess.run([sys.executable, str(script), "--calls", "300", "--steps", "300",
                          "--jobs", "2", "--out", str(out)], capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr
    doc = json.loads(out.read_text())
    assert sum(doc["allocate"].values()) == 300
    assert doc["allocate"].get("ok", 0) == 270 and doc["allocate"].get("malformed:ok") == 30
    assert doc["env_steps"] >= 300 and set(doc["episodes"]) == {"ok"}
