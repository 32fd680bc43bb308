"""CAPS smoothness regularisation (training/caps.py): the terms, their gradient, the option."""

from __future__ import annotations

import json

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from tiltbench.training.caps import CAPSOptimizer, caps_options  # noqa: E402


def test_options_are_validated():
    assert caps_options(None) is None and caps_options({"temporal": 0.0}) is None
    opts = caps_options({"temporal": 1.0})
    assert opts["spatial"] == 0.0 and opts["sigma"] > 0
    for bad in ({"temporal": -1.0}, {"bogus": 1.0}, {"spatial": float("nan")},
                {"temporal": 1.0, "batch": 0}):
        with pytest.raises(ValueError, match="caps"):
            caps_options(bad)


def test_the_caps_step_makes_a_policy_smoother():
    """Steps of the CAPS terms alone shrink the action difference between neighbour states."""
    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Linear(3, 16), torch.nn.Tanh(), torch.nn.Linear(16, 2))
    s = torch.randn(256, 3)
    s_next = s + 0.3 * torch.randn(256, 3)
    opt = CAPSOptimizer(torch.optim.Adam(net.parameters(), lr=1e-2), net,
                        lambda: (s, s_next), caps_options({"temporal": 1.0, "spatial": 1.0}))
    with torch.no_grad():
        before = float(((net(s) - net(s_next)) ** 2).sum(1).mean())
    for _ in range(100):
        opt.zero_grad()
        opt.step()
    with torch.no_grad():
        after = float(((net(s) - net(s_next)) ** 2).sum(1).mean())
    assert after < 0.2 * before
    assert set(opt.last) == {"caps_temporal", "caps_spatial"}


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["ppo", "sac"])
def test_train_with_smoothness_logs_its_terms(algo, tmp_path):
    from tiltbench.training.sb3 import train

    out = tmp_path / algo
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text("train: {eval_freq: 1000000, checkpoint_freq: 1000000, final_episodes: 1}\n"
                   + ("algo: {learning_starts: 100}\n" if algo == "sac" else ""))
    train("tiltbench/PVTOL-v0", algo, "residual", timesteps=2048 if algo == "ppo" else 400,
          n_envs=8 if algo == "ppo" else 2, out=out, smoothness=(1.0, 0.5), progress=False,
          config=cfg)
    saved = json.loads((out / "run.json").read_text())
    assert saved["action_mode"] == "residual"
    import yaml

    assert yaml.safe_load((out / "config.yaml").read_text())["train"]["caps"] == \
        {"temporal": 1.0, "spatial": 0.5}
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    tags = set()
    for f in (out / "tb").rglob("events*"):
        acc = EventAccumulator(str(f))
        acc.Reload()
        tags |= set(acc.Tags()["scalars"])
    assert {"train/caps_temporal", "train/caps_spatial"} <= tags


def test_a_bad_smoothness_option_fails_before_work(tmp_path):
    from tiltbench.training.sb3 import train

    with pytest.raises(ValueError, match="caps"):
        train("tiltbench/PVTOL-v0", smoothness=(-1.0, 0.0), out=tmp_path / "run")
    assert not (tmp_path / "run").exists()
