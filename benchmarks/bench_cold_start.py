"""What a new process waits for: import, first allocator call, first environment step.

    python benchmarks/bench_cold_start.py [--cold] [--vehicles pvtol ...] [--out FILE.json]

Every measurement runs in a fresh Python process. ``import tiltbench`` is timed alone; then,
per vehicle, one process constructs every allocator of the vehicle in turn and calls
``allocate()`` once, timing each (construction + first call); then, per environment id, one
process times ``gym.make`` + ``reset`` + the first ``step`` in pseudo and in actuator mode.
By default the caches are the user's (``$TILTBENCH_CACHE``, numba's cache beside it) as
earlier runs left them: a warm start. ``--cold`` points both at a new empty folder first: the
first run after an install. Prints a Markdown table; ``--out`` writes the numbers as JSON with
the command, machine and date.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

IMPORT = "import time; t = time.perf_counter(); import tiltbench; print(time.perf_counter() - t)"

ALLOCATORS = """
import json, sys, time
import numpy as np
from tiltbench.allocators import available_allocators, make_allocator
from tiltbench.vehicles import make_vehicle
veh = make_vehicle(sys.argv[1])
x0, u0 = veh.trim()
v = np.asarray(veh.pseudo_control(x0, u0))
out = {}
for name in available_allocators(sys.argv[1]):
    t = time.perf_counter()
    make_allocator(name, veh).allocate(v, u0=u0, x=x0)
    out[name] = time.perf_counter() - t
print(json.dumps(out))
"""

ENV = """
import json, sys, time
import gymnasium as gym
import numpy as np
import tiltbench
out = {}
for mode in ("pseudo", "actuator"):
    t = time.perf_counter()
    env = gym.make(sys.argv[1], action_mode=mode)
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape, np.float32))
    out[mode] = time.perf_counter() - t
print(json.dumps(out))
"""


def _run(code: str, *args: str, env: dict[str, str]) -> str:
    proc = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          env=env, timeout=1800)
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-2000:])
    return proc.stdout.strip().splitlines()[-1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cold", action="store_true", help="empty caches first")
    ap.add_argument("--vehicles", nargs="+",
                    default=["pvtol", "quadplane", "tiltrotor", "quadrotor"])
    ap.add_argument("--out", help="write the results as JSON")
    a = ap.parse_args()
    env = dict(os.environ)
    if a.cold:
        folder = tempfile.mkdtemp(prefix="tiltbench-cold-")
        env["TILTBENCH_CACHE"] = folder
        env["NUMBA_CACHE_DIR"] = str(Path(folder) / "numba")
    t0 = time.perf_counter()
    doc: dict = {"command": "python benchmarks/bench_cold_start.py " + " ".join(sys.argv[1:]),
                 "date": time.strftime("%Y-%m-%d"), "cold": a.cold,
                 "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                             "python": platform.python_version()}}
    doc["import_s"] = float(_run(IMPORT, env=env))
    print(f"import tiltbench: {doc['import_s']:.2f} s", flush=True)
    from tiltbench.vehicles import get_profile

    doc["allocators_s"], doc["envs_s"] = {}, {}
    for v in a.vehicles:
        doc["allocators_s"][v] = json.loads(_run(ALLOCATORS, v, env=env))
        print(f"{v} allocators: {doc['allocators_s'][v]}", flush=True)
    for v in a.vehicles:
        env_id = get_profile(v).env.env_id
        doc["envs_s"][env_id] = json.loads(_run(ENV, env_id, env=env))
        print(f"{env_id}: {doc['envs_s'][env_id]}", flush=True)
    doc["wall_s"] = time.perf_counter() - t0
    print("\n| vehicle | allocator | construction + first allocate() [s] |\n|---|---|---:|")
    for v, rows in doc["allocators_s"].items():
        for name, s in rows.items():
            print(f"| {v} | `{name}` | {s:.2f} |")
    print("\n| environment | gym.make + reset + first step, pseudo / actuator [s] |\n|---|---:|")
    for env_id, r in doc["envs_s"].items():
        print(f"| {env_id} | {r['pseudo']:.2f} / {r['actuator']:.2f} |")
    if a.out:
        Path(a.out).write_text(json.dumps(doc, indent=1))


if __name__ == "__main__":
    main()
