"""`tiltbench train`: SB3 smoke runs, save/load, resume, configuration errors."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
import yaml

from tiltbench.eval.policies import load_agent
from tiltbench.training.sb3 import load_config, train

SMOKE = {"train": {"timesteps": 1200, "eval_freq": 600, "eval_episodes": 1,
                   "checkpoint_freq": 600, "n_envs": 1, "eval_scenarios": ["random_steps"],
                   "final_episodes": 1},
         "env_kwargs": {"episode_seconds": 0.5}}
ALGO_SMOKE = {"ppo": {"n_steps": 300, "batch_size": 100, "n_epochs": 2},
              "sac": {"learning_starts": 300, "buffer_size": 5000, "batch_size": 64},
              "td3": {"learning_starts": 300, "buffer_size": 5000, "batch_size": 64,
                       "action_noise": 0.1}}


def _config(tmp_path, algo: str, **train_over) -> str:
    cfg = {**SMOKE, "algo": ALGO_SMOKE[algo],
           "train": {**SMOKE["train"], **train_over}}
    path = tmp_path / f"{algo}.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return str(path)


COMBOS = [("ppo", "pseudo")] + [pytest.param(a, m, marks=pytest.mark.slow)
                                 for a in ("ppo", "sac", "td3") for m in ("pseudo", "actuator")
                                 if (a, m) != ("ppo", "pseudo")]


@pytest.mark.parametrize("algo, mode", COMBOS)
def test_smoke_run_writes_everything(tmp_path, algo, mode):
    out = tmp_path / "run"
    doc = train("tiltbench/PVTOL-v0", algo, mode, config=_config(tmp_path, algo), out=out,
                progress=False)
    assert doc["timesteps"] >= 1200
    for name in ("model.zip", "vecnormalize.pkl", "config.yaml", "metrics.json",
                 "learning_curve.png", "evaluations.json", "checkpoints/latest.json"):
        assert (out / name).exists(), name
    assert list((out / "tb").iterdir())  # TensorBoard logs
    metrics = json.loads((out / "metrics.json").read_text())
    for who in ("agent", "random", "classical"):
        assert np.isfinite(metrics[who]["tracking_mse"])
    evals = json.loads((out / "evaluations.json").read_text())
    assert [e["timesteps"] for e in evals] == sorted(e["timesteps"] for e in evals)


def test_save_load_gives_the_same_actions(tmp_path):
    out = tmp_path / "run"
    train("tiltbench/PVTOL-v0", "ppo", "pseudo", config=_config(tmp_path, "ppo"), out=out,
          progress=False)
    model, stats, run = load_agent(out)
    again, stats2, _ = load_agent(out)
    env = gym.make(run["env_id"], **run["env_kwargs"])
    obs, _ = env.reset(seed=3)
    for _ in range(50):
        o = stats.normalize_obs(obs[None, :])
        a1, _ = model.predict(o, deterministic=True)
        a2, _ = again.predict(stats2.normalize_obs(obs[None, :]), deterministic=True)
        np.testing.assert_array_equal(a1, a2)
        obs, *_ = env.step(a1[0])
    np.testing.assert_array_equal(stats.obs_rms.mean, stats2.obs_rms.mean)


def test_resume_continues_the_step_count(tmp_path):
    out = tmp_path / "run"
    first = train("tiltbench/PVTOL-v0", "ppo", "pseudo", config=_config(tmp_path, "ppo"),
                  out=out, progress=False)
    steps = first["timesteps"]
    second = train("tiltbench/PVTOL-v0", resume=out, timesteps=steps + 900, progress=False)
    assert second["timesteps"] >= steps + 900
    ckpt = json.loads((out / "checkpoints" / "latest.json").read_text())
    assert ckpt["step"] == second["timesteps"]
    evals = json.loads((out / "evaluations.json").read_text())
    assert max(e["timesteps"] for e in evals) > steps  # the history continued


def test_unknown_config_keys_raise(tmp_path):
    for bad, name in (({"optimiser": {}}, "optimiser"), ({"train": {"epochs": 3}}, "epochs"),
                      ({"algo": {"learning_rat": 1e-3}}, "learning_rat")):
        path = tmp_path / "bad.yaml"
        path.write_text(yaml.safe_dump(bad))
        with pytest.raises(ValueError, match=name):
            load_config("tiltbench/PVTOL-v0", "ppo", "pseudo", path)
    with pytest.raises(ValueError, match="algo"):
        train("tiltbench/PVTOL-v0", "a2c", out=tmp_path / "x")
    with pytest.raises(ValueError, match="resume"):
        train("tiltbench/PVTOL-v0", resume=tmp_path / "nothing")


def test_bench_measures_a_policy_like_the_allocators(tmp_path):
    from tiltbench.eval.bench import run_bench

    out = tmp_path / "run"
    train("tiltbench/PVTOL-v0", "ppo", "pseudo", config=_config(tmp_path, "ppo"), out=out,
          progress=False)
    doc = run_bench("pvtol-paper", allocators=["svd"], size="tiny", out=tmp_path / "bench",
                    progress=False, plots=False, policies=[str(out)])
    rows = [r for r in doc["runs"] if r["allocator"] == "policy:run"]
    assert {r["scenario"] for r in rows} == {"pitch_steps", "yaw_steps"}
    for r in rows:
        assert r["error"] is None and r["policy"] == str(out)
        assert {"tracking_mse", "cross_coupling_mse", "success"} <= set(r["metrics"])
    with pytest.raises(ValueError, match="policy"):
        run_bench("pvtol-paper", size="tiny", policies=[str(tmp_path)], progress=False)


def test_a_run_too_short_to_learn_says_so_and_still_reports(tmp_path):
    """SAC with fewer steps than learning_starts: a warning, a final evaluation, a curve."""
    out = tmp_path / "short"
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump({**SMOKE, "algo": {"buffer_size": 5000, "batch_size": 64},
                                    "train": {**SMOKE["train"], "timesteps": 400,
                                              "eval_freq": 5000}}))
    with pytest.warns(UserWarning) as record:
        doc = train("tiltbench/PVTOL-v0", "sac", "pseudo", config=str(path), out=out,
                    progress=False)
    text = " ".join(str(w.message) for w in record)
    assert "learning_starts" in text and "eval_freq" in text
    assert (out / "learning_curve.png").exists()
    evals = json.loads((out / "evaluations.json").read_text())
    assert evals[-1]["timesteps"] == doc["timesteps"]
    assert doc["evaluation"]["training_distribution"] == ["random_steps"]
    assert min(doc["evaluation"]["seeds"]) >= 1_000_000


def test_load_policy_predicts_with_the_saved_normalisation(tmp_path):
    from tiltbench.training import load_policy

    out = tmp_path / "run"
    train("tiltbench/PVTOL-v0", "ppo", "actuator", config=_config(tmp_path, "ppo"), out=out,
          progress=False)
    pol = load_policy(out)
    model, stats, _ = load_agent(out)
    env = pol.make_env()
    assert env.unwrapped.core.action_mode == "actuator"
    obs, _ = env.reset(seed=4)
    for _ in range(30):
        want, _ = model.predict(stats.normalize_obs(obs[None, :]), deterministic=True)
        got = pol.predict(obs)
        np.testing.assert_array_equal(got, want[0])
        obs, *_ = env.step(got)
    batch = np.stack([obs, obs])
    np.testing.assert_allclose(pol.predict(batch)[0], pol.predict(obs), atol=1e-6)


def test_batched_training_is_the_default_and_steps_the_batch(tmp_path):
    out = tmp_path / "batched"
    path = tmp_path / "b.yaml"
    path.write_text(yaml.safe_dump({**SMOKE, "algo": {"n_steps": 16, "batch_size": 64,
                                                      "n_epochs": 1},
                                    "train": {**SMOKE["train"], "n_envs": 8,
                                              "timesteps": 256}}))
    doc = train("tiltbench/PVTOL-v0", "ppo", "actuator", config=str(path), out=out,
                progress=False)
    assert doc["timesteps"] == 256  # two rollouts of 8 envs × 16 steps
    cfg = yaml.safe_load((out / "config.yaml").read_text())
    assert cfg["train"]["vec_env"] == "batched"


def test_only_the_newest_checkpoints_are_kept(tmp_path):
    out = tmp_path / "ck"
    doc = train("tiltbench/PVTOL-v0", "ppo", "pseudo",
                config=_config(tmp_path, "ppo", checkpoint_freq=150), out=out, progress=False)
    zips = sorted((out / "checkpoints").glob("step_*.zip"))
    assert 1 <= len(zips) <= 3
    latest = json.loads((out / "checkpoints" / "latest.json").read_text())
    assert latest["step"] == doc["timesteps"] and (out / "checkpoints" / latest["model"]).exists()
    assert len(list((out / "checkpoints").glob("step_*_vecnormalize.pkl"))) == len(zips)


def test_a_scenario_episode_trains_and_evaluates_on_its_own_observation(tmp_path):
    """The tiltrotor's transition episode (20 observations): periodic and final evaluations
    fly that episode, never random steps (15 observations)."""
    cfg = {"algo": {"n_steps": 64, "batch_size": 64, "n_epochs": 1},
           "env_kwargs": {"scenario": "transition", "max_episode_steps": 60,
                          "action_repeat": 2},
           "train": {"timesteps": 256, "eval_freq": 128, "eval_episodes": 1, "n_envs": 2,
                     "checkpoint_freq": 256, "final_episodes": 1}}
    path = tmp_path / "transition.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = tmp_path / "run"
    doc = train("tiltbench/Tiltrotor-v0", "ppo", "pseudo", config=str(path), out=out,
                progress=False)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["evaluation"]["training_distribution"] == ["transition"]
    assert metrics["evaluation"]["held_out"] == []  # it trained on the transition
    assert list(metrics["per_scenario"]["classical"]) == ["transition/1000000"]
    assert len(json.loads((out / "evaluations.json").read_text())) >= 2
    assert doc["agent"]["terminated"] in (0, 1)


def test_linear_schedules_decay_and_malformed_ones_are_named(tmp_path):
    cfg = yaml.safe_load(open(_config(tmp_path, "ppo")).read())
    cfg["algo"].update(learning_rate="lin_1e-3", clip_range="lin_0.2")
    path = tmp_path / "lin.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = tmp_path / "run"
    train("tiltbench/PVTOL-v0", "ppo", "pseudo", config=str(path), out=out, progress=False)
    model, _, _ = load_agent(out)  # the schedule pickles with the model
    assert model.learning_rate(1.0) == pytest.approx(1e-3)
    assert model.learning_rate(0.25) == pytest.approx(2.5e-4)
    lr = model.policy.optimizer.param_groups[0]["lr"]
    assert lr < 1e-3 * 0.8  # the last update ran at the decayed rate (constant: 1e-3)
    for bad, name in (({"learning_rate": "lin_fast"}, "learning_rate"),
                      ({"learning_rate": "lin_-1"}, "learning_rate"),
                      ({"n_epochs": "lin_4"}, "n_epochs")):
        path.write_text(yaml.safe_dump({"algo": bad}))
        with pytest.raises(ValueError, match=name):
            load_config("tiltbench/PVTOL-v0", "ppo", "pseudo", path)


def test_action_noise_is_gaussian_and_a_bad_one_is_named(tmp_path):
    """TD3 explores with the configured noise (SB3's TD3 has none by default)."""
    from stable_baselines3.common.noise import NormalActionNoise

    from tiltbench.training.sb3 import algo_kwargs

    kw = algo_kwargs({"action_noise": 0.1, "learning_rate": 3e-4}, 4)
    assert isinstance(kw["action_noise"], NormalActionNoise)
    draws = np.array([kw["action_noise"]() for _ in range(4000)])
    assert draws.shape == (4000, 4)
    assert np.all(np.abs(draws.std(axis=0) - 0.1) < 0.01)
    assert "action_noise" not in algo_kwargs({"action_noise": 0.1})  # validated only
    path = tmp_path / "noise.yaml"
    for bad in (0.0, -0.1, "big", True):
        path.write_text(yaml.safe_dump({"algo": {"action_noise": bad}}))
        with pytest.raises(ValueError, match="action_noise"):
            load_config("tiltbench/PVTOL-v0", "td3", "pseudo", path)
    path.write_text(yaml.safe_dump({"algo": {"action_noise": 0.1}}))
    with pytest.raises(ValueError, match="action_noise"):  # PPO takes none
        load_config("tiltbench/PVTOL-v0", "ppo", "pseudo", path)


@pytest.mark.parametrize("algo", ["ppo", pytest.param("sac", marks=pytest.mark.slow),
                                  pytest.param("td3", marks=pytest.mark.slow)])
def test_a_fresh_residual_agent_flies_the_classical_loop(algo):
    """The zeroed action layer makes every state's deterministic action zero, and learnable."""
    import torch

    from tiltbench.eval.policies import algo_class
    from tiltbench.training.sb3 import algo_kwargs, zero_action_head

    env = gym.make("tiltbench/Quadrotor-v0", action_mode="residual", episode_seconds=0.5)
    kw = algo_kwargs({**ALGO_SMOKE[algo], "policy_kwargs": {"net_arch": [16, 16]}},
                     env.action_space.shape[0])
    model = algo_class(algo)("MlpPolicy", env, seed=0, device="cpu", **kw)
    obs = np.stack([env.observation_space.sample() for _ in range(8)])
    before, _ = model.predict(obs, deterministic=True)
    assert np.abs(before).max() > 1e-3  # SB3's own start is not the classical loop
    zero_action_head(model)
    after, _ = model.predict(obs, deterministic=True)
    np.testing.assert_array_equal(after, 0.0)
    if algo == "td3":  # the target actor starts where the actor does
        with torch.no_grad():
            t = model.actor_target(torch.as_tensor(obs, dtype=torch.float32))
        np.testing.assert_array_equal(t.numpy(), 0.0)
    model.learn(400)  # gradients still reach the zeroed layer
    moved, _ = model.predict(obs, deterministic=True)
    assert np.abs(moved).max() > 0.0
    with pytest.raises(ValueError, match="model"):
        zero_action_head(type("Model", (), {"policy": object()})())


@pytest.mark.parametrize("algo", ["sac", pytest.param("td3", marks=pytest.mark.slow)])
def test_actor_delay_holds_the_actor_while_the_critics_learn(algo):
    """``train.actor_delay``: the actor's weights stay put until the delay, then learn."""
    import torch

    from tiltbench.eval.policies import algo_class
    from tiltbench.training.actor_delay import actor_delay_callback, check_actor_delay
    from tiltbench.training.sb3 import algo_kwargs

    env = gym.make("tiltbench/Quadrotor-v0", action_mode="residual", episode_seconds=0.5)
    kw = algo_kwargs({**ALGO_SMOKE[algo], "learning_starts": 50,
                      "policy_kwargs": {"net_arch": [16, 16]}}, env.action_space.shape[0])
    model = algo_class(algo)("MlpPolicy", env, seed=0, device="cpu", **kw)

    def weights(net: torch.nn.Module) -> list[np.ndarray]:
        return [p.detach().numpy().copy() for p in net.parameters()]

    actor, critic = weights(model.actor), weights(model.critic)
    model.learn(300, callback=actor_delay_callback(10_000))
    assert all(np.array_equal(a, b) for a, b in zip(actor, weights(model.actor), strict=True))
    assert not all(np.array_equal(a, b)
                   for a, b in zip(critic, weights(model.critic), strict=True))
    assert all(p.requires_grad for p in model.actor.parameters())  # never saved frozen
    model.learn(300, callback=actor_delay_callback(model.num_timesteps + 100),
                reset_num_timesteps=False)
    assert not all(np.array_equal(a, b)
                   for a, b in zip(actor, weights(model.actor), strict=True))
    assert check_actor_delay(0, "ppo") == 0
    for bad, name in ((-1, "sac"), (1.5, "sac"), (True, "sac"), (1000, "ppo")):
        with pytest.raises(ValueError, match="actor_delay"):
            check_actor_delay(bad, name)


SET_BY_TRAIN = ("vec_env", "zero_start")
"""``train`` keys that ``train()`` sets itself (randomised runs step a DummyVecEnv; a residual
run records its start) rather than reading them from the packaged config."""


@pytest.mark.parametrize("name", ["pvtol-actuator-ppo", "pvtol-residual-ppo",
                                  "quadplane-actuator-ppo", "quadplane-pseudo-ppo",
                                  "quadrotor-residual-ppo", "quadrotor-residual-sac"])
def test_the_packaged_config_is_the_shipped_agents(name):
    """``tiltbench train --env E --algo A --action-mode M`` without ``--config`` trains with
    the configuration the shipped agent was trained with (its ``config.yaml``)."""
    from tiltbench.eval.policies import policy_folder

    folder = policy_folder(name)
    run = json.loads((folder / "run.json").read_text())
    shipped = yaml.safe_load((folder / "config.yaml").read_text())
    packaged = load_config(run["env_id"], run["algo"], run["action_mode"])
    for cfg in (shipped, packaged):
        for key in SET_BY_TRAIN:
            cfg["train"].pop(key, None)
    assert packaged == shipped
