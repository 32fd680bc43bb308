"""Domain randomisation (envs/randomise.py): a plant and a wind drawn per episode."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import tiltbench  # noqa: F401  (registers the environments)
from tiltbench.control.plant import draw_plant
from tiltbench.envs.randomise import TRAINING_STREAM, check_options
from tiltbench.vehicles import make_vehicle


def _episodes(seed: int, n: int, **kw) -> list[tuple[int, int, object]]:
    env = gym.make("tiltbench/PVTOL-v0", action_mode="residual", **kw)
    core = env.unwrapped.core
    out = []
    env.reset(seed=seed)
    for _ in range(n):
        for _ in range(5):
            env.step(np.zeros(env.action_space.shape, np.float32))
        out.append((core.plant_index, core.plant.seed, core.x.copy()))
        env.reset()
    env.close()
    return out


def test_draws_differ_per_episode_and_repeat_by_seed():
    first = _episodes(3, 8, randomise_plant=1.0, plant_pool=4)
    again = _episodes(3, 8, randomise_plant=1.0, plant_pool=4)
    other = _episodes(4, 8, randomise_plant=1.0, plant_pool=4)
    assert [e[:2] for e in first] == [e[:2] for e in again]
    for (_, _, x1), (_, _, x2) in zip(first, again, strict=True):
        np.testing.assert_array_equal(x1, x2)  # the same plants fly the same episodes
    assert len({e[0] for e in first}) >= 2  # more than one plant over 8 episodes
    assert [e[0] for e in first] != [e[0] for e in other]


def test_the_pool_is_not_the_benchmarks_plants():
    """Evaluation draws ``default_rng([seed, 7])``; the training pool another stream."""
    veh = make_vehicle("pvtol")
    env = gym.make("tiltbench/PVTOL-v0", randomise_plant=1.0, plant_pool=3)
    pool = env.unwrapped.core.draws.plants
    bench = [draw_plant(veh, np.random.default_rng([s, 7]), 1.0) for s in range(1, 6)]
    assert TRAINING_STREAM != 7
    for p in pool:
        assert all(p.changes != b.changes for b in bench)
    assert len({json.dumps(p.describe(), sort_keys=True) for p in pool}) == 3
    env.close()


def test_the_flown_plant_is_the_drawn_one():
    env = gym.make("tiltbench/PVTOL-v0", action_mode="actuator", randomise_plant=1.0,
                   plant_pool=2)
    core = env.unwrapped.core
    env.reset(seed=0)
    assert core.flight.plant is core.plant is core.draws.plants[core.plant_index]
    assert core.flight.stepper.vehicle is core.plant.vehicle
    assert core.plant.changes  # its parameters are off the model's
    env.close()


def test_winds_are_drawn_per_episode():
    env = gym.make("tiltbench/QuadPlane-v0", action_mode="actuator", randomise_wind=4.0,
                   randomise_turbulence="light", plant_pool=1)
    core = env.unwrapped.core
    winds = []
    env.reset(seed=1)
    for _ in range(3):
        env.step(np.zeros(env.action_space.shape, np.float32))
        w = core.plant.wind
        assert w is not None and w.mean[2] == 0.0
        assert np.hypot(*w.mean[:2]) <= 4.0 and 0.0 <= w.turbulence <= 15.0 * 0.514444
        assert core.flight.wind is not None
        winds.append(tuple(w.mean))
        env.reset()
    assert len(set(winds)) == 3
    assert core.plant.changes == {}  # randomise_plant 0: the model's parameters
    env.close()


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"randomise_plant": -1.0}, "randomise_plant"),
    ({"randomise_plant": 1.0, "plant_pool": 0}, "plant_pool"),
    ({"randomise_plant": 1.0, "plant": 1.0}, "randomise_plant"),
    ({"randomise_wind": 3.0}, "randomise_wind"),  # the PVTOL bench does not fly in the air
    ({"randomise_turbulence": "gale"}, "randomise_turbulence"),
])
def test_bad_options_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make("tiltbench/PVTOL-v0", **kwargs)


def test_a_batch_is_refused():
    with pytest.raises(ValueError, match="batch=1"):
        gym.make_vec("tiltbench/PVTOL-v0", num_envs=2, vectorization_mode="vector_entry_point",
                     randomise_plant=1.0)


def test_check_options():
    assert check_options({"randomise_plant": 0.5}) == {"randomise_plant": 0.5}
    for bad, match in (([1.0], "randomise"), ({"plant": 1.0}, "randomise"),
                       ({"randomise_wind": -2.0}, "randomise_wind")):
        with pytest.raises(ValueError, match=match):
            check_options(bad)


@pytest.mark.slow  # a training smoke test (12-19 s of the fast suite)
@pytest.mark.filterwarnings("ignore::UserWarning")
def test_train_randomised_records_it_and_evaluates_the_model(tmp_path):
    pytest.importorskip("stable_baselines3")
    from tiltbench.training.sb3 import train

    cfg = tmp_path / "cfg.yaml"
    cfg.write_text("train: {eval_freq: 1000000, checkpoint_freq: 1000000, final_episodes: 1, "
                   "eval_scenarios: [pitch_steps]}\n")
    out = tmp_path / "run"
    doc = train("tiltbench/PVTOL-v0", "ppo", "residual", timesteps=256, n_envs=2, seed=5,
                out=out, progress=False, config=cfg,
                randomise={"randomise_plant": 1.0, "plant_pool": 2})
    run = json.loads((out / "run.json").read_text())
    assert run["randomisation"] == {"plant_seed": 5, "randomise_plant": 1.0, "plant_pool": 2}
    assert "randomise_plant" not in run["env_kwargs"]
    import yaml

    assert yaml.safe_load((out / "config.yaml").read_text())["train"]["vec_env"] == "dummy"
    assert "design model" in doc["evaluation"]["about"]
    with pytest.raises(ValueError, match="randomise"):
        train("tiltbench/PVTOL-v0", out=tmp_path / "bad", randomise={"spread": 1.0})
    assert not (tmp_path / "bad").exists()


@pytest.mark.slow  # a training smoke test (12-19 s of the fast suite)
@pytest.mark.filterwarnings("ignore::UserWarning")
def test_evaluations_on_the_benchmarks_plants(tmp_path):
    """``eval_plants``: each evaluation flies the agent and the classical loop on drawn plants."""
    pytest.importorskip("stable_baselines3")
    from tiltbench.training.sb3 import train

    cfg = tmp_path / "cfg.yaml"
    cfg.write_text("train: {eval_freq: 128, checkpoint_freq: 1000000, final_episodes: 1, "
                   "eval_episodes: 1, eval_scenarios: [pitch_steps]}\n"
                   "env_kwargs: {episode_seconds: 1.0}\n")
    out = tmp_path / "run"
    train("tiltbench/PVTOL-v0", "ppo", "residual", timesteps=256, n_envs=2, out=out,
          progress=False, config=cfg, eval_plants=2)
    rows = json.loads((out / "evaluations.json").read_text())
    assert len(rows) >= 2
    for row in rows:
        plants = row["plants"]
        assert plants["seeds"] == [1, 2]
        assert plants["tracking_mse"] > 0 and plants["classical"]["tracking_mse"] > 0
        assert row["train_seconds"] >= 0
    assert rows[0]["plants"]["classical"] == rows[-1]["plants"]["classical"]  # measured once
    with pytest.raises(ValueError, match="eval_plants"):
        train("tiltbench/PVTOL-v0", out=tmp_path / "bad", eval_plants=-1)
