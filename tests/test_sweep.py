"""``tiltbench sweep``: grid planning, cells trained locally, failures reported, resumption."""

from __future__ import annotations

import json

import pytest
import yaml

pytest.importorskip("stable_baselines3")

from tiltbench.cli import main  # noqa: E402
from tiltbench.training.sweep import load_sweep, plan_cells, run_sweep  # noqa: E402

QUICK = {"train": {"timesteps": 600, "eval_freq": 300, "eval_episodes": 1,
                   "checkpoint_freq": 600, "n_envs": 1, "eval_scenarios": ["random_steps"],
                   "final_episodes": 1},
         "env_kwargs": {"episode_seconds": 0.5},
         "algo": {"n_steps": 300, "batch_size": 100, "n_epochs": 1}}


def _write(tmp_path, grid, config=QUICK, name="t"):
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump({"name": name, "grid": grid, "config": config}))
    return path


def test_the_grid_is_a_product_and_actuator_cells_drop_the_allocator(tmp_path):
    path = _write(tmp_path, {"env_id": ["tiltbench/PVTOL-v0"],
                             "action_mode": ["pseudo", "actuator"], "allocator": ["svd", "wls"],
                             "seed": [0, 1],
                             "hyperparameters": {"algo.learning_rate": [1e-3, 3e-4],
                                                 "algo.gamma": [0.98]}})
    cells = plan_cells(load_sweep(path))
    # pseudo: 2 allocators × 2 rates × 2 seeds; actuator: 2 rates × 2 seeds
    assert len(cells) == 8 + 4
    assert len({c.name for c in cells}) == len(cells)
    act = [c for c in cells if c.action_mode == "actuator"]
    assert all(c.allocator is None for c in act)
    c = cells[0]
    assert c.config["algo"] == {**QUICK["algo"], "learning_rate": 1e-3, "gamma": 0.98}
    assert c.config["train"] == QUICK["train"]


@pytest.mark.parametrize("grid, config, match", [
    ({"env_id": ["tiltbench/Nope-v0"]}, {}, "grid.env_id"),
    ({"env_id": ["tiltbench/PVTOL-v0"], "algo": ["a2c"]}, {}, "grid.algo"),
    ({"env_id": ["tiltbench/PVTOL-v0"], "action_mode": ["raw"]}, {}, "grid.action_mode"),
    ({"env_id": ["tiltbench/PVTOL-v0"], "seed": [-1]}, {}, "grid.seed"),
    ({"env_id": ["tiltbench/PVTOL-v0"], "seeds": [0]}, {}, "grid: unknown"),
    ({"env_id": ["tiltbench/PVTOL-v0"], "hyperparameters": {"learning_rate": [1]}}, {},
     "algo.learning_rate"),
    ({"env_id": ["tiltbench/PVTOL-v0"], "hyperparameters": {"algo.lr": [1]}}, {}, "algo.lr|lr"),
    ({"env_id": ["tiltbench/PVTOL-v0"]}, {"train": {"steps": 5}}, "steps"),
    ({"env_id": ["tiltbench/PVTOL-v0"], "seed": []}, {}, "grid.seed"),
])
def test_a_bad_grid_is_refused_before_anything_trains(tmp_path, grid, config, match):
    path = _write(tmp_path, grid, config)
    with pytest.raises(ValueError, match=match):
        plan_cells(load_sweep(path))
    assert not (tmp_path / "out").exists()


def test_a_local_sweep_trains_each_cell_reports_failures_and_resumes(tmp_path):
    path = _write(tmp_path, {"env_id": ["tiltbench/PVTOL-v0"], "action_mode": ["actuator"],
                             "seed": [0],
                             "hyperparameters": {"algo.learning_rate": [3e-4, "fast"]}})
    out = tmp_path / "out"
    doc = run_sweep(path, out, jobs=2, progress=False)
    by_rate = {c["hyperparameters"]["algo.learning_rate"]: c for c in doc["cells"]}
    good, bad = by_rate[3e-4], by_rate["fast"]
    assert good["error"] is None and good["timesteps"] >= 600
    assert bad["error"] and (out / "cells" / bad["cell"] / "error.json").exists()
    folder = out / "cells" / good["cell"]
    for f in ("model.zip", "vecnormalize.pkl", "config.yaml", "run.json", "metrics.json",
              "evaluations.json", "learning_curve.png", "cell.json"):
        assert (folder / f).exists(), f
    assert json.loads((folder / "metrics.json").read_text())["timesteps"] == good["timesteps"]
    report = (out / "report.md").read_text()
    assert good["cell"] in report and bad["error"].split(":")[0] in report
    assert (out / "learning_curves.png").exists()
    assert [s["finished"] for s in doc["settings"]] == [1, 0]
    # again: the finished cell is kept, the failed one is tried again
    stamp = (folder / "model.zip").stat().st_mtime_ns
    again = run_sweep(path, out, jobs=1, progress=False)
    assert again["trained"] == 1
    assert (folder / "model.zip").stat().st_mtime_ns == stamp


def test_the_cli_runs_a_sweep_and_fails_when_a_cell_fails(tmp_path, capsys):
    path = _write(tmp_path, {"env_id": "tiltbench/PVTOL-v0", "action_mode": "actuator",
                             "hyperparameters": {"algo.learning_rate": "fast"}})
    assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 1
    assert "1 failed" in capsys.readouterr().out
