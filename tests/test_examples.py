"""The scripts in examples/ run and print what they promise (short settings)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _run(script: str, *args: str, cwd: Path | None = None) -> str:
    proc = subprocess.run([sys.executable, str(EXAMPLES / script), *args], text=True,
                          capture_output=True, timeout=900, cwd=cwd)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


@pytest.mark.slow
def test_quickstart():
    out = _run("quickstart.py")
    assert "wls: " in out and "sqp: " in out
    assert "residual mode, zero correction (the classical loop): return" in out


@pytest.mark.slow
def test_compare_allocators():
    out = _run("compare_allocators.py", "--seconds", "2.5")
    rows = [line.split() for line in out.splitlines()[1:]]
    assert [r[0] for r in rows] == ["piu", "wls", "sqp"]
    assert all(float(r[2]) < 10.0 for r in rows)  # the 15° roll is tracked (deg RMS)


@pytest.mark.slow
def test_own_allocator():
    out = _run("own_allocator.py")
    assert "one demand: status optimal" in out and "benchmark run: success True" in out


@pytest.mark.slow
def test_custom_pvtol():
    out = _run("custom_pvtol.py", "--rotors", "4")
    assert "4 rotors" in out and "svd on [0.05, 0.02] N m: status optimal" in out
    assert "observation (14,)" in out


@pytest.mark.slow
def test_train_and_evaluate(tmp_path):
    pytest.importorskip("stable_baselines3")
    out = _run("train_and_evaluate.py", "--timesteps", "8192", "--out", str(tmp_path / "run"),
               cwd=tmp_path)
    assert out.startswith("training PPO for 8192 steps")  # a line before the long work
    assert "trained" in out and "loaded policy on pitch_steps" in out
