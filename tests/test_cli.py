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
