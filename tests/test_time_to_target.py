"""benchmarks/time_to_target.py: the first evaluation that meets a run's target."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest
import yaml

pytest.importorskip("stable_baselines3")

_SPEC = importlib.util.spec_from_file_location(
    "time_to_target", Path(__file__).parents[1] / "benchmarks" / "time_to_target.py")
ttt = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(ttt)


def _run(tmp_path: Path, rows: list[dict]) -> Path:
    (tmp_path / "run.json").write_text(json.dumps({
        "env_id": "tiltbench/PVTOL-v0", "algo": "ppo", "action_mode": "residual",
        "env_kwargs": {"action_mode": "residual"}, "randomisation": {"randomise_plant": 1.0}}))
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({"train": {"eval_episodes": 2}}))
    (tmp_path / "evaluations.json").write_text(json.dumps(rows))
    return tmp_path


def _row(steps: int, track: float, held: float, seconds: float) -> dict:
    classical = {"tracking_mse": 10.0, "cross_coupling_mse": 1.0, "terminated": 0}
    return {"timesteps": steps, "train_seconds": seconds, "tracking_mse": 1.0,
            "cross_coupling_mse": 0.0, "terminated": 0,
            "plants": {"tracking_mse": track, "cross_coupling_mse": held, "terminated": 0,
                       "classical": classical}}


def test_the_first_row_within_both_bounds_is_the_time(tmp_path):
    # 7.5 tracks well enough but leaves 2.0 deg² held (bound 1.5); 7.9 meets both
    rows = [_row(10, 9.0, 1.0, 5.0), _row(20, 7.5, 2.0, 10.0), _row(30, 7.9, 1.2, 15.0),
            _row(40, 6.0, 0.4, 20.0)]
    r = ttt.analyse(_run(tmp_path, rows))
    assert r["evaluated_on"] == "drawn plants"
    assert r["target"] == {"tracking_ratio": 0.8, "tracking_mse_max": 8.0, "held_mse_max": 1.5}
    assert r["met"]["timesteps"] == 30 and r["met"]["train_seconds"] == 15.0
    assert r["best_ratio_within_held_bound"] == pytest.approx(0.6)


def test_never_met(tmp_path):
    r = ttt.analyse(_run(tmp_path, [_row(10, 9.0, 0.2, 5.0), _row(20, 8.5, 0.2, 9.0)]))
    assert r["met"] is None and r["last_timesteps"] == 20
    assert r["best_ratio_within_held_bound"] == pytest.approx(0.85)
    assert ttt.held_bound(0.1) == 0.5 and ttt.held_bound(2.0) == 3.0


def test_a_from_scratch_agent_is_measured_against_the_loop_at_its_own_rate(tmp_path,
                                                                           monkeypatch):
    """An agent deciding every 10 periods meets the classical loop flown every period (the
    benchmark's), not the loop held for 10; the held loop is kept beside it."""
    flown = []

    def baseline(env_id, env_kwargs, episodes):
        flown.append(env_kwargs["action_repeat"])
        return {"tracking_mse": 20.0 if env_kwargs["action_repeat"] == 1 else 30.0,
                "cross_coupling_mse": 0.1, "terminated": 0}

    monkeypatch.setattr(ttt, "evaluation_baseline", baseline)
    (tmp_path / "run.json").write_text(json.dumps({
        "env_id": "tiltbench/QuadPlane-v0", "algo": "ppo", "action_mode": "actuator",
        "env_kwargs": {"action_mode": "actuator", "action_repeat": 10}}))
    (tmp_path / "config.yaml").write_text(yaml.safe_dump({"train": {"eval_episodes": 2}}))
    rows = [{"timesteps": 10, "train_seconds": 1.0, "tracking_mse": 25.0,
             "cross_coupling_mse": 0.0, "terminated": 0},
            {"timesteps": 20, "train_seconds": 2.0, "tracking_mse": 19.0,
             "cross_coupling_mse": 0.0, "terminated": 0}]
    (tmp_path / "evaluations.json").write_text(json.dumps(rows))
    r = ttt.analyse(tmp_path)
    assert sorted(flown) == [1, 10]
    assert r["classical"]["tracking_mse"] == 20.0
    assert r["classical_at_agent_rate"]["tracking_mse"] == 30.0
    assert r["met"]["timesteps"] == 20  # 25 beats the held loop's 30, not the loop's 20
