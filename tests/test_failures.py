"""The single-actuator failure matrix (issue 15) and the jammed-at-a-limit faults."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import tiltbench  # noqa: F401
from tiltbench.control.flight import Fault, Flight
from tiltbench.eval.failures import CASES, hover_feasible, pinned_value
from tiltbench.vehicles import make_vehicle


@pytest.mark.parametrize("kind, bound", [("stuck_lower", "lower"), ("stuck_upper", "upper")])
def test_jammed_actuator_sits_at_its_limit(kind, bound):
    veh = make_vehicle("quadplane")
    x0, u0 = veh.trim()
    flight = Flight(veh, 1, fault={"actuator": 5, "time": 0.01, "kind": kind})
    flight.reset_instance(0, x0, u0)
    for _ in range(20):
        flight.advance(u0[None, :])
    assert flight.u[0, 5] == getattr(veh, bound)[5]
    np.testing.assert_array_equal(flight.health(0), Fault(5, 0.01, kind).health(veh.n_u))


def test_jammed_fault_keeps_the_observation_in_the_space():
    env = gym.make("tiltbench/QuadPlane-v0", action_mode="actuator",
                   fault={"actuator": 0, "time": 0.0, "kind": "stuck_upper"})
    obs, _ = env.reset(seed=0)
    for _ in range(20):
        obs, *_ = env.step(np.zeros(12, dtype=np.float32))
        assert env.observation_space.contains(obs)


def test_feasibility_check_tells_jams_from_losses():
    """A PVTOL rotor jammed at a limit leaves one torque sign unreachable; 50 % does not."""
    veh = make_vehicle("pvtol")
    assert pinned_value(veh, "loss50", 0) is None
    assert pinned_value(veh, "failed", 0) == 0.0  # a stopped motor
    assert hover_feasible("pvtol", "loss50", 0, starts=2)["feasible"]
    jam = hover_feasible("pvtol", "stuck_upper", 0, starts=2)
    assert not jam["feasible"] and jam["unmet"] in ("+M", "-M")
    assert hover_feasible("quadplane", "failed", 4, starts=2)["feasible"]  # one elevation


@pytest.mark.slow
def test_failure_preset_writes_the_matrix(tmp_path, capsys):
    import json

    from tiltbench.cli import main

    assert main(["bench", "--preset", "failures", "--vehicles", "pvtol", "--allocators", "wls",
                 "sqp", "--size", "tiny", "--out", str(tmp_path), "--quiet",
                 "--no-plots"]) == 0
    doc = json.loads((tmp_path / "results.json").read_text())
    fm = doc["failures"]["pvtol"]
    assert fm["allocators"] == ["wls", "sqp"]
    base, *rows = fm["rows"]
    assert base["case"] == "none" and base["feasible"]
    assert all(base["runs"][a]["flies"] for a in ("wls", "sqp"))  # the hover without a fault
    assert len(rows) == 4 * len(CASES)
    assert fm["manoeuvre"] == "pitch_steps"
    assert all(base["manoeuvre_runs"][a]["flies"] for a in ("wls", "sqp"))
    for r in rows:
        for a in ("wls", "sqp"):
            for key in ("runs", "manoeuvre_runs"):
                run = r[key][a]
                assert run["error"] is None and isinstance(run["flies"], bool)
                if not r["feasible"]:
                    assert not run["flies"]  # nothing flies what the check says is lost
            if r["case"] == "loss50":
                assert r["runs"][a]["flies"]  # half a rotor's effectiveness is flown through
    summ = fm["summary_manoeuvre"]["wls"]
    assert summ["feasible_kept"] == sum(r["feasible"] and r["manoeuvre_runs"]["wls"]["flies"]
                                        for r in rows)
    report = (tmp_path / "report.md").read_text()
    assert "## Single-actuator failures" in report and "stuck_upper" in report
    assert "### pvtol (pitch_steps" in report
    assert "## Every run" not in report  # the preset flies no benchmark runs
    printed = capsys.readouterr().out  # the matrix's own summary, not "0 runs"
    assert "0 runs" not in printed and "failure matrix in" in printed
    hover = fm["summary"]["sqp"]
    assert "pvtol      hover        feasible faults kept: wls " in printed
    assert f"sqp {hover['feasible_kept']}/{hover['feasible']}" in printed


def test_failure_matrix_flies_each_vehicles_main_scenario():
    """The quad-plane's manoeuvre, not the landing that sorts before it."""
    from dataclasses import replace

    from tiltbench.eval.failures import hover
    from tiltbench.eval.runs import main_scenario, scenario, scenario_names
    from tiltbench.vehicles.profile import get_profile

    assert scenario_names("quadplane")[0] == "landing"
    assert main_scenario("quadplane") == "manoeuvre"
    assert main_scenario("pvtol") == scenario_names("pvtol")[0]
    start = scenario("quadplane", "manoeuvre", "tiny").values
    held = hover("quadplane", "tiny")
    assert [v[0] for v in held.values] == [v[0] for v in start]
    with pytest.raises(ValueError, match="main_scenario"):
        replace(get_profile("quadplane").flight, main_scenario="takeoff")
