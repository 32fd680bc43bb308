"""The batch stepper's threads (tiltbench/vehicles/compiled.py): same numbers, fork-safe."""

from __future__ import annotations

import multiprocessing as mp
import os
import subprocess
import sys

import numpy as np
import pytest

from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.compiled import PARALLEL_FROM, FastStepper

SCRIPT = """
import sys
import numpy as np
from tiltbench.vehicles import make_vehicle
from tiltbench.vehicles.compiled import FastStepper
v = make_vehicle("quadplane")
st = FastStepper(v)
assert st.compiled
x0, u0 = v.trim()
rng = np.random.default_rng(0)
x = np.tile(x0, (1500, 1)) + rng.normal(0, 0.01, (1500, v.n_x))
u = np.tile(u0, (1500, 1)) + rng.normal(0, 1.0, (1500, v.n_u))
for _ in range(5):
    x = st.step(x, u, None, None, None, 0.002)
np.save(sys.argv[1], x)
"""


def _run(tmp_path, threads: str | None) -> np.ndarray:
    env = {k: v for k, v in os.environ.items() if k != "TILTBENCH_THREADS"}
    if threads is not None:
        env["TILTBENCH_THREADS"] = threads
    out = tmp_path / f"x_{threads}.npy"
    subprocess.run([sys.executable, "-c", SCRIPT, str(out)], check=True, env=env, timeout=300)
    return np.load(out)


def test_a_large_batch_gives_the_same_states_on_one_thread_and_on_all(tmp_path):
    one, many, two = _run(tmp_path, "1"), _run(tmp_path, None), _run(tmp_path, "2")
    assert np.array_equal(one, many) and np.array_equal(one, two)
    # and the rows equal a small batch stepped row by row (the serial path)
    v = make_vehicle("quadplane")
    st = FastStepper(v)
    x0, u0 = v.trim()
    rng = np.random.default_rng(0)
    x = np.tile(x0, (1500, 1)) + rng.normal(0, 0.01, (1500, v.n_x))
    u = np.tile(u0, (1500, 1)) + rng.normal(0, 1.0, (1500, v.n_u))
    rows = x[:7].copy()
    for _ in range(5):
        rows = st.step(rows, u[:7], None, None, None, 0.002)
    assert 7 < PARALLEL_FROM and np.array_equal(rows, one[:7])


def _big_batch(_: int) -> float:
    v = make_vehicle("pvtol")
    st = FastStepper(v)
    x0, u0 = v.trim()
    x = st.step(np.tile(x0, (4 * PARALLEL_FROM, 1)), np.tile(u0, (4 * PARALLEL_FROM, 1)),
                None, None, None, 0.005)
    return float(x.sum())


@pytest.mark.skipif(sys.platform == "win32", reason="fork")
def test_processes_forked_after_a_threaded_step_do_not_hang():
    parent = _big_batch(0)  # the parent has run threads before forking
    with mp.get_context("fork").Pool(2) as pool:
        got = pool.map_async(_big_batch, [0, 1]).get(timeout=120)
    assert got == [parent, parent]
