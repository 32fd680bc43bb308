"""The ``tiltbench`` console script."""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest

from tiltbench.cli import main


def test_help(capsys):
    assert main([]) == 0
    assert "vehicles" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0


def test_vehicles_lists_actuators_limits_and_pseudo_controls(capsys):
    assert main(["vehicles"]) == 0
    out = capsys.readouterr().out
    for token in ("pvtol", "quadplane", "tiltrotor", "T1", "W4", "g4", "A_d", "950", "q_dot",
                  "M_z", "rate limit 11.34 rad/s"):
        assert token in out


def test_envs_lists_the_registered_environments(capsys):
    assert main(["envs"]) == 0
    out = capsys.readouterr().out
    assert "tiltbench/PVTOL-v0" in out and "action_mode=actuator" in out


def test_envs_columns_are_aligned(capsys):
    assert main(["envs"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len({line.index("observation") for line in lines}) == 1


def test_unknown_vehicle_parameter_names_it():
    from tiltbench.vehicles import make_vehicle

    with pytest.raises(TypeError, match=r"tiltrotor: unknown parameter\(s\) \['preset'\]"):
        make_vehicle("tiltrotor", preset="gen1")


def test_unknown_vehicle_is_an_error(capsys):
    assert main(["vehicles", "blimp"]) == 2
    assert "unknown vehicle" in capsys.readouterr().err


@pytest.mark.skipif(shutil.which("tiltbench") is None, reason="console script not installed")
def test_console_script_runs():
    out = subprocess.run(["tiltbench", "vehicles", "pvtol"], capture_output=True, text=True,
                         check=True).stdout
    assert "pvtol" in out


def test_module_entry_point():
    out = subprocess.run([sys.executable, "-m", "tiltbench.cli", "vehicles", "tiltrotor"],
                         capture_output=True, text=True, check=True).stdout
    assert "T_b" in out


@pytest.mark.slow
def test_distill_labels_trains_runs_a_dagger_round_and_exports(tmp_path, capsys):
    import json

    import numpy as np

    from tiltbench.allocators import make_allocator
    from tiltbench.vehicles import make_vehicle

    out = tmp_path / "models"
    assert main(["distill", "--vehicle", "pvtol", "--samples", "400", "--rounds", "1",
                 "--epochs", "20", "--hidden", "16,16", "--size", "tiny", "--jobs", "1",
                 "--out", str(out), "--quiet"]) == 0
    assert "model written to" in capsys.readouterr().out
    meta = json.loads((out / "neural_pvtol.json").read_text())
    rounds = meta["training"]["rounds"]
    assert [r["round"] for r in rounds] == [0, 1]
    assert rounds[1]["added"] > 0 and rounds[1]["samples"] == rounds[0]["samples"] + \
        rounds[1]["added"]
    assert meta["hidden"] == [16, 16] and meta["dataset"]["n_samples"] == rounds[1]["samples"]
    veh = make_vehicle("pvtol")
    x, u0 = veh.trim()
    res = make_allocator("neural", veh, model=str(out / "neural_pvtol.json")).allocate(
        veh.pseudo_control(x, u0) + 0.01, u0=u0, x=x)
    assert np.all(res.u >= res.lower) and np.all(res.u <= res.upper)
    assert np.linalg.norm(res.residual) < 1e-3  # the projection meets a small demand
