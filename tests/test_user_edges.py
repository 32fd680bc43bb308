"""What a new user trips on: file modes, defaults shown, refused values, shipped names,
progress lines, the extras, and allocator edges an outside fuzzer found."""

from __future__ import annotations

import dataclasses
import os
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import random_actuators, random_states

from tiltbench.allocators import available_allocators, make_allocator
from tiltbench.artefacts import atomic_write, atomic_write_json, atomic_write_with
from tiltbench.cli import build_parser, main
from tiltbench.vehicles import make_vehicle

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_written_files_keep_the_umask_mode(tmp_path, umask_022):
    a = atomic_write(tmp_path / "report.md", "x")
    b = atomic_write_json(tmp_path / "results.json", {"a": 1})
    c = atomic_write_with(tmp_path / "fig.png", lambda p: Path(p).write_bytes(b"png"))
    assert [_mode(p) for p in (a, b, c)] == [0o644] * 3
    os.umask(0o077)
    assert _mode(atomic_write(tmp_path / "private.md", "x")) == 0o600


def test_a_crash_while_saving_a_checkpoint_leaves_no_temporary_file(tmp_path):
    from tiltbench.training.sb3 import save_checkpoint

    class Crashing:
        num_timesteps = 100

        def save(self, name: str) -> None:
            Path(name).write_bytes(b"half a model")
            raise KeyboardInterrupt  # the process is stopped mid-write

    with pytest.raises(KeyboardInterrupt):
        save_checkpoint(tmp_path, Crashing(), None)
    left = sorted(p.name for p in (tmp_path / "checkpoints").iterdir())
    assert left == []  # neither the partial model nor a .tmp file


def _help(*argv: str) -> str:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices[argv[0]]
    return " ".join(sub.format_help().split())


def test_train_help_shows_the_defaults_of_the_config():
    from tiltbench.envs import env_ids
    from tiltbench.training.config import default_config

    text = _help("train")
    for env_id in env_ids():
        for mode in ("pseudo", "actuator"):
            steps = default_config(env_id, "ppo", mode)["train"]["timesteps"]
            assert str(steps) in text
    assert "config: 200000)" not in text  # the old fixed text
    assert "ppo: 64" in text and "sac, td3: 4" in text


@pytest.mark.parametrize("argv", [
    ["train", "--timesteps", "-100"], ["train", "--timesteps", "0"], ["train", "--n-envs", "0"],
    ["bench", "--seeds", "0"], ["bench", "--jobs", "0"], ["distill", "--vehicle", "pvtol",
                                                          "--samples", "-5"],
    ["distill", "--vehicle", "pvtol", "--rounds", "-1"]])
def test_impossible_values_are_refused_before_any_work(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert "need at least" in capsys.readouterr().err


def test_train_refuses_impossible_step_counts_from_python(tmp_path):
    pytest.importorskip("stable_baselines3")
    from tiltbench.training.sb3 import train

    for bad in (-100, 0, 2.5, True):
        with pytest.raises(ValueError, match="timesteps"):
            train("tiltbench/PVTOL-v0", timesteps=bad, out=tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_shipped_agents_by_name_from_any_folder(tmp_path, monkeypatch):
    from tiltbench.eval.bench import PRESETS, plan_policy_runs
    from tiltbench.eval.policies import policy_folder, shipped_policies

    monkeypatch.chdir(tmp_path)
    assert "quadrotor-actuator-ppo" in shipped_policies()
    assert policy_folder("quadrotor-actuator-ppo").is_dir()
    runs = plan_policy_runs(["quadrotor-actuator-ppo"], PRESETS["all"], None, 1, "tiny")
    assert runs and all(spec.vehicle == "quadrotor" for spec, _ in runs)
    assert {spec.allocator for spec, _ in runs} == {"policy:quadrotor-actuator-ppo"}


def test_a_wrong_policy_name_is_reported_before_any_allocator_is_built(monkeypatch):
    from tiltbench.eval import bench

    def no_build(*args, **kwargs):
        raise AssertionError("an allocator was built before the policy was checked")

    monkeypatch.setattr(bench, "build_allocator", no_build)
    with pytest.raises(ValueError, match="neither a `tiltbench train` folder.*pvtol-actuator"):
        bench.run_bench("all", policies=["no-such-agent"], progress=False)


def test_preparing_allocators_shows_a_progress_line(capsys):
    from tiltbench.eval.bench import plan_runs

    plan_runs("pvtol-paper", allocators=["mixer", "svd"], size="tiny", progress=True)
    assert "preparing allocators" in capsys.readouterr().err


def test_envs_prints_as_it_goes(capsys, monkeypatch):
    import gymnasium as gym

    made = []
    real_make = gym.make

    def make(env_id, **kw):
        seen = capsys.readouterr()
        if not made:  # the line on what is happening comes before the first build
            assert "building each environment" in seen.err
        else:  # each row is printed before the next environment is built
            assert made[-1] in seen.out
        made.append(env_id)
        return real_make(env_id, **kw)

    monkeypatch.setattr(gym, "make", make)
    assert main(["envs"]) == 0
    assert len(made) >= 8


def test_distilling_needs_only_the_neural_extra():
    code = ("import sys, tiltbench.training.distill, tiltbench.training.dataset; "
            "sys.exit('stable_baselines3' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code], cwd=ROOT).returncode == 0


def test_svd_answers_extreme_finite_demands_with_a_status():
    veh = make_vehicle("tiltrotor")
    alloc = make_allocator("svd", veh)
    rng = np.random.default_rng(0)
    for _ in range(12):  # these draws raised "Matrix is singular to machine precision"
        v = rng.normal(size=veh.n_v) * 10.0 ** rng.uniform(-3, 12)
        x = rng.normal(size=veh.n_x) * 10.0 ** rng.uniform(-2, 6)
        u0 = veh.lower + (veh.upper - veh.lower) * rng.uniform(0, 1, veh.n_u)
        res = alloc.allocate(v, u0, x)
        assert np.all(np.isfinite(res.u))
        assert np.all(res.u >= veh.lower) and np.all(res.u <= veh.upper)
        assert res.status != "optimal" or res.residual_norm < 1e-6 * (1 + np.linalg.norm(v))


_CASES = [(v, a) for v in ("pvtol", "quadplane", "tiltrotor", "quadrotor")
          for a in available_allocators(v)]


@pytest.mark.parametrize(("veh_name", "name"), _CASES)
def test_reset_answers_as_a_fresh_allocator(veh_name, name):
    veh = make_vehicle(veh_name)
    rng = np.random.default_rng(3)
    x = random_states(veh_name, rng, 8) * 0.3
    u = random_actuators(veh, rng, 8)
    v = np.array([veh.pseudo_control(x[k], u[k]) for k in range(8)])
    health = np.ones(veh.n_u)
    health[0] = 0.5
    used = make_allocator(name, veh)
    for k in range(6):
        used.allocate(v[k] * 1.4, u[(k + 1) % 8], x[k], dt=0.01, health=health)
    used.reset()
    again = used.allocate(v[6], u[7], x[6], dt=0.01)
    fresh = make_allocator(name, veh).allocate(v[6], u[7], x[6], dt=0.01)
    for f in dataclasses.fields(again):
        if f.name == "solve_time":
            continue
        a, b = getattr(again, f.name), getattr(fresh, f.name)
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b, err_msg=f.name)
        else:
            assert a == b, f.name


@pytest.mark.parametrize(("options", "match"), [
    ({"inner": -1.0}, "inner: expected an allocator name"),
    ({"inner": "nope"}, "inner: name: unknown allocator 'nope'"),
    ({"inner_options": -1.0}, "inner_options: expected a mapping"),
    ({"inner_options": [1, 2]}, "inner_options: expected a mapping")])
def test_edms_options_are_named_in_their_errors(options, match):
    with pytest.raises(ValueError, match=match):
        make_allocator("edms", make_vehicle("tiltrotor"), **options)


def _loads_none_of(code: str, heavy: tuple[str, ...], also: str | None = None
                   ) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter; it exits non-zero naming any of the ``heavy``
    modules it loaded (and the list ``also``, when the code defines one and it is not empty).
    """
    extra = f" + {also}" if also else ""
    check = (f"import sys\nheavy = [m for m in {heavy!r} if m in sys.modules]{extra}\n"
             "sys.exit(str(heavy) if heavy else 0)")
    return subprocess.run([sys.executable, "-c", "import sys\n" + code + check], cwd=ROOT,
                          capture_output=True, text=True)


def test_importing_tiltbench_registers_the_envs_without_loading_a_model():
    """``import tiltbench`` registers every id from the catalogue; the models load on use."""
    proc = _loads_none_of(
        "import gymnasium as gym, tiltbench\n"
        "from tiltbench.vehicles.catalogue import BUILT_IN\n"
        "missing = [e.env_id for e in BUILT_IN.values() if e.env_id not in gym.registry]\n",
        ("numba", "scipy", "torch", "casadi", "tiltbench.vehicles.base",
         "tiltbench.vehicles.profile"), also="missing")
    assert proc.returncode == 0, proc.stderr[-2000:]


def test_the_top_level_help_loads_no_model_and_a_command_gets_its_arguments():
    """``tiltbench --help`` lists the commands without building their arguments (``bench``
    and ``train`` load the vehicle profiles for their choices); a command's parser has its
    own."""
    proc = _loads_none_of(
        "from tiltbench.cli import main\n"
        "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n",
        ("numba", "scipy", "tiltbench.vehicles.profile", "tiltbench.eval.bench"))
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "bench" in proc.stdout and "train" in proc.stdout
    only = build_parser("bench")
    choices = next(a for a in only._actions if a.dest == "command").choices
    assert any(a.dest == "preset" for a in choices["bench"]._actions)
    assert not any(a.dest == "algo" for a in choices["train"]._actions)
    assert build_parser("train").parse_args(["train", "--algo", "sac"]).algo == "sac"


def test_the_catalogue_and_the_profiles_agree():
    from tiltbench.envs import env_ids
    from tiltbench.vehicles import get_profile
    from tiltbench.vehicles.catalogue import BUILT_IN

    for name, entry in BUILT_IN.items():
        profile = get_profile(name)
        assert profile.env.env_id == entry.env_id
        assert profile.build.__module__ == entry.module
        assert env_ids()[entry.env_id] == name
