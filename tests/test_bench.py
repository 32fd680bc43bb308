"""The benchmark runner: presets end to end, results.json schema, report and plots."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tiltbench.cli import main
from tiltbench.eval import bench, runs
from tiltbench.eval.bench import PRESETS, plan_runs, run_bench
from tiltbench.vehicles import available_vehicles, get_profile, make_vehicle

RUN_METRICS = {"cross_coupling_mse", "tracking_mse", "residual_rms", "saturation_fraction",
               "tilt_variation", "energy_j", "solve_time_us_median", "solve_time_us_p99",
               "success"}


def _check_schema(doc: dict) -> None:
    assert {"preset", "version", "runs"} <= set(doc)
    for r in doc["runs"]:
        assert {"vehicle", "allocator", "scenario", "seed", "metrics"} <= set(r)
        if r["error"] is None:
            assert RUN_METRICS <= set(r["metrics"])


def _by(doc: dict, **keys) -> dict:
    (hit,) = [r for r in doc["runs"] if all(r[k] == v for k, v in keys.items())]
    return hit["metrics"]


@pytest.fixture(scope="module")
def pvtol_doc(tmp_path_factory):
    out = tmp_path_factory.mktemp("pvtol")
    doc = run_bench("pvtol-paper", size="tiny", out=out, jobs=2, progress=False)
    return doc, out


def test_pvtol_paper_preset(pvtol_doc):
    doc, out = pvtol_doc
    _check_schema(doc)
    assert len(doc["runs"]) == len(plan_runs("pvtol-paper", size="tiny")[1])
    assert {"mixer", "svd"} <= {r["allocator"] for r in doc["runs"]}
    on_disk = json.loads((out / "results.json").read_text())
    assert on_disk["runs"][0]["metrics"]["tracking_mse"] == pytest.approx(
        doc["runs"][0]["metrics"]["tracking_mse"])
    for scen, axis in (("pitch_steps", "psi"), ("yaw_steps", "theta")):
        mixer = _by(doc, allocator="mixer", scenario=scen)["cross_coupling_mse"][axis]
        svd = _by(doc, allocator="svd", scenario=scen)["cross_coupling_mse"][axis]
        assert svd < mixer  # seed 000 Table 5
    report = (out / "report.md").read_text()
    assert "Table 5" in report and "![pvtol_pitch_steps](pvtol_pitch_steps.png)" in report
    for name in ("pvtol_pitch_steps", "pvtol_yaw_steps", "coupling_pvtol"):
        assert (out / f"{name}.png").stat().st_size > 1000
    coupling = np.array(doc["coupling"]["pvtol"]["svd"]["mean"])
    np.testing.assert_allclose(coupling, np.eye(2), atol=1e-3)  # svd decouples open loop


def test_tiny_runs_are_judged_by_bounds_that_fit_them(pvtol_doc):
    """Tiny holds are 3 s instead of 20: the bounds grow by √(20/3), the full ones do not."""
    fp = get_profile("pvtol").flight
    assert fp.bounds("full") == dict(fp.success_bounds)
    assert fp.bounds("tiny")["psi"] == pytest.approx(12.0 * np.sqrt(20.0 / 3.0))
    assert get_profile("quadplane").flight.bounds("tiny") == dict(
        get_profile("quadplane").flight.success_bounds)  # a truncation, not a compression
    doc, _ = pvtol_doc
    assert all(r["metrics"]["success"] for r in doc["runs"]), [
        (r["allocator"], r["scenario"], r["metrics"].get("failure")) for r in doc["runs"]]


@pytest.mark.slow
def test_tiltrotor_paper_preset(tmp_path):
    doc = run_bench("tiltrotor-paper", size="tiny", out=tmp_path, progress=False, plots=False)
    _check_schema(doc)
    gi = _by(doc, allocator="gi")
    ns = _by(doc, allocator="nullspace")
    assert not gi["terminated"] and not ns["terminated"]
    assert ns["allocation_energy_by_phase_j"]["transition_2"] < \
        gi["allocation_energy_by_phase_j"]["transition_2"]
    assert "against the seed's 63.5 %" in (tmp_path / "report.md").read_text()


def test_quadplane_paper_preset(tmp_path):
    doc = run_bench("quadplane-paper", size="tiny", out=tmp_path, progress=False,
                    plots=False, jobs=2)
    _check_schema(doc)
    assert {r["allocator"] for r in doc["runs"]} >= set(get_profile("quadplane").flight.preset[2])
    assert {r["scenario"] for r in doc["runs"]} == {"manoeuvre", "landing"}
    wls, sqp = (_by(doc, allocator=a, scenario="manoeuvre") for a in ("wls", "sqp"))
    assert wls["tilt_variation"] > 20 * sqp["tilt_variation"]  # seed 001 §4.5's oscillation
    report = (tmp_path / "report.md").read_text()
    assert "Table 4" in report and "| sqp | landing |" in report


@pytest.mark.slow
def test_monte_carlo_preset(tmp_path):
    doc = run_bench("monte-carlo", size="tiny", out=tmp_path, progress=False)
    assert doc["runs"] == []
    lm = doc["local_minima"]
    assert lm["n_tests"] == bench.LOCAL_MINIMA_SIZE["tiny"][0]
    ratio = np.array(lm["cost_ratio"])
    assert len(ratio) == lm["n_tests"]
    assert lm["fraction_within_10pct"] == pytest.approx(np.mean(ratio <= 1.1 + 1e-12))
    assert lm["worst_ratio"] == pytest.approx(ratio.max())
    # random starts land elsewhere than the u0 start: the study compares distinct solutions
    assert lm["displacement_arbitrary"] != lm["displacement_u0"]
    assert (tmp_path / "local_minima.png").exists()
    # seed 001 §5.1's residual statistics: each start's excess over the draw's smallest
    res = np.array(lm["residual_u0_values"])
    assert len(res) == lm["n_tests"] and np.all(res >= 0)
    assert lm["residual_u0"]["max"] == pytest.approx(res.max())
    assert lm["n_u0_lowest_residual"] == int(np.sum(res <= bench.RESIDUAL_TIE))
    # the worst start is, per draw, at least as far from the minimum as u0 or the first start
    assert lm["residual_worst"]["max"] >= max(lm["residual_u0"]["max"],
                                              lm["residual_arbitrary"]["max"]) - 1e-12
    assert "Fig. 15" in (tmp_path / "report.md").read_text()


def test_failed_run_is_reported_not_dropped(tmp_path, monkeypatch):
    real = runs.fly

    def flaky(spec, allocator=None, **options):
        if spec.allocator == "mixer":
            raise RuntimeError("solver exploded")
        return real(spec, allocator, **options)

    monkeypatch.setattr(runs, "fly", flaky)
    doc = run_bench("pvtol-paper", scenarios=["pitch_steps"], size="tiny", out=tmp_path,
                    progress=False, plots=False)
    assert len(doc["runs"]) == len(plan_runs("pvtol-paper", scenarios=["pitch_steps"])[1])
    failed = _by(doc, allocator="mixer")
    assert failed["success"] is False
    assert "solver exploded" in [r for r in doc["runs"] if r["allocator"] == "mixer"][0]["error"]
    assert "1 run(s) failed" in (tmp_path / "report.md").read_text()


def test_envelope_exit_is_a_failure():
    spec = runs.RunSpec("pvtol", "mixer", "pitch_steps", size="tiny")
    log = runs.fly(spec)
    log.terminated = True
    assert runs.log_metrics(spec, log, make_vehicle("pvtol"))["success"] is False


def test_plan_validates_its_arguments():
    p, planned = plan_runs("all", size="tiny", seeds=2)
    assert {r.seed for r in planned} == {0, 1}
    with_preset = {v for v in available_vehicles() if get_profile(v).flight.preset}
    assert {r.vehicle for r in planned} == with_preset == {"pvtol", "quadplane", "tiltrotor",
                                                           "quadrotor"}
    _, only = plan_runs("all", vehicles=["pvtol"], allocators=["wls"])
    assert {(r.vehicle, r.allocator) for r in only} == {("pvtol", "wls")}
    for kwargs, name in (({"preset": "nope"}, "preset"), ({"seeds": 0}, "seeds"),
                         ({"vehicles": ["blimp"]}, "vehicles"),
                         ({"allocators": ["nullspace"], "vehicles": ["pvtol"]}, "allocators"),
                         ({"scenarios": ["loop"]}, "scenarios"), ({"size": "huge"}, "size")):
        with pytest.raises(ValueError, match=name):
            plan_runs(**kwargs)
    assert set(PRESETS) == {"pvtol-paper", "quadplane-paper", "tiltrotor-paper", "quadrotor",
                            "monte-carlo", "monte-carlo-seed", "failures", "all", "heldout"}


def test_seeds_randomise_the_actuators():
    a = runs.execute_run(runs.RunSpec("pvtol", "svd", "pitch_steps", seed=0, size="tiny"))
    b = runs.execute_run(runs.RunSpec("pvtol", "svd", "pitch_steps", seed=1, size="tiny"))
    c = runs.execute_run(runs.RunSpec("pvtol", "svd", "pitch_steps", seed=1, size="tiny"))
    assert a["metrics"]["tracking_mse"] != b["metrics"]["tracking_mse"]
    assert b["metrics"]["tracking_mse"] == c["metrics"]["tracking_mse"]  # reproducible


def test_cli_bench(tmp_path, capsys):
    rc = main(["bench", "--preset", "pvtol-paper", "--size", "tiny", "--out", str(tmp_path),
               "--jobs", "1", "--quiet", "--no-plots", "--scenarios", "yaw_steps"])
    assert rc == 0
    n = len(plan_runs("pvtol-paper", scenarios=["yaw_steps"])[1])
    assert f"{n} runs" in capsys.readouterr().out
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["command"].startswith("tiltbench bench --preset pvtol-paper")
    assert main(["bench", "--preset", "pvtol-paper", "--allocators", "nullspace", "--out",
                 str(tmp_path), "--quiet"]) == 2


@pytest.mark.slow
def test_full_paper_presets(tmp_path):
    """The pvtol- and tiltrotor-paper presets at full size keep the seeds' orderings."""
    doc = run_bench("pvtol-paper", out=tmp_path / "p", progress=False, jobs=2)
    for scen, axis in (("pitch_steps", "psi"), ("yaw_steps", "theta")):
        assert _by(doc, allocator="svd", scenario=scen)["cross_coupling_mse"][axis] < \
            _by(doc, allocator="mixer", scenario=scen)["cross_coupling_mse"][axis]
    doc = run_bench("tiltrotor-paper", out=tmp_path / "t", progress=False, jobs=2)
    gi, ns = _by(doc, allocator="gi"), _by(doc, allocator="nullspace")
    assert gi["success"] and ns["success"]
    assert ns["allocation_energy_by_phase_j"]["transition_2"] < \
        gi["allocation_energy_by_phase_j"]["transition_2"]


def _within(doc: dict, scenario: str, factor: float = 1.2) -> None:
    """``neural``'s tracking MSE is within ``factor`` of its teacher's on every channel."""
    nn = _by(doc, allocator="neural", scenario=scenario)
    sqp = _by(doc, allocator="sqp", scenario=scenario)
    assert nn["success"] and sqp["success"]
    for ch, ref in sqp["tracking_mse"].items():
        assert nn["tracking_mse"][ch] <= factor * ref + 1e-9, (scenario, ch)


@pytest.mark.slow
def test_neural_tracks_within_1_2x_of_sqp_on_every_preset(tmp_path):
    """Issue target: with the demand projection the distilled allocator flies each paper
    scenario with tracking within 1.2× of the SQP teacher on every channel."""
    for preset, scenarios in (("pvtol-paper", ("pitch_steps", "yaw_steps")),
                              ("quadplane-paper", ("manoeuvre",)),
                              ("tiltrotor-paper", ("transition",))):
        doc = run_bench(preset, allocators=["sqp", "neural"], out=tmp_path / preset,
                        progress=False, plots=False, jobs=2)
        for scen in scenarios:
            _within(doc, scen)


def test_policy_runs_fly_the_scenarios_their_observation_holds(tmp_path):
    """A tiltrotor agent trained on random steps never flies the transition (whose altitude
    and airspeed references it does not observe); one trained on the transition does."""
    import json as _json

    from tiltbench.eval.bench import PRESETS, plan_policy_runs

    plain, trans = tmp_path / "plain", tmp_path / "trans"
    for folder, kw in ((plain, {"action_mode": "pseudo"}),
                       (trans, {"action_mode": "pseudo", "scenario": "transition"})):
        folder.mkdir()
        (folder / "run.json").write_text(_json.dumps(
            {"env_id": "tiltbench/Tiltrotor-v0", "algo": "ppo", "env_kwargs": kw}))
    preset = PRESETS["tiltrotor-paper"]
    assert plan_policy_runs([str(plain)], preset, None, 1, "tiny") == []
    runs = plan_policy_runs([str(trans)], preset, None, 2, "tiny")
    assert [(r.scenario, r.seed) for r, _ in runs] == [("transition", 0), ("transition", 1)]
