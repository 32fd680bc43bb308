"""Third-party allocators and vehicles through entry points (tiltbench/plugins.py).

The example package in ``tests/plugin_example`` is installed into a folder of its own (pip
``--target``, no dependencies, no build isolation: offline) and put on the path of a fresh
interpreter, so this test run's tiltbench and other tests never see it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).parent


def _install(src: Path, target: Path) -> None:
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                    "--no-build-isolation", "--no-index", "--target", str(target), str(src)],
                   check=True, capture_output=True, timeout=300)


def _python(code: str, path: Path, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(path)}
    return subprocess.run([sys.executable, "-c", code], env=env, cwd=cwd, text=True,
                          capture_output=True, timeout=600)


@pytest.fixture(scope="module")
def plugin_path(tmp_path_factory) -> Path:
    target = tmp_path_factory.mktemp("plugin_site")
    _install(HERE / "plugin_example", target)
    return target


@pytest.mark.slow
def test_plugin_vehicle_and_allocator_appear_everywhere(plugin_path, tmp_path):
    code = f"""
import json
import gymnasium as gym
import numpy as np
import tiltbench
from tiltbench.allocators import available_allocators, make_allocator
from tiltbench.cli import main
from tiltbench.vehicles import available_vehicles, make_vehicle
out = {{"vehicles": available_vehicles(), "allocators": available_allocators("pvtol")}}
veh = make_vehicle("tripvtol")
out["n_u"] = veh.n_u
res = make_allocator("clipped_piu", veh).allocate(np.array([0.01, 0.0]))
out["status"] = res.status
env = gym.make("tiltbench/TriPVTOL-v0", allocator="clipped_piu")
env.reset(seed=0)
env.step(env.action_space.sample())
out["rc"] = main(["bench", "--vehicles", "tripvtol", "--allocators", "clipped_piu", "wls",
                  "--size", "tiny", "--out", r"{tmp_path / 'bench'}", "--jobs", "1"])
print("RESULT" + json.dumps(out))
"""
    proc = _python(code, plugin_path, tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    line = next(s for s in proc.stdout.splitlines() if s.startswith("RESULT"))
    out = json.loads(line[len("RESULT"):])
    assert "tripvtol" in out["vehicles"] and "clipped_piu" in out["allocators"]
    assert out["n_u"] == 6 and out["status"] in ("optimal", "approximate")
    assert out["rc"] == 0
    doc = json.loads((tmp_path / "bench" / "results.json").read_text())
    flown = {(r["vehicle"], r["allocator"]) for r in doc["runs"]}
    assert flown == {("tripvtol", "clipped_piu"), ("tripvtol", "wls")}
    assert all(r["error"] is None for r in doc["runs"])


def test_without_the_plugin_nothing_extra_appears(tmp_path):
    proc = _python("from tiltbench.vehicles import available_vehicles as a; print(a())",
                   tmp_path, tmp_path)
    assert proc.returncode == 0 and "tripvtol" not in proc.stdout


def test_a_broken_plugin_warns_and_is_skipped(tmp_path):
    pkg = tmp_path / "broken"
    (pkg / "broken_plugin").mkdir(parents=True)
    (pkg / "broken_plugin" / "__init__.py").write_text("raise RuntimeError('boom')\n")
    (pkg / "pyproject.toml").write_text(
        '[build-system]\nrequires = ["setuptools>=68"]\nbuild-backend = '
        '"setuptools.build_meta"\n[project]\nname = "broken-plugin"\nversion = "0.1"\n'
        '[project.entry-points."tiltbench.allocators"]\nbad = "broken_plugin:Nope"\n'
        '[tool.setuptools]\npackages = ["broken_plugin"]\n')
    target = tmp_path / "site"
    _install(pkg, target)
    proc = _python("import tiltbench.allocators as a; print(len(a.available_allocators()))",
                   target, tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "plugin 'bad = broken_plugin:Nope'" in proc.stderr and "boom" in proc.stderr
