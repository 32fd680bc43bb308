"""The Ray backend on a real two-node cluster on the local host (loopback only).

The fixture starts a Ray head and one extra worker node with ``ray start --block`` on
127.0.0.2 (a loopback address: Ray maps 127.0.0.1 itself to the machine's outward address),
each with one CPU and a token of its own, and stops both by their process ids (the process
group of each ``ray start``) afterwards. The commands under test run as subprocesses, as a user
would run them, joining the cluster with ``--backend ray --address``.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
import yaml

pytest.importorskip("ray")
psutil = pytest.importorskip("psutil")  # a dependency of Ray

from tiltbench.eval.bench import run_bench, without_timings  # noqa: E402
from tiltbench.training.dataset import Dataset, generate  # noqa: E402
from tiltbench.training.distill import TEACHER_OPTIONS  # noqa: E402

pytestmark = pytest.mark.slow

HOST = "127.0.0.2"
BIN = Path(sys.executable).parent
BENCH = ["--preset", "pvtol-paper", "--allocators", "mixer", "svd", "--size", "tiny",
         "--no-plots", "--quiet"]


@dataclass
class Cluster:
    address: str
    env: dict[str, str]
    procs: list[subprocess.Popen]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind((HOST, 0))
        return s.getsockname()[1]


def _wait_for(log: Path, text: str, proc: subprocess.Popen, timeout: float = 90) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if log.exists() and text in log.read_text(errors="replace"):
            return
        if proc.poll() is not None:
            raise RuntimeError(f"ray start exited ({proc.returncode}):\n{log.read_text()}")
        time.sleep(0.25)
    raise TimeoutError(f"{text!r} not in {log} after {timeout} s:\n{log.read_text()}")


def _stop(proc: subprocess.Popen) -> None:
    """SIGTERM to the process group of a ``ray start --block``, SIGKILL after 30 s."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(30)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(10)
    except ProcessLookupError:
        pass


def _group_alive(pgid: int) -> list[int]:
    out = []
    for p in psutil.process_iter(["pid"]):
        try:
            if os.getpgid(p.pid) == pgid and p.status() != psutil.STATUS_ZOMBIE:
                out.append(p.pid)
        except (ProcessLookupError, psutil.Error):
            continue
    return out


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    base = tmp_path_factory.mktemp("ray")
    token = base / "token"
    token.write_text(secrets.token_hex(32))
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    env.update(RAY_AUTH_TOKEN_PATH=str(token), RAY_USAGE_STATS_ENABLED="0")
    temp = tempfile.mkdtemp(prefix="tbray", dir="/tmp")  # short: Ray's socket paths
    port = _free_port()
    address = f"{HOST}:{port}"
    common = ["--block", f"--node-ip-address={HOST}", "--num-cpus=1", "--disable-usage-stats"]
    procs = []
    try:
        log_head = base / "head.log"
        head = subprocess.Popen(
            [str(BIN / "ray"), "start", "--head", f"--port={port}", "--include-dashboard=false",
             f"--temp-dir={temp}", *common], env=env, start_new_session=True,
            stdout=log_head.open("w"), stderr=subprocess.STDOUT)
        procs.append(head)
        _wait_for(log_head, "Ray runtime started", head)
        log_worker = base / "worker.log"
        worker = subprocess.Popen(
            [str(BIN / "ray"), "start", f"--address={address}", *common], env=env,
            start_new_session=True, stdout=log_worker.open("w"), stderr=subprocess.STDOUT)
        procs.append(worker)
        _wait_for(log_worker, "Ray runtime started", worker)
        yield Cluster(address, env, procs)
    finally:
        for p in reversed(procs):
            _stop(p)
        time.sleep(1)
        left = {p.pid: _group_alive(p.pid) for p in procs}
        for pids in left.values():
            for pid in pids:
                os.kill(pid, signal.SIGKILL)
        shutil.rmtree(temp, ignore_errors=True)
        assert not any(left.values()), f"Ray processes left running: {left}"


def _cli(cluster: Cluster, *args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / "tiltbench"), *args], env=cluster.env, timeout=timeout,
                          capture_output=True, text=True)


@pytest.fixture(scope="module")
def local_bench(tmp_path_factory):
    return run_bench(out=tmp_path_factory.mktemp("local"), jobs=2, progress=False, plots=False,
                     preset="pvtol-paper", allocators=["mixer", "svd"], size="tiny", seeds=3)


def _runs(path: Path) -> list[dict]:
    return [without_timings(r) for r in json.loads(path.read_text())["runs"]]


def test_bench_on_the_cluster_equals_the_local_backend(cluster, tmp_path, local_bench):
    res = _cli(cluster, "bench", *BENCH, "--seeds", "3", "--backend", "ray",
               "--address", cluster.address, "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["machine"]["executor"] == {"backend": "ray", "cpus": 2,
                                          "address": cluster.address}
    assert _runs(tmp_path / "results.json") == [without_timings(r) for r in local_bench["runs"]]
    assert doc["coupling"] == json.loads(json.dumps(local_bench["coupling"]))


def test_a_worker_killed_mid_run_is_retried(cluster, tmp_path, local_bench):
    proc = subprocess.Popen([str(BIN / "tiltbench"), "bench", *BENCH, "--seeds", "3",
                             "--backend", "ray", "--address", cluster.address,
                             "--out", str(tmp_path)], env=cluster.env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    killed = None
    t0 = time.monotonic()
    while killed is None and proc.poll() is None and time.monotonic() - t0 < 120:
        for p in psutil.process_iter(["name", "cmdline"]):
            title = " ".join(p.info["cmdline"] or []) + " " + (p.info["name"] or "")
            if "ray::bench_task" in title:
                p.kill()
                killed = p.pid
                break
        time.sleep(0.02)
    out, err = proc.communicate(timeout=600)
    assert killed is not None, "no worker was caught running a benchmark task"
    assert proc.returncode == 0, err
    assert _runs(tmp_path / "results.json") == [without_timings(r) for r in local_bench["runs"]]


def test_labelling_on_the_cluster_has_the_local_content_hash(cluster, tmp_path):
    res = _cli(cluster, "distill", "--vehicle", "pvtol", "--samples", "1200", "--rounds", "0",
               "--epochs", "2", "--hidden", "8,8", "--backend", "ray",
               "--address", cluster.address, "--out", str(tmp_path / "ray"), "--quiet")
    assert res.returncode == 0, res.stderr
    on_ray = Dataset.load(tmp_path / "ray" / "work" / "dataset_pvtol.npz")
    local = generate("pvtol", 1200, 0, workdir=tmp_path / "local", jobs=2,
                     teacher_options=TEACHER_OPTIONS)
    assert len(list((tmp_path / "ray" / "work" / "chunks").glob("*.npz"))) == 3
    assert on_ray.meta["content_hash"] == local.meta["content_hash"]


def test_sweep_cells_train_on_the_cluster(cluster, tmp_path):
    grid = {"name": "cluster-smoke",
            "grid": {"env_id": ["tiltbench/PVTOL-v0"], "action_mode": ["actuator"],
                     "algo": ["ppo"], "seed": [0, 1]},
            "config": {"train": {"timesteps": 600, "eval_freq": 300, "eval_episodes": 1,
                                 "checkpoint_freq": 600, "n_envs": 1,
                                 "eval_scenarios": ["random_steps"], "final_episodes": 1},
                       "env_kwargs": {"episode_seconds": 0.5},
                       "algo": {"n_steps": 300, "batch_size": 100, "n_epochs": 1}}}
    path = tmp_path / "grid.yaml"
    path.write_text(yaml.safe_dump(grid))
    res = _cli(cluster, "sweep", str(path), "--backend", "ray", "--address", cluster.address,
               "--out", str(tmp_path / "out"), "--quiet")
    assert res.returncode == 0, res.stdout + res.stderr
    doc = json.loads((tmp_path / "out" / "sweep.json").read_text())
    assert [c["error"] for c in doc["cells"]] == [None, None]
    for c in doc["cells"]:
        folder = tmp_path / "out" / "cells" / c["cell"]
        assert (folder / "model.zip").exists() and (folder / "metrics.json").exists()
    assert (tmp_path / "out" / "learning_curves.png").exists()
