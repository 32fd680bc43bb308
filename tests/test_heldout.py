"""The held-out preset: manoeuvres no named preset or training configuration uses."""

from __future__ import annotations

import numpy as np
import pytest

from tiltbench.eval.bench import PRESETS, plan_runs
from tiltbench.eval.runs import RunSpec, execute_run, heldout_names, scenario
from tiltbench.training.config import packaged_config
from tiltbench.vehicles import available_vehicles, get_profile
from tiltbench.vehicles.scenario import sinusoid


def test_heldout_scenarios_are_used_nowhere_else():
    config_text = str(packaged_config())
    named = {s for name, p in PRESETS.items() if name != "heldout"
             for scens in p.scenarios.values() for s in scens}
    held = PRESETS["heldout"].scenarios
    assert set(held) >= {"pvtol", "quadplane", "quadrotor"}
    for v, scens in held.items():
        prof = get_profile(v)
        assert scens and set(scens) == set(heldout_names(v))
        for s in scens:
            assert s not in named and s not in prof.flight.scenarios
            assert s not in prof.env.scenarios and s not in config_text
            sc = scenario(v, s, "full")
            assert sc.name == s and tuple(sc.channels) == tuple(prof.env.channels)
            assert scenario(v, s, "tiny").duration < sc.duration


def test_heldout_preset_plans_the_classical_loops_on_every_heldout_scenario():
    p, runs = plan_runs("heldout", size="tiny", allocators=["wls"], vehicles=["quadrotor"])
    assert {r.scenario for r in runs} == set(heldout_names("quadrotor"))
    with pytest.raises(ValueError, match="scenario"):
        RunSpec("pvtol", "svd", "no_such", 0, "tiny")


def test_a_heldout_run_flies_and_is_measured():
    r = execute_run(RunSpec("pvtol", "svd", "pitch_sinusoid", 0, "tiny"))
    assert r["error"] is None and r["metrics"]["success"]
    assert set(r["metrics"]["tracking_mse"]) == {"theta"}
    assert set(r["metrics"]["cross_coupling_mse"]) == {"psi"}


def test_sinusoid_reference():
    sc = sinusoid("s", ("a", "b"), "b", 2.0, 0.5, 5.0, start=1.0)
    t = np.array([0.5, 1.5, 2.0, 2.5])
    ref = sc.reference(t)
    np.testing.assert_allclose(ref[:, 0], 0.0)
    np.testing.assert_allclose(ref[:, 1], [0.0, 2.0, 0.0, -2.0], atol=1e-9)
    assert sc.commanded == ("b",) and sc.interpolation == "linear"


def test_every_vehicle_with_a_preset_is_checked():
    assert all(get_profile(v).flight.heldout or v == "tiltrotor" for v in available_vehicles())
