"""benchmarks/action_spaces.py --merge: seeds and arms run apart joined into one report."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _module():
    spec = importlib.util.spec_from_file_location("action_spaces_bench",
                                                  ROOT / "benchmarks" / "action_spaces.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _run(seed: int, tracking: float) -> dict:
    return {"seed": seed, "wall_s": 10.0 + seed, "train_s": 9.0 + seed,
            "tracking_mse": tracking, "cross_coupling_mse": tracking / 10,
            "terminated": 0, "curve": [(0, 0.0, 2 * tracking), (100, 5.0, tracking)]}


def _part(arm: str, *runs: dict) -> dict:
    return {arm: {"runs": list(runs),
                  "classical": {"tracking_mse": 1.5, "cross_coupling_mse": 0.25}}}


def test_merge_joins_arms_and_seeds_sorted(tmp_path):
    mod = _module()
    parts = [_part("pseudo:sqp", _run(2, 30.0)), _part("pseudo:sqp", _run(0, 10.0)),
             _part("actuator", _run(0, 5.0), _run(1, 7.0)), _part("pseudo:sqp", _run(1, 20.0))]
    merged = mod.merge_summaries(parts)
    assert list(merged) == ["pseudo:sqp", "actuator"]
    assert [r["seed"] for r in merged["pseudo:sqp"]["runs"]] == [0, 1, 2]
    mod._write(merged, tmp_path, "tiltbench/PVTOL-v0", 100, [0, 1, 2])
    md = (tmp_path / "summary.md").read_text()
    assert "| pseudo:sqp | 20.00 (10.00–30.00) | 2.000 (1.000–3.000) | 10 |" in md
    assert "| actuator | 6.00 (5.00–7.00) | 0.600 (0.500–0.700) | 10 |" in md
    assert "tracking 1.50, cross-coupling 0.250" in md
    assert json.loads((tmp_path / "summary.json").read_text()) == json.loads(
        json.dumps(merged))
    assert (tmp_path / "curves.png").stat().st_size > 0
    merged["actuator"]["classical"] = {"tracking_mse": 3.0, "cross_coupling_mse": 0.5}
    mod._write(merged, tmp_path, "tiltbench/PVTOL-v0", 100, [0, 1, 2])
    md = (tmp_path / "summary.md").read_text()
    assert ("pseudo:sqp tracking 1.50, cross-coupling 0.250; actuator tracking 3.00, "
            "cross-coupling 0.500.") in md


def test_merge_rejects_a_seed_twice_and_nothing():
    mod = _module()
    with pytest.raises(ValueError, match="parts: arm 'actuator' has seed 0 twice"):
        mod.merge_summaries([_part("actuator", _run(0, 1.0)), _part("actuator", _run(0, 2.0))])
    with pytest.raises(ValueError, match="parts: arm 'actuator' has seed 0 twice"):
        mod.merge_summaries([_part("actuator", _run(0, 1.0), _run(0, 2.0))])
    with pytest.raises(ValueError, match="parts"):
        mod.merge_summaries([])
